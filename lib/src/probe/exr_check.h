// Private to the library: a walk over an OpenEXR file's header attributes
// before OpenEXR reads it (exr_io.cpp).
//
// OpenEXR 3.1 allocates while it reads a header, by what the file claims:
// each attribute value at its stated size (2 GB for a 500-byte file), a
// preview image by its width × height, each string of a string vector by
// its length; then the offset table by the data window's height and tile
// buffers by the tile size. The walk reads the header as OpenEXR does
// (Header::readFrom: names of up to 255 bytes of anything but NUL, then each
// value as its type reads it) and refuses, before any of that, a value
// larger than what follows it in the file, a value whose type reads another
// number of bytes than the file states (OpenEXR would then read the rest of
// the header out of step), and a data window or tile over the pixel limit.
// Memory: one attribute name and a few bytes of value.
#pragma once
#include <cstdint>
#include <cstdio>
#include <string>

namespace shbake {

struct ExrCheck {
    std::string error;              // "OpenEXR header ...: <why>", or ""
    bool tooLarge = false;          // a data window or tile of width × height over the limit
    bool tile = false;              // which of the two
    std::int64_t width = 0, height = 0;
    bool ok() const { return error.empty() && !tooLarge; }
};

// `file` holds an OpenEXR file (magic number included). A version field
// OpenEXR does not read, or a header that ends early, passes: OpenEXR then
// reports it before it allocates anything.
ExrCheck checkExrHeader(std::FILE* file, std::int64_t maxPixels);

}  // namespace shbake
