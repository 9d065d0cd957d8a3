// Private to the library: PNG files through libpng itself (image_source.h),
// with error handlers that only record libpng's message and return control
// to shbake, so a damaged PNG gives one Error and libpng prints nothing.
// (OpenImageIO 2.4's handler returned to libpng, which then printed
// "libpng error: ..." on stderr and longjmp'd past OpenImageIO's frames.)
// The size is checked before any row is allocated. Memory: one row for a
// non-interlaced file; the whole image (in its 8- or 16-bit codes) for an
// interlaced one, whose rows arrive in seven passes.
#pragma once
#include <cstddef>

namespace shbake::detail {

// The first four bytes of the PNG signature: enough for a reader to take the
// file for a PNG, and so for libpng to complain of the other four (e.g. "PNG
// file corrupted by ASCII conversion").
inline bool looksLikePng(const unsigned char* p, std::size_t n) {
    return n >= 4 && p[0] == 0x89 && p[1] == 'P' && p[2] == 'N' && p[3] == 'G';
}

}  // namespace shbake::detail
