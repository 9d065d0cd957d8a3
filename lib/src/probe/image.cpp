#include "shbake/probe/image.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>

#include "probe/image_source.h"
#include "probe/oiio_plugin.h"
#include "core/plugin.h"
#include "probe/png_check.h"
#include "shbake/probe/colour.h"
#include "shbake/core/error.h"
#include "shbake/core/output.h"

namespace shbake {

namespace {

// "YYYY:MM:DD HH:MM:SS" (UTC, the TIFF/EXR DateTime form) of
// $SOURCE_DATE_EPOCH, or "" when it is unset or not a number.
std::string sourceDateTime() {
    const char* epoch = std::getenv("SOURCE_DATE_EPOCH");
    if (!epoch || !*epoch) return "";
    char* end = nullptr;
    const long long seconds = std::strtoll(epoch, &end, 10);
    if (*end != '\0' || seconds < 0) return "";
    const std::time_t t = std::time_t(seconds);
    std::tm utc{};
    gmtime_r(&t, &utc);
    char text[32];
    std::strftime(text, sizeof text, "%Y:%m:%d %H:%M:%S", &utc);
    return text;
}

std::string lowerExtension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    return ext;
}

enum class Signature { Exr, Hdr, Png, Other };

Signature signature(const unsigned char* p, std::size_t n) {
    static const unsigned char kExr[4] = {0x76, 0x2f, 0x31, 0x01};
    if (n >= 4 && std::memcmp(p, kExr, 4) == 0) return Signature::Exr;
    if (n >= 2 && p[0] == '#' && p[1] == '?') return Signature::Hdr;
    if (detail::looksLikePng(p, n)) return Signature::Png;
    return Signature::Other;
}

}  // namespace

namespace detail {

void tooManyPixels(const std::string& path, std::int64_t w, std::int64_t h, std::int64_t maxPixels,
                   const std::string& what) {
    throw Error(path, what + std::to_string(w) + "x" + std::to_string(h) + " exceeds the limit of " +
                          std::to_string(maxPixels) + " pixels (--max-pixels)");
}

const OiioPlugin& oiioPlugin() {
    static const OiioPlugin* plugin =
        reinterpret_cast<const OiioPlugin* (*)()>(pluginEntry("oiio", "shbake_oiio_plugin"))();
    return *plugin;
}

std::unique_ptr<ImageSource> openImage(const std::string& path, std::int64_t maxPixels) {
    unsigned char magic[8] = {};
    std::size_t n = 0;
    {
        const std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
        if (!f) throw Error(path, std::string("cannot open: ") + std::strerror(errno));
        n = std::fread(magic, 1, sizeof magic, f.get());
    }
    Signature s = signature(magic, n);
    // A file without a known signature but with one of these extensions is
    // refused by that format's reader, never passed to another one.
    const std::string ext = lowerExtension(path);
    if (s == Signature::Other) {
        if (ext == ".exr") throw Error(path, "is not an OpenEXR file (no OpenEXR magic number)");
        if (ext == ".png") throw Error(path, "Not a PNG file (no PNG signature)");
        if (ext == ".hdr" || ext == ".rgbe" || ext == ".pic") s = Signature::Hdr;  // its reader says why not
    }
    switch (s) {
        case Signature::Exr: return openExr(path, maxPixels);
        case Signature::Hdr: return openHdr(path, maxPixels);
        case Signature::Png: return openPng(path, nullptr, 0, maxPixels);
        case Signature::Other: break;
    }
    return oiioPlugin().open(path, nullptr, 0);
}

std::unique_ptr<ImageSource> openImage(const std::string& name, const unsigned char* data, std::size_t size,
                                       std::int64_t maxPixels) {
    switch (signature(data, size)) {
        case Signature::Png: return openPng(name, data, size, maxPixels);
        case Signature::Exr: case Signature::Hdr: throw Error(name, "OpenEXR and Radiance images are not glTF textures");
        case Signature::Other: break;
    }
    return oiioPlugin().open(name, data, size);
}

}  // namespace detail

void writeImage(const std::string& path, int w, int h, int channels, const std::vector<float>& pixels,
                const ImageMetadata& metadata) {
    AtomicOutput out(path);
    writeImage(out, w, h, channels, pixels, metadata);
    out.commit();
}

void writeImage(AtomicOutput& out, int w, int h, int channels, const std::vector<float>& pixels,
                const ImageMetadata& metadata) {
    const std::string& path = out.path();
    const std::string ext = lowerExtension(path);
    const bool exr = ext == ".exr", hdr = ext == ".hdr", png = ext == ".png", display = png || ext == ".jpg" || ext == ".jpeg";
    if (!exr && !hdr && !display) throw Error(path, "unknown image extension '" + ext + "' (.exr, .hdr, .png, .jpg)");
    if (hdr && channels != 3) throw Error(path, "Radiance HDR has no alpha; write EXR or PNG");

    // Output files carry a time only when $SOURCE_DATE_EPOCH gives one
    // (reproducible-builds.org): the same bake must give the same bytes.
    ImageMetadata tags = metadata;
    tags.emplace_back("DateTime", sourceDateTime());
    if (exr) {
        detail::writeExr(path, out.tempPath(), w, h, channels, pixels.data(), tags);
    } else if (hdr) {
        detail::writeHdr(path, out.tempPath(), w, h, pixels.data());
    } else {
        // Colour channels through the display transform; alpha as it is.
        std::vector<float> data = pixels;
        const ColourConverter toDisplay = ColourConverter::toDisplay();
        std::vector<float> rgb(std::size_t(w) * h * 3);
        for (std::size_t i = 0; i < std::size_t(w) * h; ++i)
            for (int c = 0; c < 3; ++c) rgb[i * 3 + c] = pixels[i * channels + c];
        toDisplay.apply(rgb.data(), (long long)w * h);
        for (std::size_t i = 0; i < std::size_t(w) * h; ++i)
            for (int c = 0; c < 3; ++c) data[i * channels + c] = rgb[i * 3 + c];
        for (float& v : data) v = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
        if (png) detail::writePng(path, out.tempPath(), w, h, channels, data.data(), tags);
        else detail::oiioPlugin().write(path, out.tempPath(), w, h, channels, data.data(), tags);  // JPEG
    }
}

}  // namespace shbake
