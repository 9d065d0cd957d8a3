// Private to the library: reading image files, one reader per format.
//
// The formats a bake needs most are read by shbake's own code on the
// format's reference library, linked into libshbake: OpenEXR through
// OpenEXR (exr_io.cpp), PNG through libpng (png_check.cpp) and Radiance RGBE
// by a small reader (hdr_io.cpp). Every other format (JPEG, TIFF, ...) goes
// through OpenImageIO, which lives in the plugin libshbake-oiio.so
// (oiio_plugin.cpp), loaded the first time such a file is opened: Debian's
// OpenImageIO pulls in ~260 libraries (GDAL, OpenCV, FFmpeg, ...) whose
// loading and binding cost 0.3 s and 100 MB at every start of the program.
// The format is chosen by the file's signature, whatever its extension; a
// file without a known signature goes to OpenImageIO (which also picks by
// content), except that one named .exr/.hdr/.png is refused by that
// format's reader (so each format has exactly one reader).
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "shbake/probe/image.h"

namespace shbake::detail {

// What an image file says about itself, before any pixel is read.
struct ImageInfo {
    std::string format;      // OpenImageIO's format names: "openexr", "hdr", "png", "jpeg", "tiff", ...
    int width = 0, height = 0;  // the data window
    int channels = 0;
    std::vector<std::string> channelNames;
    std::string pixelType;   // "half", "float", "uint8", "uint16", ... (the widest, when channels differ)
    bool floating = false;   // pixelType is a floating-point type
    std::string compression; // "zip", "dwab", ... ("" when the format has none)
    std::string colourSpace; // the colour space the file declares ("" when it says none): see colour.h
    int orientation = 1;     // EXIF-style: 1 as stored, 2 mirrored, 3 turned 180°, 4 flipped, 5-8 transposed
    int rowsPerBlock = 16;   // rows the decoder produces at once (its chunk or tile height)
    bool deep = false;       // deep (many samples per pixel) data
    bool volume = false;     // depth > 1
};

class ImageSource {
public:
    virtual ~ImageSource() = default;
    const ImageInfo& info() const { return info_; }
    // Stored rows [y0, y1) (file order: top down unless `orientation` says
    // otherwise), every channel, as interleaved floats (width · channels per
    // row) into `out`. 8- and 16-bit codes are scaled to [0, 1]. Rows are
    // asked for in increasing order. Throws Error(path, ...) on a read error.
    virtual void readRows(int y0, int y1, std::vector<float>& out) = 0;

protected:
    ImageInfo info_;
};

// Opens the image file at `path`. Refuses, before allocating by them, an
// OpenEXR data window or tile, or a Radiance or PNG size, over `maxPixels`
// ("WxH exceeds the limit of N pixels (--max-pixels)"). Throws Error(path,
// cause) when the file is missing, damaged or no image.
std::unique_ptr<ImageSource> openImage(const std::string& path, std::int64_t maxPixels);
// The same from bytes in memory (a glTF's embedded texture); `name` names it
// in messages. PNG here, other formats through OpenImageIO; OpenEXR and
// Radiance, which are no glTF texture formats, are refused.
std::unique_ptr<ImageSource> openImage(const std::string& name, const unsigned char* data, std::size_t size,
                                       std::int64_t maxPixels);

// The readers (each throws as openImage does).
std::unique_ptr<ImageSource> openExr(const std::string& path, std::int64_t maxPixels);
std::unique_ptr<ImageSource> openHdr(const std::string& path, std::int64_t maxPixels);
std::unique_ptr<ImageSource> openPng(const std::string& path, const unsigned char* data, std::size_t size,
                                     std::int64_t maxPixels);

// The writers: `pixels` holds width·height·channels values (channels 3 or 4,
// the 4th alpha); `tempPath` is the file written, `path` names it in
// messages. EXR: 32-bit float, zip, `metadata` as string attributes; HDR:
// run-length RGBE (3 channels); PNG: 8-bit codes (pixels already display
// values in [0, 1]), `metadata` as text chunks.
void writeExr(const std::string& path, const std::string& tempPath, int width, int height, int channels,
              const float* pixels, const ImageMetadata& metadata);
void writeHdr(const std::string& path, const std::string& tempPath, int width, int height, const float* pixels);
void writePng(const std::string& path, const std::string& tempPath, int width, int height, int channels,
              const float* pixels, const ImageMetadata& metadata);

// "WxH exceeds the limit of N pixels (--max-pixels)", with `what` before it.
[[noreturn]] void tooManyPixels(const std::string& path, std::int64_t w, std::int64_t h, std::int64_t maxPixels,
                                const std::string& what = "");

}  // namespace shbake::detail
