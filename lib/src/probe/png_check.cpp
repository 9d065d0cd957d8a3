#include "probe/png_check.h"

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include <png.h>

#include "probe/image_source.h"
#include "shbake/core/error.h"

namespace shbake::detail {
namespace {

// State that libpng's callbacks reach and that must outlive a longjmp: it
// lives outside the frames that call setjmp, as longjmp requires.
struct Stream {
    std::FILE* file = nullptr;            // the source or destination: a file, or
    const unsigned char* data = nullptr;  // bytes in memory
    std::size_t size = 0, at = 0;
    std::string error;                    // libpng's message
    std::jmp_buf fail;
};

[[noreturn]] void onError(png_structp png, png_const_charp message) {
    auto* s = static_cast<Stream*>(png_get_error_ptr(png));
    s->error = message ? message : "unknown libpng error";
    std::longjmp(s->fail, 1);
}
void onWarning(png_structp, png_const_charp) {}

void onRead(png_structp png, png_bytep out, png_size_t length) {
    auto* s = static_cast<Stream*>(png_get_io_ptr(png));
    std::size_t got = 0;
    if (s->file) {
        got = std::fread(out, 1, length, s->file);
    } else {
        got = std::min(length, s->size - s->at);
        std::memcpy(out, s->data + s->at, got);
        s->at += got;
    }
    if (got != length) png_error(png, "Read error: hit end of file");
}

class PngSource final : public ImageSource {
public:
    PngSource(const std::string& path, const unsigned char* data, std::size_t size, std::int64_t maxPixels)
        : path_(path) {
        if (!data) {
            file_.reset(std::fopen(path.c_str(), "rb"));
            if (!file_) throw Error(path, "cannot open the file");
            s_.file = file_.get();
        }
        s_.data = data, s_.size = size;
        png_ = png_create_read_struct(PNG_LIBPNG_VER_STRING, &s_, onError, onWarning);
        info_png_ = png_ ? png_create_info_struct(png_) : nullptr;
        // A throwing constructor runs no destructor: free libpng's state first.
        if (!info_png_) {
            png_destroy_read_struct(&png_, &info_png_, nullptr);
            throw Error(path, "out of memory");
        }
        if (!readHeader(maxPixels)) {
            png_destroy_read_struct(&png_, &info_png_, nullptr);
            if (tooLarge_) tooManyPixels(path, width_, height_, maxPixels);
            fail("");
        }
    }
    ~PngSource() override { png_destroy_read_struct(&png_, &info_png_, nullptr); }

    void readRows(int y0, int y1, std::vector<float>& out) override {
        const std::size_t values = std::size_t(info_.width) * info_.channels;
        out.resize(values * (y1 - y0));
        if (!decode(y0, y1, out.data())) fail("rows " + std::to_string(y0) + "-" + std::to_string(y1 - 1) + ": ");
    }

private:
    [[noreturn]] void fail(const std::string& where) { throw Error(path_, where + "PNG read error: " + s_.error); }

