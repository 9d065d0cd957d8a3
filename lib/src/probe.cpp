#include "shbake/probe.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include <OpenImageIO/imageio.h>

#include "exr_check.h"
#include "png_check.h"
#include "shbake/colour.h"
#include "shbake/error.h"

namespace shbake {

namespace {

// OpenImageIO's messages can span lines; keep the first, which says what failed.
std::string firstLine(std::string s) {
    if (auto nl = s.find('\n'); nl != std::string::npos) s.resize(nl);
    return s.empty() ? "unreadable image" : s;
}

// Scanlines per compressed chunk of an OpenEXR file (the decoder's unit).
int exrLinesPerChunk(const std::string& compression) {
    if (compression == "zip" || compression == "pxr24") return 16;
    if (compression == "piz" || compression == "b44" || compression == "b44a" || compression == "dwaa") return 32;
    if (compression == "dwab") return 256;
    return 1;
}

int findChannel(const OIIO::ImageSpec& spec, std::initializer_list<const char*> names) {
    for (int c = 0; c < spec.nchannels; ++c)
        for (const char* n : names)
            if (OIIO::Strutil::iequals(spec.channelnames[c], n)) return c;
    return -1;
}

[[noreturn]] void tooManyPixels(const std::string& path, std::int64_t w, std::int64_t h, std::int64_t maxPixels,
                                const std::string& what = "") {
    throw Error(path, what + std::to_string(w) + "x" + std::to_string(h) + " exceeds the limit of " +
                          std::to_string(maxPixels) + " pixels (--max-pixels)");
}

// Checks on the raw file before OpenImageIO opens it, for faults its readers
// handle badly (exr_check.h, png_check.h), by the file's signature whatever
// its extension.
void precheck(const std::string& path, std::int64_t maxPixels) {
    const std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
    if (!f) return;  // OpenImageIO reports why
    unsigned char magic[8] = {};
    const std::size_t n = std::fread(magic, 1, 8, f.get());
    static const unsigned char kExr[4] = {0x76, 0x2f, 0x31, 0x01};
    if (looksLikePng(magic, n)) {
        std::fseek(f.get(), 0, SEEK_SET);
        const PngCheck png = checkPng(f.get(), maxPixels);
        if (png.tooLarge) tooManyPixels(path, png.width, png.height, maxPixels);
        if (!png.ok()) throw Error(path, png.error);
    }
    else if (n == 8 && std::memcmp(magic, kExr, 4) == 0) {
        const ExrCheck exr = checkExrHeader(f.get(), maxPixels);
        if (exr.tooLarge) tooManyPixels(path, exr.width, exr.height, maxPixels, exr.tile ? "a tile size of " : "");
        if (!exr.ok()) throw Error(path, exr.error);
    }
}

const char* channelLabel(int c) { return c == 0 ? "R" : c == 1 ? "G" : "B"; }

// One image file: its decoder, and which of its channels feed R, G, B.
struct Source {
    std::string path;
    std::unique_ptr<OIIO::ImageInput> in;
    OIIO::ImageSpec spec;
    std::array<int, 3> rgb{};
    std::vector<float> raw;  // a block of rows in the file's channels
    std::vector<unsigned char> native;  // the same in the file's type
    bool flipX = false, flipY = false;  // from the file's EXIF-style Orientation

    Source(const std::string& p, std::int64_t maxPixels) : path(p) {
        precheck(path, maxPixels);
        OIIO::ImageSpec config;
        config.attribute("oiio:UnassociatedAlpha", 1);  // alpha is ignored: never premultiply colour by it
        in = OIIO::ImageInput::open(path, &config);
        if (!in) throw Error(path, firstLine(OIIO::geterror()));
        spec = in->spec();
        if (spec.deep) throw Error(path, "deep images are not light probes");
        if (spec.depth > 1) throw Error(path, "volume images are not light probes");
        if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) throw Error(path, "image has no pixels");
        // OIIO returns pixels as stored and reports how to display them.
        const int orientation = spec.get_int_attribute("Orientation", 1);
        if (orientation < 1 || orientation > 4)
            throw Error(path, "Orientation " + std::to_string(orientation) +
                                  " (stored transposed or turned 90 degrees) is not supported; "
                                  "save it upright (oiiotool IN --reorient -o OUT)");
        flipX = orientation == 2 || orientation == 3;
        flipY = orientation == 3 || orientation == 4;
        const std::int64_t pixels = std::int64_t(spec.width) * spec.height;
        if (pixels > maxPixels) tooManyPixels(path, spec.width, spec.height, maxPixels);
        // R, G, B by name; else luminance (Y) or a single channel replicated;
        // else the first three channels.
        int r = findChannel(spec, {"R", "red"}), g = findChannel(spec, {"G", "green"}), b = findChannel(spec, {"B", "blue"});
        if (r < 0 || g < 0 || b < 0) {
            const int y = findChannel(spec, {"Y", "L"});
            if (y >= 0 || spec.nchannels < 3) r = g = b = std::max(y, 0);
            else r = 0, g = 1, b = 2;
        }
        rgb = {r, g, b};
    }

