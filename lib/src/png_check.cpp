#include "png_check.h"

#include <algorithm>
#include <csetjmp>
#include <cstring>
#include <vector>

#include <png.h>

namespace shbake {
namespace {

struct Decode {
    std::FILE* file = nullptr;                 // the source: a file, or
    const unsigned char* data = nullptr;       // bytes in memory
    std::size_t size = 0, at = 0;
    std::int64_t maxPixels = 0;
    PngCheck result;
    std::vector<png_byte> row;
    std::jmp_buf fail;
};

[[noreturn]] void onError(png_structp png, png_const_charp message) {
    auto* d = static_cast<Decode*>(png_get_error_ptr(png));
    d->result.error = "PNG read error: " + std::string(message ? message : "unknown libpng error");
    std::longjmp(d->fail, 1);
}

void onRead(png_structp png, png_bytep out, png_size_t length) {
    auto* d = static_cast<Decode*>(png_get_io_ptr(png));
    std::size_t got = 0;
    if (d->file) {
        got = std::fread(out, 1, length, d->file);
    } else {
        got = std::min(length, d->size - d->at);
        std::memcpy(out, d->data + d->at, got);
        d->at += got;
    }
    if (got != length) png_error(png, "Read error: hit end of file");
}

// Decodes every row; false on failure. Everything it changes after setjmp
// lives in *d, outside this frame, as longjmp requires.
bool decodeRows(png_structp png, png_infop info, Decode* d) {
    if (setjmp(d->fail)) return false;
    png_set_read_fn(png, d, onRead);
    png_read_info(png, info);
    d->result.width = png_get_image_width(png, info);
    d->result.height = png_get_image_height(png, info);
    if (d->result.width * d->result.height > d->maxPixels) {
        d->result.tooLarge = true;
        return false;
    }
    const int passes = png_set_interlace_handling(png);
    png_read_update_info(png, info);
    d->row.resize(png_get_rowbytes(png, info));
    for (int pass = 0; pass < passes; ++pass)
        for (std::int64_t y = 0; y < d->result.height; ++y) png_read_row(png, d->row.data(), nullptr);
    png_read_end(png, nullptr);
    return true;
}

PngCheck run(Decode& d) {
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &d, onError, [](png_structp, png_const_charp) {});
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!info) d.result.error = "out of memory";
    else decodeRows(png, info, &d);
    png_destroy_read_struct(&png, &info, nullptr);
    return d.result;
}

}  // namespace

PngCheck checkPng(std::FILE* file, std::int64_t maxPixels) {
    Decode d;
    d.file = file;
    d.maxPixels = maxPixels;
    return run(d);
}

PngCheck checkPng(const unsigned char* data, std::size_t size, std::int64_t maxPixels) {
    Decode d;
    d.data = data, d.size = size;
    d.maxPixels = maxPixels;
    return run(d);
}

}  // namespace shbake