    bool readHeader(std::int64_t maxPixels) {
        if (setjmp(s_.fail)) return false;
        png_set_read_fn(png_, &s_, onRead);
        png_read_info(png_, info_png_);
        width_ = png_get_image_width(png_, info_png_);
        height_ = png_get_image_height(png_, info_png_);
        if (width_ * height_ > maxPixels) {
            tooLarge_ = true;
            return false;
        }
        // Every colour type as 8- or 16-bit grey, grey + alpha, RGB or RGBA
        // (palettes expanded, transparency as alpha), 16-bit codes in the
        // machine's byte order.
        const int type = png_get_color_type(png_, info_png_);
        if (type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png_);
        if (type == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(png_, info_png_) < 8) png_set_expand_gray_1_2_4_to_8(png_);
        if (png_get_valid(png_, info_png_, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png_);
        if (png_get_bit_depth(png_, info_png_) == 16) png_set_swap(png_);
        passes_ = png_set_interlace_handling(png_);
        png_read_update_info(png_, info_png_);
        ImageInfo& i = info_;
        i.format = "png";
        i.width = int(width_), i.height = int(height_);
        i.channels = png_get_channels(png_, info_png_);
        bytes_ = png_get_bit_depth(png_, info_png_) == 16 ? 2 : 1;
        static const std::vector<std::string> names[4] = {{"Y"}, {"Y", "A"}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
        i.channelNames = names[i.channels - 1];
        i.pixelType = bytes_ == 2 ? "uint16" : "uint8";
        if (png_get_valid(png_, info_png_, PNG_INFO_sRGB)) i.colourSpace = "sRGB";
        i.rowsPerBlock = 16;
        row_.resize(png_get_rowbytes(png_, info_png_));
        return true;
    }

    // Rows [y0, y1) as floats into `out`; false on a libpng error. The
    // rows are read in a frame of their own: no local of the frame that
    // calls setjmp changes before a longjmp can come.
    bool decode(int y0, int y1, float* out) {
        if (setjmp(s_.fail)) return false;
        readRows(y0, y1, out);
        return true;
    }

    [[gnu::noinline]] void readRows(int y0, int y1, float* out) {
        const std::size_t values = std::size_t(info_.width) * info_.channels, rowBytes = row_.size();
        auto convert = [&](const png_byte* row, float* to) {
            if (bytes_ == 1)
                for (std::size_t k = 0; k < values; ++k) to[k] = float(row[k]) * (1.0f / 255.0f);
            else
                for (std::size_t k = 0; k < values; ++k) {
                    std::uint16_t v;
                    std::memcpy(&v, row + 2 * k, 2);
                    to[k] = float(v) * (1.0f / 65535.0f);
                }
        };
        if (passes_ > 1) {  // interlaced: every pass over the whole image first
            if (image_.empty()) {
                image_.resize(rowBytes * info_.height);
                for (int pass = 0; pass < passes_; ++pass)
                    for (int y = 0; y < info_.height; ++y) png_read_row(png_, image_.data() + rowBytes * y, nullptr);
                png_read_end(png_, nullptr);
            }
            for (int y = y0; y < y1; ++y) convert(image_.data() + rowBytes * y, out + values * (y - y0));
            return;
        }
        for (; next_ < y1; ++next_) {
            png_read_row(png_, row_.data(), nullptr);
            if (next_ >= y0) convert(row_.data(), out + values * (next_ - y0));
        }
        if (next_ == info_.height && !ended_) {
            png_read_end(png_, nullptr);  // the chunks after the pixels: a damaged one is an error too
            ended_ = true;
        }
    }

    std::string path_;
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> file_{nullptr, &std::fclose};
    Stream s_;
    png_structp png_ = nullptr;
    png_infop info_png_ = nullptr;
    std::int64_t width_ = 0, height_ = 0;
    bool tooLarge_ = false, ended_ = false;
    int passes_ = 1, bytes_ = 1, next_ = 0;
    std::vector<png_byte> row_, image_;
};

struct Writer {
    Stream s;
    png_structp png = nullptr;
    png_infop info = nullptr;
    std::vector<png_text> text;
    std::vector<png_byte> row;
};

bool writeRows(Writer& w, int width, int height, int channels, const float* pixels, const ImageMetadata& metadata) {
    if (setjmp(w.s.fail)) return false;
    png_init_io(w.png, w.s.file);
    png_set_IHDR(w.png, w.info, png_uint_32(width), png_uint_32(height), 8,
                 channels == 4 ? PNG_COLOR_TYPE_RGB_ALPHA : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    for (const auto& [key, value] : metadata) {
        if (value.empty()) continue;
        png_text t{};
        t.compression = PNG_TEXT_COMPRESSION_NONE;
        t.key = const_cast<char*>(key.c_str());
        t.text = const_cast<char*>(value.c_str());
        t.text_length = value.size();
        w.text.push_back(t);
    }
    if (!w.text.empty()) png_set_text(w.png, w.info, w.text.data(), int(w.text.size()));
    png_write_info(w.png, w.info);
    const std::size_t values = std::size_t(width) * channels;
    w.row.resize(values);
    for (int y = 0; y < height; ++y) {
        // Nearest 8-bit code of a display value in [0, 1].
        for (std::size_t k = 0; k < values; ++k)
            w.row[k] = png_byte(std::clamp(pixels[values * y + k], 0.0f, 1.0f) * 255.0f + 0.5f);
        png_write_row(w.png, w.row.data());
    }
    png_write_end(w.png, nullptr);
    return true;
}

}  // namespace

std::unique_ptr<ImageSource> openPng(const std::string& path, const unsigned char* data, std::size_t size,
                                     std::int64_t maxPixels) {
    return std::make_unique<PngSource>(path, data, size, maxPixels);
}

void writePng(const std::string& path, const std::string& tempPath, int width, int height, int channels,
              const float* pixels, const ImageMetadata& metadata) {
    Writer w;
    const std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(tempPath.c_str(), "wb"), &std::fclose);
    if (!f) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
    w.s.file = f.get();
    w.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &w.s, onError, onWarning);
    w.info = w.png ? png_create_info_struct(w.png) : nullptr;
    const bool ok = w.info && writeRows(w, width, height, channels, pixels, metadata);
    png_destroy_write_struct(&w.png, &w.info);
    if (!ok) throw Error(path, "cannot write: " + (w.s.error.empty() ? std::string("out of memory") : w.s.error));
    if (std::ferror(f.get())) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
}

}  // namespace shbake::detail
