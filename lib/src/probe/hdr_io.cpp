// Radiance RGBE (.hdr) files (image_source.h), after Greg Ward's format
// (Radiance's color.c; Bruce Walter's rgbe.c is the reference most readers
// follow): a text header of lines up to an empty one ("#?RADIANCE",
// "FORMAT=32-bit_rle_rgbe", EXPOSURE and comments, which change no pixel
// value), a resolution line ("-Y H +X W": rows top down, columns left to
// right), then per scanline either flat RGBE pixels or, for widths 8 to
// 32767, the run-length form: 2 2 W>>8 W&255, then each of the four
// components as runs (count > 128: count − 128 copies of one byte) and
// literals (count ≤ 128 bytes). A pixel (r, g, b, e) is (r, g, b) · 2^(e−136),
// 0 when e = 0. A small reader of its own: a block of rows at a time, every
// run checked against the row before it is written, the size checked
// before anything is allocated.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

#include "probe/image_source.h"
#include "shbake/core/error.h"

namespace shbake::detail {

namespace {

// 2^(e−136) for each exponent byte e (0 for e = 0): exact powers of two,
// computed once.
const std::array<float, 256>& exponentScales() {
    static const std::array<float, 256> scales = [] {
        std::array<float, 256> s{};
        for (int e = 1; e < 256; ++e) s[e] = float(std::ldexp(1.0, e - 136));
        return s;
    }();
    return scales;
}

constexpr std::size_t kMaxHeaderBytes = 1 << 16;  // Radiance writes a few hundred; the limit only stops runaway text

class HdrSource final : public ImageSource {
public:
    HdrSource(const std::string& path, std::int64_t maxPixels) : path_(path) {
        file_.reset(std::fopen(path.c_str(), "rb"));
        if (!file_) throw Error(path, "cannot open the file");
        std::string line;
        if (!readLine(line) || !line.starts_with("#?"))
            throw Error(path, "RGBE read error: not a Radiance file (it does not start with #?)");
        for (;;) {
            if (!readLine(line)) throw Error(path, "RGBE read error: the header has no end (no empty line)");
            if (line.empty()) break;
            if (line.starts_with("FORMAT=") && line != "FORMAT=32-bit_rle_rgbe")
                throw Error(path, "RGBE format error: " + line.substr(0, 80) + " is not supported (FORMAT=32-bit_rle_rgbe is)");
        }
        if (!readLine(line)) throw Error(path, "RGBE read error: no resolution line");
        char a[3] = {}, b[3] = {};
        long long n1 = 0, n2 = 0;
        char rest = 0;
        if (std::sscanf(line.c_str(), "%2s %lld %2s %lld %c", a, &n1, b, &n2, &rest) != 4 ||
            !((a[1] == 'Y' && b[1] == 'X') || (a[1] == 'X' && b[1] == 'Y')) || (a[0] != '-' && a[0] != '+') ||
            (b[0] != '-' && b[0] != '+'))
            throw Error(path, "RGBE format error: resolution line '" + line.substr(0, 80) + "' is not '-Y H +X W'");
        const bool yMajor = a[1] == 'Y';
        const long long h = yMajor ? n1 : n2, w = yMajor ? n2 : n1;
        if (w <= 0 || h <= 0) throw Error(path, "image has no pixels (" + line.substr(0, 80) + ")");
        if (w > maxPixels / h) tooManyPixels(path, w, h, maxPixels);
        // EXIF-style orientation of the stored rows: -Y +X is as displayed.
        const bool down = (yMajor ? a[0] : b[0]) == '-', right = (yMajor ? b[0] : a[0]) == '+';
        ImageInfo& i = info_;
        i.format = "hdr";
        i.width = int(w), i.height = int(h), i.channels = 3;
        i.channelNames = {"R", "G", "B"};
        i.pixelType = "float";
        i.floating = true;
        i.orientation = yMajor ? (down ? (right ? 1 : 2) : (right ? 4 : 3)) : 5;
        i.rowsPerBlock = 16;
    }

    void readRows(int y0, int y1, std::vector<float>& out) override {
        const std::size_t w = std::size_t(info_.width), rowBytes = w * 4;
        out.resize(w * 3 * (y1 - y0));
        rgbe_.resize(rowBytes);  // not before: the caller checks the size first
        // Rows come in file order. A file stored bottom up is read from its
        // last rows first (probe.cpp turns it upright block by block): its
        // RGBE bytes are then decoded whole on the first call.
        const bool whole = info_.orientation == 3 || info_.orientation == 4;
        if (whole && all_.empty()) {
            all_.resize(rowBytes * info_.height);
            for (; next_ < info_.height; ++next_) {
                readScanline(next_);
                std::copy(rgbe_.begin(), rgbe_.end(), all_.begin() + std::ptrdiff_t(rowBytes) * next_);
            }
        }
        for (int y = whole ? y0 : next_; y < y1; ++y) {
            const unsigned char* row;
            if (whole) {
                row = all_.data() + rowBytes * y;
            } else {
                readScanline(next_++);
                if (y < y0) continue;
                row = rgbe_.data();
            }
            float* to = out.data() + w * 3 * (y - y0);
            const std::array<float, 256>& scales = exponentScales();
            for (std::size_t x = 0; x < w; ++x) {
                const unsigned char* p = row + 4 * x;
                const float scale = scales[p[3]];
                for (int c = 0; c < 3; ++c) to[3 * x + c] = float(p[c]) * scale;  // exact: 8 bits times a power of 2
            }
        }
    }

private:
    bool readLine(std::string& line) {
        line.clear();
        for (int c; (c = std::fgetc(file_.get())) != EOF;) {
            if (++headerBytes_ > kMaxHeaderBytes) return false;
            if (c == '\n') return true;
            line.push_back(char(c));
        }
        return false;
    }

