// Light probes: reading environment images as scene-linear Rec.709 radiance,
// a block of rows at a time (memory does not grow with the image height).
// Where each texel looks and its solid angle: layout.h.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <optional>
#include <vector>

#include "shbake/probe/layout.h"
#include "shbake/probe/probe_stats.h"

namespace shbake {

enum class NonFinite { Error, Zero };

// Images larger than this many pixels are refused before any allocation.
constexpr std::int64_t kDefaultMaxPixels = std::int64_t(1) << 30;

struct ProbeOptions {
    std::string colorspace;          // "" = as the file says, else by pixel type (colour.h: defaultColourSpace)
    NonFinite nonfinite = NonFinite::Error;
    std::int64_t maxPixels = kDefaultMaxPixels;
    std::optional<Layout> layout;    // unset = detected from the aspect ratio
    // Six square face files +X −X +Y −Y +Z −Z (Layout::Faces); the reader
    // then presents them as one vertical strip, n wide and 6n high.
    std::vector<std::string> faces;
};

// The six face paths of a pattern with "{face}" (replaced by px nx py ny pz
// nz), or of six comma-separated paths. Throws Error(pattern, ...) otherwise.
std::vector<std::string> facePaths(const std::string& patternOrList);

// What the file says about itself, before any pixel is read.
struct ProbeHeader {
    std::string path;
    std::string format;       // OpenImageIO's format names: "openexr", "hdr", "png", "jpeg", "tiff", ...
    int width = 0, height = 0;
    int channels = 0;         // channels in the file
    std::vector<std::string> channelNames;
    std::string pixelType;    // "half", "float", "uint8", ...
    std::string compression;  // "dwab", "zip", ... ("" when the format has none)
    std::string colorspace;   // the colour space the pixels are converted from
    Layout layout = Layout::LatLong;
};

// What reading the pixels found.
class ProbeReader {
public:
    // Opens and checks the header; throws Error("path", cause) on an
    // unreadable, truncated, wrong-type, absurdly large or wrong-layout file.
    // With options.faces set, `path` only names the probe in messages.
    ProbeReader(const std::string& path, const ProbeOptions& options);
    ~ProbeReader();
    const ProbeHeader& header() const;
    const ProbeStats& stats() const;
    // Rows [y0, y0 + count) as interleaved linear RGB floats (W·count·3),
    // in order: call with increasing y0. Throws Error on a read failure or
    // a non-finite value under NonFinite::Error, naming the pixel.
    void readRows(int y0, int count, std::vector<float>& rgb);
    // A good number of rows to read at once (the file's chunk size, ≥ 1).
    int rowsPerBlock() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Per-channel statistics of a whole probe, read once (for `shbake info`).
struct ProbeSummary {
    std::array<double, 3> min{}, max{}, mean{};
    std::array<double, 3> power{};  // ∫ L dω per channel (texel solid angles, layout.h)
    ProbeStats stats;
};
ProbeSummary summarizeProbe(ProbeReader& probe);

}  // namespace shbake
