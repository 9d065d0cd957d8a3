// Writing images: the format follows the extension. EXR stays scene-linear
// (32-bit float, zip; written through OpenEXR) and carries `metadata` as
// string attributes; HDR is run-length Radiance RGBE (shbake's writer);
// PNG/JPEG go through the OCIO display transform (colour.h, sRGB by default)
// and are quantised to 8 bits, PNG through libpng with `metadata` as text
// chunks, JPEG through the OpenImageIO plugin. Written atomically (output.h).
#pragma once
#include <string>
#include <utility>
#include <vector>

namespace shbake {

using ImageMetadata = std::vector<std::pair<std::string, std::string>>;

// `pixels` holds width·height·channels linear Rec.709 values (channels 3 or 4,
// the 4th is alpha). Throws Error(path, ...) for an unknown extension or a
// failed write.
void writeImage(const std::string& path, int width, int height, int channels, const std::vector<float>& pixels,
                const ImageMetadata& metadata);

// The same, into the temporary of `out` (the format follows out.path()),
// left for the caller to commit: for outputs of several files that appear
// together or not at all.
class AtomicOutput;
void writeImage(AtomicOutput& out, int width, int height, int channels, const std::vector<float>& pixels,
                const ImageMetadata& metadata);

}  // namespace shbake