    [[noreturn]] void cutShort(int y) { throw Error(path_, "Read error on scanline " + std::to_string(y) + ": the file ends early"); }

    void readBytes(unsigned char* p, std::size_t n, int y) {
        if (std::fread(p, 1, n, file_.get()) != n) cutShort(y);
    }

    int readByte(int y) {
        const int c = getc_unlocked(file_.get());  // one reader per file: no other thread locks it
        if (c == EOF) cutShort(y);
        return c;
    }

    // Scanline y into rgbe_ (width × 4 bytes, interleaved).
    void readScanline(int y) {
        const int w = info_.width;
        unsigned char* px = rgbe_.data();
        if (w < 8 || w > 0x7fff) return readBytes(px, std::size_t(w) * 4, y);
        readBytes(px, 4, y);
        if (px[0] != 2 || px[1] != 2 || (px[2] & 0x80)) return readBytes(px + 4, std::size_t(w - 1) * 4, y);  // flat
        if ((px[2] << 8 | px[3]) != w)
            throw Error(path_, "RGBE format error on scanline " + std::to_string(y) + ": wrong scanline width " +
                                   std::to_string(px[2] << 8 | px[3]) + " (the header says " + std::to_string(w) + ")");
        // Each component is stored whole before the next: decode it into
        // `line_`, then interleave.
        line_.resize(std::size_t(w));
        for (int c = 0; c < 4; ++c) {
            for (int x = 0; x < w;) {
                const int count = readByte(y);
                const bool run = count > 128;
                const int n = run ? count - 128 : count;
                if (n == 0 || n > w - x)
                    throw Error(path_, "RGBE format error on scanline " + std::to_string(y) +
                                           ": bad scanline data (a run of " + std::to_string(n) + " at column " +
                                           std::to_string(x) + " of " + std::to_string(w) + ")");
                if (run) {
                    std::fill_n(line_.data() + x, n, (unsigned char)readByte(y));
                } else {
                    readBytes(line_.data() + x, std::size_t(n), y);
                }
                x += n;
            }
            for (int x = 0; x < w; ++x) px[4 * x + c] = line_[x];
        }
    }

    std::string path_;
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> file_{nullptr, &std::fclose};
    std::size_t headerBytes_ = 0;
    int next_ = 0;  // the next stored scanline
    std::vector<unsigned char> rgbe_, line_;  // one scanline: RGBE interleaved, one component
    std::vector<unsigned char> all_;          // every scanline, for a file stored bottom up
};

// Walter's float2rgbe: the exponent of the largest component, mantissas
// truncated to 8 bits.
void toRgbe(const float* rgb, unsigned char* out) {
    const float v = std::max({rgb[0], rgb[1], rgb[2]});
    if (!(v >= 1e-32f)) {  // also NaN
        std::memset(out, 0, 4);
        return;
    }
    int e;
    const float scale = float(std::frexp(v, &e) * 256.0 / v);
    for (int c = 0; c < 3; ++c) out[c] = (unsigned char)(std::max(rgb[c], 0.0f) * scale);
    out[3] = (unsigned char)(e + 128);
}

// Walter's RGBE_WriteBytes_RLE: runs of at least 4 equal bytes (up to 127)
// as runs, a short run just before such a run as a run, the rest as
// literals of up to 128 bytes.
void writeComponentRle(const unsigned char* data, int n, std::string& out) {
    constexpr int kMinRun = 4;
    for (int cur = 0; cur < n;) {
        int begin = cur, run = 0, oldRun = 0;
        while (run < kMinRun && begin < n) {
            begin += run;
            oldRun = run;
            run = 1;
            while (begin + run < n && run < 127 && data[begin] == data[begin + run]) ++run;
        }
        if (oldRun > 1 && oldRun == begin - cur) {
            out += char(128 + oldRun);
            out += char(data[cur]);
            cur = begin;
        }
        while (cur < begin) {
            const int literal = std::min(begin - cur, 128);
            out += char(literal);
            out.append(reinterpret_cast<const char*>(data + cur), std::size_t(literal));
            cur += literal;
        }
        if (run >= kMinRun) {
            out += char(128 + run);
            out += char(data[begin]);
            cur += run;
        }
    }
}

}  // namespace

std::unique_ptr<ImageSource> openHdr(const std::string& path, std::int64_t maxPixels) {
    return std::make_unique<HdrSource>(path, maxPixels);
}

void writeHdr(const std::string& path, const std::string& tempPath, int w, int h, const float* pixels) {
    std::string out = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y " + std::to_string(h) + " +X " + std::to_string(w) + "\n";
    std::vector<unsigned char> rgbe(std::size_t(w) * 4), component(static_cast<std::size_t>(w));
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) toRgbe(pixels + (std::size_t(y) * w + x) * 3, &rgbe[4 * std::size_t(x)]);
        if (w < 8 || w > 0x7fff) {
            out.append(reinterpret_cast<const char*>(rgbe.data()), rgbe.size());
            continue;
        }
        out += {char(2), char(2), char(w >> 8), char(w & 0xff)};
        for (int c = 0; c < 4; ++c) {
            for (int x = 0; x < w; ++x) component[x] = rgbe[4 * std::size_t(x) + c];
            writeComponentRle(component.data(), w, out);
        }
    }
    std::FILE* f = std::fopen(tempPath.c_str(), "wb");
    if (!f) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
    const bool ok = std::fwrite(out.data(), 1, out.size(), f) == out.size();
    if (std::fclose(f) != 0 || !ok) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
}

}  // namespace shbake::detail