    // Rows [y0, y1) (top down, as displayed) of every channel into `raw`, as float.
    void read(int y0, int y1) {
        if (flipY) {
            const int h = spec.height;
            readStored(h - y1, h - y0);
        } else {
            readStored(y0, y1);
        }
        const std::size_t rowValues = std::size_t(spec.width) * spec.nchannels, rows = std::size_t(y1 - y0);
        const std::size_t nch = std::size_t(spec.nchannels);
        if (flipY)
            for (std::size_t r = 0; r < rows / 2; ++r)
                std::swap_ranges(raw.begin() + r * rowValues, raw.begin() + (r + 1) * rowValues,
                                 raw.begin() + (rows - 1 - r) * rowValues);
        if (flipX)
            for (std::size_t r = 0; r < rows; ++r)
                for (std::size_t a = 0, b = spec.width - 1; a < b; ++a, --b)
                    std::swap_ranges(raw.begin() + r * rowValues + a * nch, raw.begin() + r * rowValues + (a + 1) * nch,
                                     raw.begin() + r * rowValues + b * nch);
    }

    // Stored rows [y0, y1).
    void readStored(int y0, int y1) {
        const std::size_t rowValues = std::size_t(spec.width) * spec.nchannels;
        bool ok;
        if (spec.tile_width > 0) {
            // Tiles are read whole: read the tile rows covering [y0, y1).
            const int th = spec.tile_height;
            const int t0 = y0 / th * th, t1 = std::min(spec.height, (y1 + th - 1) / th * th);
            std::vector<float> tiles(rowValues * (t1 - t0));
            ok = in->read_tiles(0, 0, spec.x, spec.x + spec.width, spec.y + t0, spec.y + t1, spec.z, spec.z + 1, 0,
                                spec.nchannels, OIIO::TypeFloat, tiles.data());
            raw.assign(tiles.begin() + std::ptrdiff_t(rowValues) * (y0 - t0), tiles.begin() + std::ptrdiff_t(rowValues) * (y1 - t0));
        } else if (spec.channelformats.empty()) {
            // In the file's type (TypeUnknown: even asked for its own type,
            // OpenImageIO 2.4 goes through a 64 MB buffer per call), then
            // converted as it would.
            const std::size_t rows = std::size_t(y1 - y0), rowBytes = spec.scanline_bytes(true);
            native.resize(rowBytes * rows);
            raw.resize(rowValues * rows);
            ok = in->read_scanlines(0, 0, spec.y + y0, spec.y + y1, spec.z, 0, spec.nchannels, OIIO::TypeUnknown,
                                    native.data());
            for (std::size_t r = 0; ok && r < rows; ++r)
                ok = OIIO::convert_pixel_values(spec.format, native.data() + r * rowBytes, OIIO::TypeFloat,
                                                raw.data() + r * rowValues, int(rowValues));
        } else {  // channels of several types
            raw.resize(rowValues * (y1 - y0));
            ok = in->read_scanlines(0, 0, spec.y + y0, spec.y + y1, spec.z, 0, spec.nchannels, OIIO::TypeFloat, raw.data());
        }
        if (!ok) {
            std::string msg = in->geterror();
            if (msg.empty()) msg = OIIO::geterror();
            throw Error(path, "rows " + std::to_string(y0) + "-" + std::to_string(y1 - 1) + ": " + firstLine(msg));
        }
    }
};

}  // namespace

std::vector<std::string> facePaths(const std::string& spec) {
    static const char* names[6] = {"px", "nx", "py", "ny", "pz", "nz"};
    std::vector<std::string> paths;
    if (auto at = spec.find("{face}"); at != std::string::npos) {
        for (const char* n : names) paths.push_back(spec.substr(0, at) + n + spec.substr(at + 6));
        return paths;
    }
    std::size_t start = 0;
    for (std::size_t comma; (comma = spec.find(',', start)) != std::string::npos; start = comma + 1)
        paths.push_back(spec.substr(start, comma - start));
    paths.push_back(spec.substr(start));
    if (paths.size() != 6)
        throw Error(spec, "--faces needs a pattern with {face} (px nx py ny pz nz) or six comma-separated paths +X,-X,+Y,-Y,+Z,-Z");
    return paths;
}

struct ProbeReader::Impl {
    ProbeHeader header;
    ProbeStats stats;
    ProbeOptions options;
    std::vector<Source> sources;  // one, or six faces stacked as a vertical strip
    int sourceRows = 0;           // rows per source
    ColourConverter colour{kWorkingSpace, kWorkingSpace};
};

