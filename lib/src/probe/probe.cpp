#include "shbake/probe/probe.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <strings.h>

#include "probe/image_source.h"
#include "shbake/probe/colour.h"
#include "shbake/core/error.h"

namespace shbake {

namespace {

int findChannel(const std::vector<std::string>& names, std::initializer_list<const char*> wanted) {
    for (int c = 0; c < int(names.size()); ++c)
        for (const char* n : wanted)
            if (strcasecmp(names[c].c_str(), n) == 0) return c;
    return -1;
}

const char* channelLabel(int c) { return c == 0 ? "R" : c == 1 ? "G" : "B"; }

// One image file: its decoder (image_source.h), and which of its channels
// feed R, G, B.
struct Source {
    std::string path;
    std::unique_ptr<detail::ImageSource> in;
    std::array<int, 3> rgb{};
    std::vector<float> raw;  // a block of rows in the file's channels
    bool flipX = false, flipY = false;  // from the file's EXIF-style Orientation

    Source(const std::string& p, std::int64_t maxPixels) : path(p), in(detail::openImage(p, maxPixels)) {
        const detail::ImageInfo& spec = in->info();
        if (spec.deep) throw Error(path, "deep images are not light probes");
        if (spec.volume) throw Error(path, "volume images are not light probes");
        if (spec.width <= 0 || spec.height <= 0 || spec.channels <= 0) throw Error(path, "image has no pixels");
        // The readers return pixels as stored and report how to display them.
        const int orientation = spec.orientation;
        if (orientation < 1 || orientation > 4)
            throw Error(path, "Orientation " + std::to_string(orientation) +
                                  " (stored transposed or turned 90 degrees) is not supported; "
                                  "save it upright (oiiotool IN --reorient -o OUT)");
        flipX = orientation == 2 || orientation == 3;
        flipY = orientation == 3 || orientation == 4;
        const std::int64_t pixels = std::int64_t(spec.width) * spec.height;
        if (pixels > maxPixels) detail::tooManyPixels(path, spec.width, spec.height, maxPixels);
        // R, G, B by name; else luminance (Y) or a single channel replicated;
        // else the first three channels.
        const auto& names = spec.channelNames;
        int r = findChannel(names, {"R", "red"}), g = findChannel(names, {"G", "green"}), b = findChannel(names, {"B", "blue"});
        if (r < 0 || g < 0 || b < 0) {
            const int y = findChannel(names, {"Y", "L"});
            if (y >= 0 || spec.channels < 3) r = g = b = std::max(y, 0);
            else r = 0, g = 1, b = 2;
        }
        rgb = {r, g, b};
    }

    const detail::ImageInfo& spec() const { return in->info(); }

    // Rows [y0, y1) (top down, as displayed) of every channel into `raw`, as float.
    void read(int y0, int y1) {
        const int h = spec().height, w = spec().width;
        if (flipY) in->readRows(h - y1, h - y0, raw);
        else in->readRows(y0, y1, raw);
        const std::size_t nch = std::size_t(spec().channels), rowValues = std::size_t(w) * nch, rows = std::size_t(y1 - y0);
        if (flipY)
            for (std::size_t r = 0; r < rows / 2; ++r)
                std::swap_ranges(raw.begin() + r * rowValues, raw.begin() + (r + 1) * rowValues,
                                 raw.begin() + (rows - 1 - r) * rowValues);
        if (flipX)
            for (std::size_t r = 0; r < rows; ++r)
                for (std::size_t a = 0, b = w - 1; a < b; ++a, --b)
                    std::swap_ranges(raw.begin() + r * rowValues + a * nch, raw.begin() + r * rowValues + (a + 1) * nch,
                                     raw.begin() + r * rowValues + b * nch);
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
            const auto& spec = d.sources.back().spec();
            const auto& first = d.sources.front().spec();
            if (spec.width != spec.height) throw Error(f, "a cube face must be square");
            if (spec.width != first.width || spec.channels != first.channels)
                throw Error(f, "faces differ in size or channels from " + options.faces.front());
        }
        d.header.layout = Layout::Faces;
    } else {
        d.sources.emplace_back(path, options.maxPixels);
    }
    const detail::ImageInfo& spec = d.sources.front().spec();
    d.sourceRows = spec.height;
    d.header.format = spec.format;
    d.header.width = spec.width;
    d.header.height = spec.height * int(d.sources.size());
    d.header.channels = spec.channels;
    d.header.channelNames = spec.channelNames;
    d.header.pixelType = spec.pixelType;
    d.header.compression = spec.compression;
    if (d.sources.size() == 1) {
        d.header.layout = options.layout ? *options.layout : detectLayout(d.header.width, d.header.height, path);
        if (d.header.layout == Layout::Faces) throw Error(path, "--layout faces needs --faces with six files");
    }
    checkLayout(d.header.layout, d.header.width, d.header.height, path);
    d.header.colorspace = options.colorspace.empty() ? defaultColourSpace(spec.floating, spec.colourSpace) : options.colorspace;
    try {
        d.colour = ColourConverter(d.header.colorspace, kWorkingSpace);
    } catch (const Error& e) {
        throw Error(path, e.cause() + " in " + e.file());
    }
}

ProbeReader::~ProbeReader() = default;
const ProbeHeader& ProbeReader::header() const { return impl_->header; }
const ProbeStats& ProbeReader::stats() const { return impl_->stats; }

int ProbeReader::rowsPerBlock() const { return impl_->sources.front().spec().rowsPerBlock; }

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
        const int nch = src.spec().channels;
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
