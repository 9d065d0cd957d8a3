#include "shbake/image.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>

#include <OpenImageIO/imageio.h>

#include "shbake/colour.h"
#include "shbake/error.h"
#include "shbake/output.h"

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

}  // namespace

void writeImage(const std::string& path, int w, int h, int channels, const std::vector<float>& pixels,
                const ImageMetadata& metadata) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    const bool exr = ext == ".exr", hdr = ext == ".hdr", display = ext == ".png" || ext == ".jpg" || ext == ".jpeg";
    if (!exr && !hdr && !display) throw Error(path, "unknown image extension '" + ext + "' (.exr, .hdr, .png, .jpg)");
    if (hdr && channels != 3) throw Error(path, "Radiance HDR has no alpha; write EXR or PNG");

    AtomicOutput out(path);
    auto writer = OIIO::ImageOutput::create(path);  // the format from the real name
    if (!writer) throw Error(path, OIIO::geterror());
    OIIO::ImageSpec spec(w, h, channels, display ? OIIO::TypeUInt8 : OIIO::TypeFloat);
    if (channels == 4) spec.alpha_channel = 3;
    if (exr) spec.attribute("compression", "zip");
    // OpenImageIO stamps EXRs with the wall clock unless DateTime is set;
    // the same bake must give the same bytes, so the stamp is
    // $SOURCE_DATE_EPOCH (reproducible-builds.org) or none.
    spec.attribute("DateTime", sourceDateTime());
    for (const auto& [key, value] : metadata) spec.attribute(key, value);

    std::vector<float> data = pixels;
    if (display) {
        // Colour channels through the display transform; alpha as it is.
        const ColourConverter toDisplay = ColourConverter::toDisplay();
        std::vector<float> rgb(std::size_t(w) * h * 3);
        for (std::size_t i = 0; i < std::size_t(w) * h; ++i)
            for (int c = 0; c < 3; ++c) rgb[i * 3 + c] = pixels[i * channels + c];
        toDisplay.apply(rgb.data(), (long long)w * h);
        for (std::size_t i = 0; i < std::size_t(w) * h; ++i)
            for (int c = 0; c < 3; ++c) data[i * channels + c] = rgb[i * 3 + c];
        for (float& v : data) v = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
    }
    if (!writer->open(out.tempPath(), spec) || !writer->write_image(OIIO::TypeFloat, data.data()) || !writer->close())
        throw Error(path, "cannot write: " + writer->geterror());
    out.commit();
}

}  // namespace shbake
