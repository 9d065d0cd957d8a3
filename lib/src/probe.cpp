#include "shbake/probe.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <OpenImageIO/imageio.h>

#include "shbake/colour.h"
#include "shbake/error.h"

namespace shbake {

const char* layoutName(Layout l) {
    switch (l) {
    case Layout::LatLong: return "latlong";
    }
    return "?";
}

std::array<double, 3> latlongDirection(double u, double v) {
    const double theta = std::numbers::pi * v, phi = 2 * std::numbers::pi * u;
    const double st = std::sin(theta);
    return {-st * std::cos(phi), std::cos(theta), -st * std::sin(phi)};
}

double latlongSolidAngle(int row, int width, int height) {
    const double t0 = std::numbers::pi * row / height, t1 = std::numbers::pi * (row + 1) / height;
    return 2 * std::numbers::pi / width * (std::cos(t0) - std::cos(t1));
}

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

const char* channelLabel(int c) { return c == 0 ? "R" : c == 1 ? "G" : "B"; }

}  // namespace

struct ProbeReader::Impl {
    ProbeHeader header;
    ProbeStats stats;
    ProbeOptions options;
    std::unique_ptr<OIIO::ImageInput> in;
    OIIO::ImageSpec spec;
    std::array<int, 3> source{};  // file channel feeding R, G, B
    ColourConverter colour{kWorkingSpace, kWorkingSpace};
    std::vector<float> raw;       // one block of rows in the file's channels

    void readFileRows(int y0, int y1);
};

ProbeReader::ProbeReader(const std::string& path, const ProbeOptions& options) : impl_(std::make_unique<Impl>()) {
    Impl& d = *impl_;
    d.options = options;
    d.header.path = path;
    d.in = OIIO::ImageInput::open(path);
    if (!d.in) throw Error(path, firstLine(OIIO::geterror()));
    d.spec = d.in->spec();
    const auto& spec = d.spec;
    d.header.format = d.in->format_name();
    d.header.width = spec.width;
    d.header.height = spec.height;
    d.header.channels = spec.nchannels;
    d.header.channelNames = spec.channelnames;
    d.header.pixelType = spec.format.c_str();
    d.header.compression = spec.get_string_attribute("compression");

    if (spec.deep) throw Error(path, "deep images are not light probes");
    if (spec.depth > 1) throw Error(path, "volume images are not light probes");
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0) throw Error(path, "image has no pixels");
    const std::int64_t pixels = std::int64_t(spec.width) * spec.height;
    if (pixels > options.maxPixels)
        throw Error(path, std::to_string(spec.width) + "x" + std::to_string(spec.height) + " exceeds the limit of " +
                              std::to_string(options.maxPixels) + " pixels (--max-pixels)");
    if (spec.width != 2 * spec.height)
        throw Error(path, "aspect ratio " + std::to_string(spec.width) + ":" + std::to_string(spec.height) +
                              " fits no supported layout (latlong needs 2:1)");
    d.header.layout = Layout::LatLong;

    // R, G, B by name; else luminance (Y) or a single channel replicated;
    // else the first three channels.
    int r = findChannel(spec, {"R", "red"}), g = findChannel(spec, {"G", "green"}), b = findChannel(spec, {"B", "blue"});
    if (r < 0 || g < 0 || b < 0) {
        const int y = findChannel(spec, {"Y", "L"});
        if (y >= 0 || spec.nchannels < 3) {
            r = g = b = std::max(y, 0);
        } else {
            r = 0, g = 1, b = 2;
        }
    }
    d.source = {r, g, b};

    d.header.colorspace = options.colorspace.empty() ? defaultColourSpace(d.header.format) : options.colorspace;
    d.colour = ColourConverter(d.header.colorspace, kWorkingSpace);
}

ProbeReader::~ProbeReader() = default;
const ProbeHeader& ProbeReader::header() const { return impl_->header; }
const ProbeStats& ProbeReader::stats() const { return impl_->stats; }