ProbeReader::ProbeReader(const std::string& path, const ProbeOptions& options) : impl_(std::make_unique<Impl>()) {
    Impl& d = *impl_;
    d.options = options;
    d.header.path = path;
    if (!options.faces.empty()) {
        if (options.faces.size() != 6) throw Error(path, "a cube needs six face files");
        for (const std::string& f : options.faces) {
            d.sources.emplace_back(f, options.maxPixels / 6);
            const auto& spec = d.sources.back().spec;
            const auto& first = d.sources.front().spec;
            if (spec.width != spec.height) throw Error(f, "a cube face must be square");
            if (spec.width != first.width || spec.nchannels != first.nchannels)
                throw Error(f, "faces differ in size or channels from " + options.faces.front());
        }
        d.header.layout = Layout::Faces;
    } else {
        d.sources.emplace_back(path, options.maxPixels);
    }
    const OIIO::ImageSpec& spec = d.sources.front().spec;
    d.sourceRows = spec.height;
    d.header.format = d.sources.front().in->format_name();
    d.header.width = spec.width;
    d.header.height = spec.height * int(d.sources.size());
    d.header.channels = spec.nchannels;
    d.header.channelNames = spec.channelnames;
    d.header.pixelType = spec.format.c_str();
    d.header.compression = spec.get_string_attribute("compression");
    if (d.sources.size() == 1) {
        d.header.layout = options.layout ? *options.layout : detectLayout(d.header.width, d.header.height, path);
        if (d.header.layout == Layout::Faces) throw Error(path, "--layout faces needs --faces with six files");
    }
    checkLayout(d.header.layout, d.header.width, d.header.height, path);
    d.header.colorspace = options.colorspace.empty() ? defaultColourSpace(d.header.format) : options.colorspace;
    try {
        d.colour = ColourConverter(d.header.colorspace, kWorkingSpace);
    } catch (const Error& e) {
        throw Error(path, e.cause() + " in " + e.file());
    }
}

ProbeReader::~ProbeReader() = default;
const ProbeHeader& ProbeReader::header() const { return impl_->header; }
const ProbeStats& ProbeReader::stats() const { return impl_->stats; }

int ProbeReader::rowsPerBlock() const {
    const auto& spec = impl_->sources.front().spec;
    if (spec.tile_width > 0) return std::max(1, spec.tile_height);
    if (impl_->header.format == "openexr") return std::max(16, exrLinesPerChunk(impl_->header.compression));
    return 16;
}

void ProbeReader::readRows(int y0, int count, std::vector<float>& rgb) {
    Impl& d = *impl_;
    if (y0 < 0 || count < 0 || y0 + count > d.header.height) throw Error(d.header.path, "row range outside the image");
    const int w = d.header.width;
    rgb.resize(std::size_t(w) * count * 3);
    for (int done = 0; done < count;) {
        // The rows of this block that lie in one source (one face file).
        const int y = y0 + done, s = y / d.sourceRows, local = y % d.sourceRows;
        const int rows = std::min(count - done, d.sourceRows - local);
        Source& src = d.sources[s];
        src.read(local, local + rows);
        const int nch = src.spec.nchannels;
        for (int r = 0; r < rows; ++r)
            for (int x = 0; x < w; ++x) {
                const float* px = &src.raw[(std::size_t(r) * w + x) * nch];
                float* out = &rgb[(std::size_t(done + r) * w + x) * 3];
                bool negative = false;
                for (int c = 0; c < 3; ++c) {
                    float v = px[src.rgb[c]];
                    if (!std::isfinite(v)) {
                        if (d.options.nonfinite == NonFinite::Error)
                            throw Error(src.path, "pixel (" + std::to_string(x) + ", " + std::to_string(local + r) + ") " +
                                                      channelLabel(c) + " is " + (std::isnan(v) ? "NaN" : "Inf") +
                                                      " (--nonfinite zero replaces non-finite values by 0)");
                        ++d.stats.nonfiniteReplaced;
                        v = 0;
                    }
                    if (v < 0) ++d.stats.negativeSamples, negative = true;
                    out[c] = v;
                }
                if (negative) ++d.stats.negativePixels;
            }
        done += rows;
    }
    d.colour.apply(rgb.data(), (long long)w * count);
}

ProbeSummary summarizeProbe(ProbeReader& probe) {
    const ProbeHeader& h = probe.header();
    ProbeSummary s;
    s.min.fill(INFINITY);
    s.max.fill(-INFINITY);
    std::vector<float> rgb;
    std::int64_t texels = 0;
    for (int y0 = 0; y0 < h.height; y0 += probe.rowsPerBlock()) {
        const int rows = std::min(probe.rowsPerBlock(), h.height - y0);
        probe.readRows(y0, rows, rgb);
        for (int r = 0; r < rows; ++r) {
            std::array<double, 3> rowSum{}, rowPower{};
            for (int x = 0; x < h.width; ++x) {
                const double weight = texelGeometry(h.layout, x, y0 + r, h.width, h.height).solidAngle;
                if (weight == 0) continue;  // cross padding, outside the disc
                ++texels;
                for (int c = 0; c < 3; ++c) {
                    const double v = rgb[(std::size_t(r) * h.width + x) * 3 + c];
                    s.min[c] = std::min(s.min[c], v);
                    s.max[c] = std::max(s.max[c], v);
                    rowSum[c] += v;
                    rowPower[c] += v * weight;
                }
            }
            for (int c = 0; c < 3; ++c) s.mean[c] += rowSum[c], s.power[c] += rowPower[c];
        }
    }
    for (double& m : s.mean) m /= double(std::max<std::int64_t>(texels, 1));
    s.stats = probe.stats();
    return s;
}

}  // namespace shbake
