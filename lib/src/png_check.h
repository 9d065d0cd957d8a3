// Private to the library: a silent, complete libpng decode of a PNG before
// OpenImageIO reads it.
//
// OpenImageIO 2.4's PNG error handler returns to libpng, which then prints
// "libpng error: ..." on stderr itself and longjmps past OpenImageIO's
// frames (leaking the error string). A damaged PNG would so put a stray line
// beside shbake's one-line error. Decoding it first with handlers that only
// record the message catches every such error: an image that decodes here
// decodes in OpenImageIO (the same libpng). Memory: one row.
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

namespace shbake {

struct PngCheck {
    std::string error;       // "PNG read error: <libpng's message>", or "" when it decodes
    bool tooLarge = false;   // width × height over the limit (then not decoded; error empty)
    std::int64_t width = 0, height = 0;
    bool ok() const { return error.empty() && !tooLarge; }
};

// The first four bytes of the PNG signature: enough for OpenImageIO to take
// the file for a PNG, and so for libpng to complain of the other four
// (e.g. "PNG file corrupted by ASCII conversion").
inline bool looksLikePng(const unsigned char* p, std::size_t n) {
    return n >= 4 && p[0] == 0x89 && p[1] == 'P' && p[2] == 'N' && p[3] == 'G';
}

// From the current position of `file`.
PngCheck checkPng(std::FILE* file, std::int64_t maxPixels);
PngCheck checkPng(const unsigned char* data, std::size_t size, std::int64_t maxPixels);

}  // namespace shbake