int ProbeReader::rowsPerBlock() const {
    const auto& spec = impl_->spec;
    if (spec.tile_width > 0) return std::max(1, spec.tile_height);
    if (impl_->header.format == "openexr") return std::max(16, exrLinesPerChunk(impl_->header.compression));
    return 16;
}

// Rows [y0, y1) of every file channel into `raw`, as float.
void ProbeReader::Impl::readFileRows(int y0, int y1) {
    const std::size_t rowValues = std::size_t(spec.width) * spec.nchannels;
    bool ok;
    if (spec.tile_width > 0) {
        // Tiles must be read whole: read the tile rows covering [y0, y1).
        const int th = spec.tile_height;
        const int t0 = y0 / th * th, t1 = std::min(spec.height, (y1 + th - 1) / th * th);
        std::vector<float> tiles(rowValues * (t1 - t0));
        ok = in->read_tiles(0, 0, spec.x, spec.x + spec.width, spec.y + t0, spec.y + t1, spec.z, spec.z + 1, 0,
                            spec.nchannels, OIIO::TypeFloat, tiles.data());
        raw.assign(tiles.begin() + std::ptrdiff_t(rowValues) * (y0 - t0), tiles.begin() + std::ptrdiff_t(rowValues) * (y1 - t0));
    } else {
        raw.resize(rowValues * (y1 - y0));
        ok = in->read_scanlines(0, 0, spec.y + y0, spec.y + y1, spec.z, 0, spec.nchannels, OIIO::TypeFloat, raw.data());
    }
    if (!ok) {
        std::string msg = in->geterror();
        if (msg.empty()) msg = OIIO::geterror();
        throw Error(header.path, "rows " + std::to_string(y0) + "-" + std::to_string(y1 - 1) + ": " + firstLine(msg));
    }
}

void ProbeReader::readRows(int y0, int count, std::vector<float>& rgb) {
    Impl& d = *impl_;
    if (y0 < 0 || count < 0 || y0 + count > d.spec.height)
        throw Error(d.header.path, "row range outside the image");
    d.readFileRows(y0, y0 + count);
    const int w = d.spec.width, nch = d.spec.nchannels;
    rgb.resize(std::size_t(w) * count * 3);
    for (int r = 0; r < count; ++r) {
        for (int x = 0; x < w; ++x) {
            const float* px = &d.raw[(std::size_t(r) * w + x) * nch];
            float* out = &rgb[(std::size_t(r) * w + x) * 3];
            bool negative = false;
            for (int c = 0; c < 3; ++c) {
                float v = px[d.source[c]];
                if (!std::isfinite(v)) {
                    if (d.options.nonfinite == NonFinite::Error)
                        throw Error(d.header.path, "pixel (" + std::to_string(x) + ", " + std::to_string(y0 + r) + ") " +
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
    }
    d.colour.apply(rgb.data(), (long long)w * count);
}

ProbeSummary summarizeProbe(ProbeReader& probe) {
    const ProbeHeader& h = probe.header();
    ProbeSummary s;
    s.min.fill(INFINITY);
    s.max.fill(-INFINITY);
    std::vector<float> rgb;
    for (int y0 = 0; y0 < h.height; y0 += probe.rowsPerBlock()) {
        const int rows = std::min(probe.rowsPerBlock(), h.height - y0);
        probe.readRows(y0, rows, rgb);
        for (int r = 0; r < rows; ++r) {
            const double weight = latlongSolidAngle(y0 + r, h.width, h.height);
            std::array<double, 3> rowSum{};
            for (int x = 0; x < h.width; ++x)
                for (int c = 0; c < 3; ++c) {
                    const double v = rgb[(std::size_t(r) * h.width + x) * 3 + c];
                    s.min[c] = std::min(s.min[c], v);
                    s.max[c] = std::max(s.max[c], v);
                    rowSum[c] += v;
                }
            for (int c = 0; c < 3; ++c) s.mean[c] += rowSum[c], s.power[c] += rowSum[c] * weight;
        }
    }
    for (double& m : s.mean) m /= double(h.width) * h.height;
    s.stats = probe.stats();
    return s;
}

}  // namespace shbake
