// Tests of lib/src/probe/probe.cpp (lat-long geometry, reading probes) and of the
// colour conversion it applies (lib/src/probe/colour.cpp, share/ocio/config.ocio).
//
// Every test image is written at test time with OpenImageIO (no binaries are
// committed); the two sample probes in samples/ are checked against an
// independent read through OIIO::ImageBuf. Each tolerance states its reason.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <new>
#include <numbers>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include "shbake/probe/colour.h"
#include "shbake/core/error.h"
#include "shbake/probe/probe.h"
#include "test_util.h"

// ---------------------------------------------------------------------------
// The largest single operator-new request made while `gTrackAllocations` is
// set: shows that a reader refuses an absurd size before allocating for it.
// Replacing the global allocation functions is allowed by the standard, and
// the shared library's calls resolve to these too. Every unaligned new and
// delete form is replaced, all on malloc/free, so that ASan (which intercepts
// the forms left out) always sees matching pairs; the aligned forms are left
// to the runtime, which pairs them itself.
namespace {
std::atomic<bool> gTrackAllocations{false};
std::atomic<std::size_t> gLargestAllocation{0};

void* trackedAlloc(std::size_t n) noexcept {
    if (gTrackAllocations.load(std::memory_order_relaxed)) {
        std::size_t cur = gLargestAllocation.load(std::memory_order_relaxed);
        while (n > cur && !gLargestAllocation.compare_exchange_weak(cur, n, std::memory_order_relaxed)) {
        }
    }
    return std::malloc(n ? n : 1);
}
void* trackedNew(std::size_t n) {
    if (void* p = trackedAlloc(n)) return p;
    throw std::bad_alloc();
}
}  // namespace

// GCC cannot see that these new and delete forms belong together.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) { return trackedNew(n); }
void* operator new[](std::size_t n) { return trackedNew(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return trackedAlloc(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return trackedAlloc(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace {

namespace fs = std::filesystem;
using shbake::Error;
using shbake::NonFinite;
using shbake::ProbeOptions;
using shbake::ProbeReader;
using shbake::test::samplePath;
using shbake::test::tempDir;

constexpr double kPi = std::numbers::pi;
constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr float kEpsF = std::numeric_limits<float>::epsilon();

struct AllocationTracker {
    AllocationTracker() {
        gLargestAllocation = 0;
        gTrackAllocations = true;
    }
    ~AllocationTracker() { gTrackAllocations = false; }
    std::size_t largest() const { return gLargestAllocation.load(); }
};

// ---------------------------------------------------------------------------
// Writing test images.

struct WriteOptions {
    OIIO::TypeDesc fileType = OIIO::TypeFloat;
    std::string compression;  // "" = the format's default
    int tile = 0;             // 0 = scanline
    std::vector<std::string> channelNames;
    int quality = 0;          // JPEG quality, 0 = default
    int orientation = 0;      // EXIF-style "Orientation", 0 = not written
    int originX = 0, originY = 0;  // data (and display) window origin
};

WriteOptions ofType(OIIO::TypeDesc type, const std::string& compression = "") {
    WriteOptions o;
    o.fileType = type;
    o.compression = compression;
    return o;
}

// Writes `data` (w·h·nch values of `dataType`, interleaved) to `path`.
void writeImage(const std::string& path, int w, int h, int nch, OIIO::TypeDesc dataType, const void* data,
                const WriteOptions& o = {}) {
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out) << path << ": " << OIIO::geterror();
    OIIO::ImageSpec spec(w, h, nch, o.fileType);
    if (!o.channelNames.empty()) spec.channelnames = o.channelNames;
    if (nch == 4) {
        spec.alpha_channel = 3;
        // The data is unassociated (straight) colour: stops OIIO's PNG writer
        // from dividing it by alpha.
        spec.attribute("oiio:UnassociatedAlpha", 1);
    }
    if (!o.compression.empty()) spec.attribute("compression", o.compression);
    if (o.quality > 0) spec.attribute("CompressionQuality", o.quality);
    if (o.orientation > 0) spec.attribute("Orientation", o.orientation);
    if (o.tile > 0) spec.tile_width = spec.tile_height = o.tile;
    spec.x = spec.full_x = o.originX;
    spec.y = spec.full_y = o.originY;
    ASSERT_TRUE(out->open(path, spec)) << path << ": " << out->geterror();
    ASSERT_TRUE(out->write_image(dataType, data)) << path << ": " << out->geterror();
    ASSERT_TRUE(out->close()) << path << ": " << out->geterror();
}

void writeFloatImage(const std::string& path, int w, int h, int nch, const std::vector<float>& px,
                     const WriteOptions& o = {}) {
    ASSERT_EQ(px.size(), std::size_t(w) * h * nch);
    writeImage(path, w, h, nch, OIIO::TypeFloat, px.data(), o);
}

void writeText(const std::string& path, const std::string& text) {
    std::ofstream f(path, std::ios::binary);
    f << text;
}

std::string readBytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
}

// A smooth RGB pattern (full float precision), positive: [0.5, 4.52].
std::vector<float> smoothRgb(int w, int h) {
    std::vector<float> px(std::size_t(w) * h * 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c)
                px[(std::size_t(y) * w + x) * 3 + c] =
                    float((1 + c) * (1.0 + 0.5 * std::sin(2 * kPi * x / w + c) * std::cos(kPi * y / h)) + 0.01 * c);
    return px;
}

// The same pattern rounded to 11 significant bits, so every value is exactly
// representable as a half (and writing it as half loses nothing).
std::vector<float> halfExact(std::vector<float> px) {
    for (float& v : px) {
        int e;
        std::frexp(v, &e);  // v = m·2^e, 0.5 ≤ |m| < 1
        v = float(std::ldexp(std::round(std::ldexp(double(v), 11 - e)), e - 11));
    }
    return px;
}

// ---------------------------------------------------------------------------
// Reading.

// Every row of a probe, read in blocks of `sizes` rows (cycled); the default
// is rowsPerBlock().
std::vector<float> readAll(ProbeReader& r, std::vector<int> sizes = {}) {
    const int w = r.header().width, h = r.header().height;
    if (sizes.empty()) sizes = {r.rowsPerBlock()};
    std::vector<float> all, rows;
    all.reserve(std::size_t(w) * h * 3);
    for (int y = 0, i = 0; y < h; ++i) {
        const int n = std::min(sizes[i % sizes.size()], h - y);
        r.readRows(y, n, rows);
        EXPECT_EQ(rows.size(), std::size_t(w) * n * 3);
        all.insert(all.end(), rows.begin(), rows.end());
        y += n;
    }
    return all;
}

std::vector<float> readProbe(const std::string& path, const ProbeOptions& o = {}, std::vector<int> sizes = {}) {
    ProbeReader r(path, o);
    return readAll(r, std::move(sizes));
}

// All channels of the file as float, straight from OpenImageIO.
std::vector<float> oiioPixels(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    EXPECT_TRUE(in) << path << ": " << OIIO::geterror();
    if (!in) return {};
    const auto& spec = in->spec();
    std::vector<float> px(std::size_t(spec.width) * spec.height * spec.nchannels);
    EXPECT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeFloat, px.data())) << in->geterror();
    return px;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// What a shbake::Error said. Checks on the cause keep words of the path
// (a test folder's name) from satisfying them.
struct Caught {
    std::string what, file, cause;
};

// Runs `f`, which must throw shbake::Error.
Caught errorOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return {e.what(), e.file(), e.cause()};
    } catch (const std::exception& e) {
        ADD_FAILURE() << "threw a non-shbake exception: " << e.what();
        return {};
    }
    ADD_FAILURE() << "did not throw";
    return {};
}

// Opens and reads every row; must throw shbake::Error (at either step).
Caught openAndReadError(const std::string& path, const ProbeOptions& o = {}) {
    return errorOf([&] {
        ProbeReader r(path, o);
        readAll(r);
    });
}

// IEC 61966-2-1 sRGB decode.
double srgbToLinear(double v) { return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4); }

// ===========================================================================
// Lat-long geometry (SPEC §2).

// sin and cos of multiples of π are within an ulp or two of the exact value,
// so directions of exact axes come out within a few 1e-16.
constexpr double kAxisTol = 4 * kEps;

void expectDir(std::array<double, 3> d, double x, double y, double z, double tol) {
    EXPECT_NEAR(d[0], x, tol);
    EXPECT_NEAR(d[1], y, tol);
    EXPECT_NEAR(d[2], z, tol);
}

TEST(LatLongDirection, Axes) {
    using shbake::latlongDirection;
    expectDir(latlongDirection(0.5, 0.5), 1, 0, 0, kAxisTol);    // centre column looks toward +X
    expectDir(latlongDirection(0.75, 0.5), 0, 0, 1, kAxisTol);   // u = ¾: +Z
    expectDir(latlongDirection(0.25, 0.5), 0, 0, -1, kAxisTol);  // u = ¼: −Z
    expectDir(latlongDirection(0.0, 0.5), -1, 0, 0, kAxisTol);   // the seam: −X
    expectDir(latlongDirection(1.0, 0.5), -1, 0, 0, kAxisTol);
    // Top row is +Y and the bottom −Y, whatever u is.
    for (double u : {0.0, 0.1, 0.5, 0.9}) {
        expectDir(latlongDirection(u, 0.0), 0, 1, 0, kAxisTol);
        expectDir(latlongDirection(u, 1.0), 0, -1, 0, kAxisTol);
    }
    // v → 0 approaches +Y continuously: the angle from +Y is πv (to first order
    // 1 − cos θ = θ²/2, and the rounding of cos near 1 is ε).
    for (double v : {1e-3, 1e-6, 1e-9}) {
        const auto d = latlongDirection(0.3, v);
        EXPECT_NEAR(d[1], 1.0, 0.5 * (kPi * v) * (kPi * v) + kEps);
        const double theta = kPi * v;  // sin θ = θ(1 − θ²/6 + …)
        EXPECT_NEAR(std::hypot(d[0], d[2]), theta, theta * (theta * theta / 6 + 4 * kEps));
    }
    // The pixel-centre direction of the centre-right column of an even width
    // is half a pixel past +X toward +Z (u grows toward +Z through +X).
    const auto d = latlongDirection((256 + 0.5) / 512, 0.5);
    EXPECT_GT(d[0], 0.9999);
    EXPECT_GT(d[2], 0);
}

TEST(LatLongDirection, UnitLengthAndSpecFormula) {
    for (int i = 0; i <= 64; ++i)
        for (int j = 0; j <= 32; ++j) {
            const double u = i / 64.0, v = j / 32.0;
            const auto d = shbake::latlongDirection(u, v);
            // |d|² = sin²θ (cos²φ + sin²φ) + cos²θ: each rounded term is off by ~ε.
            EXPECT_NEAR(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], 1.0, 4 * kEps) << u << ", " << v;
            // SPEC §2: θ = πv, φ = 2πu, d = (−sinθ cosφ, cosθ, −sinθ sinφ).
            // Components ≤ 1: any evaluation as accurate as this one is within
            // a couple of ulps of it.
            const double theta = kPi * v, phi = 2 * kPi * u;
            EXPECT_NEAR(d[0], -std::sin(theta) * std::cos(phi), 2 * kEps) << u << ", " << v;
            EXPECT_NEAR(d[1], std::cos(theta), 2 * kEps) << u << ", " << v;
            EXPECT_NEAR(d[2], -std::sin(theta) * std::sin(phi), 2 * kEps) << u << ", " << v;
        }
}

// ===========================================================================
// Pixel solid angles (SPEC §3: exact, summing to 4π).

TEST(LatLongSolidAngle, SumsTo4Pi) {
    for (auto [w, h] : {std::pair{2, 1}, {8, 4}, {64, 32}, {1024, 512}, {3, 7}}) {
        double sum = 0;
        for (int r = 0; r < h; ++r) {
            const double a = shbake::latlongSolidAngle(r, w, h);
            EXPECT_GT(a, 0);
            for (int c = 0; c < w; ++c) sum += a;  // per pixel, as a projection accumulates
        }
        // Recursive summation of n positive terms errs by at most (n − 1)ε·sum;
        // each row weight carries a few ulps of the sum 2 (two cos roundings and
        // the telescoping of cos θ₀ − cos θ₁) besides.
        const double n = double(w) * h;
        EXPECT_NEAR(sum, 4 * kPi, (n + 4.0 * h) * kEps * 4 * kPi) << w << "x" << h;
    }
    // The 2x1 probe: one row, the whole sphere split into two hemispheres.
    EXPECT_NEAR(shbake::latlongSolidAngle(0, 2, 1), 2 * kPi, 2 * kEps * 2 * kPi);
}

TEST(LatLongSolidAngle, EachRowIsTheExactIntegral) {
    // ∫φ∫θ sinθ dθ dφ over a pixel = Δφ (cos θ₀ − cos θ₁) = Δφ · 2 sin(Δθ/2) sin(θmid),
    // the last form free of cancellation, evaluated in long double.
    for (auto [w, h] : {std::pair{2, 1}, {8, 4}, {1024, 512}}) {
        for (int r = 0; r < h; ++r) {
            const long double pi = std::numbers::pi_v<long double>;
            const long double dphi = 2 * pi / w, dtheta = pi / h, mid = (r + 0.5L) * dtheta;
            const long double exact = dphi * 2 * std::sin(dtheta / 2) * std::sin(mid);
            // θ = π·r/h carries ~1 ulp of relative rounding, which moves cos θ by
            // ≤ θ sinθ·ε ≤ 1.9ε; cos itself rounds by ε/2; two ends, then the
            // subtraction and the product by Δφ: within 6ε·Δφ absolutely
            // (relatively worse at the poles, where the row is tiny).
            EXPECT_NEAR(shbake::latlongSolidAngle(r, w, h), double(exact), double(dphi) * 6 * kEps)
                << w << "x" << h << " row " << r;
        }
    }
}

// ===========================================================================
// Reading OpenEXR: every compression, float and half.

struct CompressionCase {
    const char* name;
    // Largest error, relative to the written value, for float / half pixels.
    double floatTol, halfTol;
    int rowsPerBlock;  // scanlines per OpenEXR chunk, at least 16
    const char* why;
};

// Lossless codecs must give back exactly what was written. For the lossy ones:
// - pxr24 rounds float mantissas to 15 bits (24-bit floats): relative error
//   ≤ 2^-16; it stores half channels losslessly.
// - b44/b44a compress only half channels (floats are stored raw). A 4x4 block
//   keeps a 16-bit maximum and 6-bit neighbour differences shifted by the
//   smallest s that fits: error ≤ 2^(s−1) steps of the half bit pattern.
//   This image's neighbours differ by fewer than 60 steps (checked below),
//   so s ≤ 1 (rounded halves of the differences, ≤ 31, fit): error ≤ 1 step,
//   ≤ 2^-10 relative.
// - dwaa/dwab quantise 8x8 DCT coefficients (default level 45) of a
//   perceptual, log-like encoding of R, G, B (float channels are first
//   rounded to half), so the error is relative; on this smooth image it
//   measures 0.8%: bound 2%.
const CompressionCase kCompressions[] = {
    {"none", 0, 0, 16, "lossless"},
    {"rle", 0, 0, 16, "lossless"},
    {"zip", 0, 0, 16, "lossless"},
    {"zips", 0, 0, 16, "lossless"},
    {"piz", 0, 0, 32, "lossless"},
    {"pxr24", 0x1p-16, 0, 16, "float mantissa rounded to 15 bits; half lossless"},
    {"b44", 0, 0x1p-10, 32, "half 4x4 blocks of 6-bit differences; float stored raw"},
    {"b44a", 0, 0x1p-10, 32, "as b44 (flat blocks packed smaller)"},
    {"dwaa", 0.02, 0.02, 32, "DCT quantisation, level 45, smooth image"},
    {"dwab", 0.02, 0.02, 256, "DCT quantisation, level 45, smooth image"},
};

TEST(ReadExr, EveryCompressionFloatAndHalf) {
    const std::string dir = tempDir("probe_compression");
    const int w = 128, h = 64;
    const std::vector<float> floats = smoothRgb(w, h), halves = halfExact(floats);
    // The premise of the B44 bound: neighbouring halves (positive, so the
    // bit patterns are ordered) differ by fewer than 60 steps.
    {
        auto bits = [](float v) {  // the half bit pattern of a positive, normal, half-exact value
            int e;
            const double f = std::frexp(double(v), &e);  // v = f·2^e, f in [0.5, 1)
            return (e - 1 + 15) * 1024 + int(std::lround((2 * f - 1) * 1024));
        };
        int steps = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int c = 0; c < 3; ++c) {
                    const int here = bits(halves[(std::size_t(y) * w + x) * 3 + c]);
                    if (x + 1 < w) steps = std::max(steps, std::abs(bits(halves[(std::size_t(y) * w + x + 1) * 3 + c]) - here));
                    if (y + 1 < h) steps = std::max(steps, std::abs(bits(halves[(std::size_t(y + 1) * w + x) * 3 + c]) - here));
                }
        ASSERT_LT(steps, 60);
    }
    for (const auto& cc : kCompressions) {
        for (bool half : {false, true}) {
            SCOPED_TRACE(std::string(cc.name) + (half ? " half" : " float") + " (" + cc.why + ")");
            const std::string path = dir + "/" + cc.name + (half ? "_half" : "_float") + ".exr";
            const std::vector<float>& written = half ? halves : floats;
            WriteOptions o;
            o.fileType = half ? OIIO::TypeHalf : OIIO::TypeFloat;
            o.compression = cc.name;
            writeFloatImage(path, w, h, 3, written, o);

            ProbeReader r(path, {});
            EXPECT_EQ(r.header().format, "openexr");
            EXPECT_EQ(r.header().compression, cc.name);
            EXPECT_EQ(r.header().pixelType, half ? "half" : "float");
            EXPECT_EQ(r.header().width, w);
            EXPECT_EQ(r.header().height, h);
            EXPECT_EQ(r.header().colorspace, "lin_rec709");  // EXR defaults to the (linear) working space
            EXPECT_EQ(r.rowsPerBlock(), cc.rowsPerBlock);
            const std::vector<float> got = readAll(r);
            ASSERT_EQ(got.size(), written.size());

            // shbake adds nothing to what OpenEXR decodes: exactly OIIO's values.
            EXPECT_EQ(got, oiioPixels(path));

            const double tol = half ? cc.halfTol : cc.floatTol;
            double worst = 0;
            std::size_t mismatches = 0;
            for (std::size_t i = 0; i < got.size(); ++i) {
                const double rel = std::abs(double(got[i]) - written[i]) / std::abs(written[i]);
                worst = std::max(worst, rel);
                mismatches += got[i] != written[i];
            }
            if (tol == 0) {
                EXPECT_EQ(mismatches, 0u) << "lossless, so exact; worst relative error " << worst;
            } else {
                EXPECT_LE(worst, tol);
            }
            EXPECT_EQ(r.stats().negativeSamples, 0);
        }
    }
}

// ---------------------------------------------------------------------------
// Channels.

TEST(ReadExr, RgbaIgnoresAlpha) {
    const std::string dir = tempDir("probe_rgba");
    const int w = 32, h = 16;
    const std::vector<float> rgb = halfExact(smoothRgb(w, h));
    std::vector<float> rgba;
    for (std::size_t p = 0; p < rgb.size() / 3; ++p) {
        rgba.insert(rgba.end(), {rgb[3 * p], rgb[3 * p + 1], rgb[3 * p + 2]});
        rgba.push_back(float(p % 5) / 4);  // alpha 0, ¼, ½, ¾, 1: must change nothing
    }
    for (auto type : {OIIO::TypeFloat, OIIO::TypeHalf}) {
        const std::string path = dir + "/rgba_" + type.c_str() + ".exr";
        WriteOptions o;
        o.fileType = type;
        writeFloatImage(path, w, h, 4, rgba, o);
        ProbeReader r(path, {});
        EXPECT_EQ(r.header().channels, 4);
        EXPECT_EQ(readAll(r), rgb) << type.c_str() << ": RGB exactly as written (half-exact values)";
    }
}

TEST(ReadExr, SingleChannelYIsReplicated) {
    const std::string dir = tempDir("probe_y");
    const int w = 32, h = 16;
    std::vector<float> y(std::size_t(w) * h);
    for (std::size_t i = 0; i < y.size(); ++i) y[i] = float(i) / 64 - 2;  // exact in half; some negative
    for (auto type : {OIIO::TypeFloat, OIIO::TypeHalf}) {
        const std::string path = dir + "/y_" + type.c_str() + ".exr";
        WriteOptions o;
        o.fileType = type;
        o.channelNames = {"Y"};
        writeFloatImage(path, w, h, 1, y, o);
        ProbeReader r(path, {});
        EXPECT_EQ(r.header().channels, 1);
        ASSERT_EQ(r.header().channelNames, std::vector<std::string>{"Y"});
        const std::vector<float> got = readAll(r);
        ASSERT_EQ(got.size(), y.size() * 3);
        for (std::size_t i = 0; i < y.size(); ++i) {
            EXPECT_EQ(got[3 * i], y[i]);
            EXPECT_EQ(got[3 * i + 1], y[i]);
            EXPECT_EQ(got[3 * i + 2], y[i]);
        }
        // Values −2 … −1/64: 128 pixels, each counted once as a pixel, 3 times as samples.
        EXPECT_EQ(r.stats().negativePixels, 128);
        EXPECT_EQ(r.stats().negativeSamples, 3 * 128);
    }
}

// ---------------------------------------------------------------------------
// Tiles and row blocks.

TEST(ReadExr, TiledReadsLikeScanline) {
    const std::string dir = tempDir("probe_tiled");
    // 48 rows: one whole 32-row tile row and one partial (edge) tile row; 96
    // columns: three tiles across.
    const int w = 96, h = 48;
    const std::vector<float> px = smoothRgb(w, h);
    WriteOptions scan, tiled;
    scan.compression = tiled.compression = "zip";
    tiled.tile = 32;
    writeFloatImage(dir + "/scan.exr", w, h, 3, px, scan);
    writeFloatImage(dir + "/tiled.exr", w, h, 3, px, tiled);

    {
        auto in = OIIO::ImageInput::open(dir + "/tiled.exr");
        ASSERT_TRUE(in);
        ASSERT_EQ(in->spec().tile_width, 32) << "the test file really is tiled";
    }
    ProbeReader t(dir + "/tiled.exr", {});
    EXPECT_EQ(t.rowsPerBlock(), 32);
    EXPECT_EQ(readAll(t), px);  // float, zip: lossless
    EXPECT_EQ(readProbe(dir + "/scan.exr"), px);
    // Row blocks that start and end inside tiles, including 1-row blocks.
    for (std::vector<int> sizes : {std::vector<int>{1}, {5, 7, 13}, {31, 2}, {33}, {47, 1}, {48}})
        EXPECT_EQ(readProbe(dir + "/tiled.exr", {}, sizes), px) << "first block " << sizes[0];
}

TEST(ReadExr, WindowOriginIsNotZero) {
    // OpenEXR windows may start anywhere: row 0 of the probe is the window's
    // first row, whatever its coordinate.
    const std::string dir = tempDir("probe_origin");
    const int w = 64, h = 32;
    const std::vector<float> px = smoothRgb(w, h);
    for (int tile : {0, 16}) {
        WriteOptions o = ofType(OIIO::TypeFloat, "zip");
        o.tile = tile;
        o.originX = -7;
        o.originY = 5;
        const std::string path = dir + "/origin_" + std::to_string(tile) + ".exr";
        writeFloatImage(path, w, h, 3, px, o);
        EXPECT_EQ(readProbe(path), px) << "tile " << tile;
        EXPECT_EQ(readProbe(path, {}, {3, 11}), px) << "tile " << tile;
    }
}

TEST(ReadExr, RowBlocksOfAnySizeGiveTheSameData) {
    const std::string dir = tempDir("probe_blocks");
    const int w = 192, h = 96;
    const std::vector<float> px = halfExact(smoothRgb(w, h));
    const std::pair<const char*, int> chunks[] = {{"none", 16}, {"zip", 16}, {"piz", 32}, {"dwaa", 32}, {"dwab", 256}};
    for (auto [comp, block] : chunks) {
        SCOPED_TRACE(comp);
        const std::string path = dir + "/" + comp + ".exr";
        WriteOptions o;
        o.fileType = OIIO::TypeHalf;
        o.compression = comp;
        writeFloatImage(path, w, h, 3, px, o);
        ProbeReader r(path, {});
        // The OpenEXR chunk: 1 scanline (none), 16 (zip), 32 (piz, dwaa),
        // 256 (dwab); never fewer than 16 rows at a time.
        EXPECT_EQ(r.rowsPerBlock(), block);
        const std::vector<float> ref = readAll(r);
        if (std::string(comp).rfind("dwa", 0) != 0) {
            EXPECT_EQ(ref, px);  // lossless for half-exact data
        }
        for (std::vector<int> sizes : {std::vector<int>{1}, {7}, {3, 17, 5}, {95, 1}, {96}})
            EXPECT_EQ(readProbe(path, {}, sizes), ref);
    }
    // The sample probe (dwab: one 256-row chunk).
    const std::string studio = samplePath("studio.exr");
    const std::vector<float> ref = readProbe(studio);
    for (std::vector<int> sizes : {std::vector<int>{1}, {16}, {7, 13}, {100}})
        EXPECT_EQ(readProbe(studio, {}, sizes), ref);
}

TEST(ReadExr, RowRangeOutsideTheImageThrows) {
    const std::string path = samplePath("studio.exr");
    ProbeReader r(path, {});
    std::vector<float> rows;
    EXPECT_TRUE(contains(errorOf([&] { r.readRows(250, 7, rows); }).what, path));
    EXPECT_TRUE(contains(errorOf([&] { r.readRows(-1, 1, rows); }).what, path));
}

// ===========================================================================
// Radiance .hdr

TEST(ReadHdr, RgbeWithinItsPrecision) {
    const std::string dir = tempDir("probe_hdr");
    const int w = 64, h = 32;
    std::vector<float> px = smoothRgb(w, h);
    for (std::size_t i = 0; i < px.size(); i += 7) px[i] *= 1000;  // widely different channels in one pixel
    // RGBE-representable values decode exactly: max 1 → exponent 1, mantissas 128, 64, 32.
    px[0] = 1, px[1] = 0.5f, px[2] = 0.25f;
    const std::string path = dir + "/probe.hdr";
    writeFloatImage(path, w, h, 3, px);

    ProbeReader r(path, {});
    EXPECT_EQ(r.header().format, "hdr");
    EXPECT_EQ(r.header().colorspace, "lin_rec709");
    const std::vector<float> got = readAll(r);
    ASSERT_EQ(got.size(), px.size());
    EXPECT_EQ(got, oiioPixels(path));
    EXPECT_EQ(got[0], 1.0f);
    EXPECT_EQ(got[1], 0.5f);
    EXPECT_EQ(got[2], 0.25f);
    // RGBE shares one exponent e per pixel (max channel in [2^(e−1), 2^e)) and
    // keeps 8-bit mantissas: each channel is within one step 2^(e−8) ≤ max/128.
    for (std::size_t p = 0; p < px.size() / 3; ++p) {
        const float m = std::max({px[3 * p], px[3 * p + 1], px[3 * p + 2]});
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[3 * p + c], px[3 * p + c], m / 128) << "pixel " << p;
    }
}

TEST(ReadHdr, BottomUpFileIsReadTopDownOrRefused) {
    // Radiance files normally say "-Y H +X W" (first stored row at the top);
    // "+Y H +X W" stores the bottom row first. OIIO hands the rows over in file
    // order with "Orientation" 4: a reader that ignores it turns the sky into
    // the ground.
    const std::string dir = tempDir("probe_hdr_orientation");
    const int w = 64, h = 32;
    std::string bytes = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n+Y 32 +X 64\n";
    for (int r = 0; r < h; ++r)  // flat (not run-length) RGBE: R = (100 + stored row)/128
        for (int c = 0; c < w; ++c) bytes += {char(100 + r), char(64), char(32), char(129)};
    const std::string path = dir + "/bottom_up.hdr";
    writeText(path, bytes);
    try {
        ProbeReader r(path, {});
        const std::vector<float> got = readAll(r);
        for (int y = 0; y < h; ++y)  // top row = last stored row; RGBE decodes these exactly
            EXPECT_EQ(got[std::size_t(y) * w * 3], float(100 + (h - 1 - y)) / 128) << "row " << y;
    } catch (const Error& e) {
        EXPECT_TRUE(contains(e.what(), path)) << e.what();  // or a clear refusal
        EXPECT_TRUE(contains(e.cause(), "rientation")) << e.what();
    }
}

TEST(ReadHdr, TruncatedHdrThrowsNeverCrashes) {
    const std::string dir = tempDir("probe_hdr_truncated");
    const int w = 64, h = 32;
    writeFloatImage(dir + "/full.hdr", w, h, 3, smoothRgb(w, h));
    const std::string bytes = readBytes(dir + "/full.hdr");
    ASSERT_GT(bytes.size(), 1000u);
    for (std::size_t cut : {std::size_t(5), std::size_t(30), std::size_t(60), bytes.size() / 2, bytes.size() - 1}) {
        const std::string path = dir + "/cut_" + std::to_string(cut) + ".hdr";
        writeText(path, bytes.substr(0, cut));
        SCOPED_TRACE(path);
        try {
            ProbeReader r(path, {});
            readAll(r);
            ADD_FAILURE() << "read a truncated file";
        } catch (const Error& e) {
            EXPECT_TRUE(contains(e.what(), path)) << e.what();
        }
    }
}

// ===========================================================================
// 8/16-bit images: sRGB decoded to linear through OCIO (SPEC §2 Colour).

// OCIO's ExponentWithLinearTransform (gamma 2.4, offset 0.055) is the sRGB
// power segment exactly; its float evaluation differs from the double formula
// by a few float ulps (measured ≤ 4.7e-7 relative, 4 ulps; bound 8 ulps).
constexpr double kPowTol = 1e-6;
// Its linear segment is derived from continuity: slope 1/12.9232 rather than
// IEC's 1/12.92, 2.5e-4 relative (the breakpoint moves from 0.04045 to
// 0.03929, so 8-bit codes 0…10 are linear and 11… power in both).
constexpr double kLinearSegmentTol = 3e-4;

double srgbTol(double code01) { return code01 <= 0.04045 ? kLinearSegmentTol : kPowTol; }

TEST(ReadLdr, Png8BitIsDecodedFromSrgb) {
    const std::string dir = tempDir("probe_png8");
    const int w = 32, h = 16;  // 512 pixels: every 8-bit code twice in R
    std::vector<std::uint8_t> px(std::size_t(w) * h * 3);
    for (int i = 0; i < w * h; ++i) {
        px[3 * i] = std::uint8_t(i % 256);
        px[3 * i + 1] = std::uint8_t(255 - i % 256);
        px[3 * i + 2] = 128;
    }
    const std::string path = dir + "/probe.png";
    writeImage(path, w, h, 3, OIIO::TypeUInt8, px.data(), ofType(OIIO::TypeUInt8));

    ProbeReader r(path, {});
    EXPECT_EQ(r.header().format, "png");
    EXPECT_EQ(r.header().pixelType, "uint8");
    EXPECT_EQ(r.header().colorspace, "srgb_texture");
    const std::vector<float> got = readAll(r);
    ASSERT_EQ(got.size(), px.size());
    // The two values the SPEC names: 128 on the power segment, 10 on the linear one.
    EXPECT_NEAR(got[3 * 128], 0.2158605, 0.2158605 * kPowTol);  // ((128/255 + 0.055)/1.055)^2.4
    EXPECT_NEAR(got[2], 0.2158605, 0.2158605 * kPowTol);
    EXPECT_NEAR(got[3 * 10], 10 / 255.0 / 12.92, 10 / 255.0 / 12.92 * kLinearSegmentTol);
    EXPECT_EQ(got[0], 0.0f);          // code 0 → 0
    EXPECT_NEAR(got[1], 1.0, kPowTol);  // code 255 → 1
    for (std::size_t i = 0; i < px.size(); ++i) {
        const double v = px[i] / 255.0, want = srgbToLinear(v);
        EXPECT_NEAR(got[i], want, want * srgbTol(v)) << "code " << int(px[i]);
    }
}

TEST(ReadLdr, Png16BitIsDecodedFromSrgb) {
    const std::string dir = tempDir("probe_png16");
    const int w = 64, h = 32;
    std::vector<std::uint16_t> px(std::size_t(w) * h * 3);
    for (int i = 0; i < w * h; ++i) {
        px[3 * i] = std::uint16_t(i * 32);  // 0 … 65504 in steps of 32
        px[3 * i + 1] = std::uint16_t(65535 - i);
        px[3 * i + 2] = 32768;
    }
    const std::string path = dir + "/probe16.png";
    writeImage(path, w, h, 3, OIIO::TypeUInt16, px.data(), ofType(OIIO::TypeUInt16));

    ProbeReader r(path, {});
    EXPECT_EQ(r.header().pixelType, "uint16");
    EXPECT_EQ(r.header().colorspace, "srgb_texture");
    const std::vector<float> got = readAll(r);
    ASSERT_EQ(got.size(), px.size());
    EXPECT_NEAR(got[2], srgbToLinear(32768 / 65535.0), srgbToLinear(32768 / 65535.0) * kPowTol);
    for (std::size_t i = 0; i < px.size(); ++i) {
        const double v = px[i] / 65535.0, want = srgbToLinear(v);
        // 16-bit codes land between OCIO's breakpoint 0.03929 and IEC's 0.04045,
        // where the two curves differ by up to 3.3e-4 relative (curves cross
        // continuously, the power segment is steeper there).
        const double tol = v <= 0.0405 ? 3.5e-4 : kPowTol;
        EXPECT_NEAR(got[i], want, want * tol + 1e-12) << "code " << px[i];
    }
}

TEST(ReadLdr, GreyPngIsReplicatedAndDecoded) {
    const std::string dir = tempDir("probe_png_grey");
    const int w = 16, h = 8;
    std::vector<std::uint8_t> px(std::size_t(w) * h);
    for (std::size_t i = 0; i < px.size(); ++i) px[i] = std::uint8_t(2 * i);
    const std::string path = dir + "/grey.png";
    writeImage(path, w, h, 1, OIIO::TypeUInt8, px.data(), ofType(OIIO::TypeUInt8));
    ProbeReader r(path, {});
    EXPECT_EQ(r.header().channels, 1);
    const std::vector<float> got = readAll(r);
    ASSERT_EQ(got.size(), px.size() * 3);
    for (std::size_t i = 0; i < px.size(); ++i) {
        const double v = px[i] / 255.0, want = srgbToLinear(v);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[3 * i + c], want, want * srgbTol(v)) << "code " << int(px[i]);
    }
}

TEST(ReadLdr, RgbaPngIgnoresAlpha) {
    const std::string dir = tempDir("probe_png_rgba");
    const int w = 16, h = 8;
    std::vector<std::uint8_t> px;
    for (int i = 0; i < w * h; ++i) px.insert(px.end(), {128, 10, 200, std::uint8_t(i % 2 ? 255 : 64)});
    const std::string path = dir + "/rgba.png";
    writeImage(path, w, h, 4, OIIO::TypeUInt8, px.data(), ofType(OIIO::TypeUInt8));
    ProbeReader r(path, {});
    const std::vector<float> got = readAll(r);
    ASSERT_EQ(got.size(), std::size_t(w) * h * 3);
    // Alpha 64 must not darken the colour (no premultiplication by the reader).
    for (int i = 0; i < w * h; ++i) {
        EXPECT_NEAR(got[3 * i], 0.2158605, 0.2158605 * kPowTol) << "pixel " << i;
        EXPECT_NEAR(got[3 * i + 1], 10 / 255.0 / 12.92, 10 / 255.0 / 12.92 * kLinearSegmentTol) << "pixel " << i;
        EXPECT_NEAR(got[3 * i + 2], srgbToLinear(200 / 255.0), srgbToLinear(200 / 255.0) * kPowTol) << "pixel " << i;
    }
}

TEST(ReadLdr, JpegIsDecodedFromSrgb) {
    const std::string dir = tempDir("probe_jpeg");
    // Flat 16x16 squares: every 8x8 DCT block (and 2x2-subsampled chroma
    // block) is constant, so JPEG keeps each code within ±1 (DC quantiser 1
    // at quality 100, YCbCr round trip) except within 2 pixels of a square's
    // edge, where libjpeg's smooth chroma upsampling blends neighbours.
    const int w = 64, h = 32;
    const std::uint8_t codes[8][3] = {{128, 128, 128}, {10, 10, 10}, {255, 255, 255}, {0, 0, 0},
                                      {200, 100, 50},  {60, 180, 90}, {30, 40, 220},  {250, 5, 128}};
    std::vector<std::uint8_t> px(std::size_t(w) * h * 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) px[(std::size_t(y) * w + x) * 3 + c] = codes[(y / 16) * 4 + x / 16][c];
    const std::string path = dir + "/probe.jpg";
    WriteOptions o = ofType(OIIO::TypeUInt8);
    o.quality = 100;
    writeImage(path, w, h, 3, OIIO::TypeUInt8, px.data(), o);

    ProbeReader r(path, {});
    EXPECT_EQ(r.header().format, "jpeg");
    EXPECT_EQ(r.header().colorspace, "srgb_texture");
    const std::vector<float> got = readAll(r);
    const std::vector<float> decoded = oiioPixels(path);  // what libjpeg decoded, in [0, 1]
    ASSERT_EQ(got.size(), px.size());
    ASSERT_EQ(decoded.size(), px.size());
    for (std::size_t i = 0; i < px.size(); ++i) {
        const int x = int(i / 3) % w, y = int(i / 3) / w;
        const bool interior = x % 16 >= 2 && x % 16 < 14 && y % 16 >= 2 && y % 16 < 14;
        if (interior) {
            EXPECT_NEAR(decoded[i] * 255.0, px[i], 1.0 + 1e-4) << "sample " << i;  // ±1 code (above)
        }
        const double v = decoded[i], want = srgbToLinear(v);
        EXPECT_NEAR(got[i], want, want * srgbTol(v)) << "sample " << i;
    }
    // The grey square stays grey: 128 ± 1 → 0.2158605 within the slope at 128 (0.0042 per code).
    EXPECT_NEAR(got[0], 0.2158605, 0.0043);
}

TEST(ReadLdr, JpegOrientationIsHonouredOrRefused) {
    // EXIF Orientation 3 (rotated 180°): OIIO returns the stored pixels and
    // reports the orientation; the probe's top row is the stored bottom row.
    const std::string dir = tempDir("probe_jpeg_orientation");
    const int w = 64, h = 32;
    std::vector<std::uint8_t> px(std::size_t(w) * h * 3, 0);
    for (int y = 0; y < 16; ++y)  // stored top half white, bottom half black
        for (int x = 0; x < w * 3; ++x) px[std::size_t(y) * w * 3 + x] = 255;
    const std::string path = dir + "/rotated.jpg";
    WriteOptions o = ofType(OIIO::TypeUInt8);
    o.quality = 100;
    o.orientation = 3;
    writeImage(path, w, h, 3, OIIO::TypeUInt8, px.data(), o);
    {
        auto in = OIIO::ImageInput::open(path);
        ASSERT_TRUE(in);
        ASSERT_EQ(in->spec().get_int_attribute("Orientation", 1), 3) << "the test file carries the orientation";
    }
    try {
        ProbeReader r(path, {});
        const std::vector<float> got = readAll(r);
        // JPEG keeps flat 8x8 blocks to ±1 code: linear ≤ 0.001 for black, ≥ 0.99 for white.
        EXPECT_LT(got[0], 0.01) << "top-left of the probe is the stored bottom-right (black)";
        EXPECT_GT(got[(std::size_t(h - 1) * w + w - 1) * 3], 0.99) << "bottom-right is the stored top-left (white)";
    } catch (const Error& e) {
        EXPECT_TRUE(contains(e.what(), path)) << e.what();
        EXPECT_TRUE(contains(e.cause(), "rientation")) << e.what();
    }
}

TEST(ReadLdr, RawColourSpaceLeavesCodesUntouched) {
    const std::string dir = tempDir("probe_raw");
    const int w = 32, h = 16;
    std::vector<std::uint8_t> px(std::size_t(w) * h * 3);
    for (std::size_t i = 0; i < px.size(); ++i) px[i] = std::uint8_t(i % 256);
    const std::string path = dir + "/raw.png";
    writeImage(path, w, h, 3, OIIO::TypeUInt8, px.data(), ofType(OIIO::TypeUInt8));
    ProbeOptions o;
    o.colorspace = "raw";
    ProbeReader r(path, o);
    EXPECT_EQ(r.header().colorspace, "raw");
    const std::vector<float> got = readAll(r);
    ASSERT_EQ(got.size(), px.size());
    // OIIO scales by the float reciprocal of 255, which can differ from the
    // correctly rounded quotient by an ulp.
    EXPECT_NEAR(got[128], 128 / 255.0, 128 / 255.0 * kEpsF);
    for (std::size_t i = 0; i < px.size(); ++i) EXPECT_NEAR(got[i], px[i] / 255.0, px[i] / 255.0 * kEpsF) << i;
}

TEST(ReadColour, AcescgAppliesTheConfigMatrix) {
    const std::string dir = tempDir("probe_acescg");
    const int w = 8, h = 4;
    std::vector<float> px;
    for (int i = 0; i < w * h; ++i) px.insert(px.end(), {0.5f, 0.25f, 0.125f});
    px[3] = 1, px[4] = 0, px[5] = 0;  // pixel 1: AP1 red → the matrix's first column
    const std::string path = dir + "/acescg.exr";
    writeFloatImage(path, w, h, 3, px);
    ProbeOptions o;
    o.colorspace = "acescg";
    ProbeReader r(path, o);
    EXPECT_EQ(r.header().colorspace, "acescg");
    const std::vector<float> got = readAll(r);
    // to_scene_reference of acescg in share/ocio/config.ocio (rows give R, G, B).
    const double m[3][3] = {{1.705051, -0.621792, -0.083259}, {-0.130256, 1.140805, -0.010548}, {-0.024003, -0.128969, 1.152972}};
    // OCIO applies the matrix in float: a few float ulps of values ≤ 1.
    const double tol = 4 * kEpsF;
    for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(got[c], m[c][0] * 0.5 + m[c][1] * 0.25 + m[c][2] * 0.125, tol);
        EXPECT_NEAR(got[3 + c], m[c][0], tol);
    }
    EXPECT_NEAR(got[0], 0.686670125, tol);  // 1.705051·½ − 0.621792·¼ − 0.083259·⅛
    // The alias from the config works too.
    o.colorspace = "ACEScg";
    EXPECT_EQ(readProbe(path, o), got);
}

TEST(ReadColour, UnknownColourSpaceThrows) {
    ProbeOptions o;
    o.colorspace = "no_such_space";
    const Caught e = errorOf([&] { ProbeReader r(samplePath("studio.exr"), o); });
    EXPECT_TRUE(contains(e.cause, "no_such_space")) << e.what;
    EXPECT_EQ(e.file, samplePath("studio.exr")) << e.what;               // the probe leads the message
    EXPECT_TRUE(contains(e.cause, shbake::ocioConfigPath())) << e.what;  // and the config that lacks the name
}

// ===========================================================================
// The sample probes, against an independent read through OIIO::ImageBuf.

struct Independent {
    std::array<double, 3> min{INFINITY, INFINITY, INFINITY}, max{-INFINITY, -INFINITY, -INFINITY}, mean{}, power{};
    std::int64_t negativePixels = 0, negativeSamples = 0;
};

Independent independentSummary(const std::string& path) {
    OIIO::ImageBuf buf(path);
    EXPECT_TRUE(buf.read(0, 0, true, OIIO::TypeFloat)) << buf.geterror();
    const int w = buf.spec().width, h = buf.spec().height;
    Independent s;
    for (OIIO::ImageBuf::ConstIterator<float> it(buf); !it.done(); ++it) {
        const int y = it.y() - buf.spec().y;
        // Δφ (cos θ₀ − cos θ₁), written out here rather than calling the library.
        const double weight = (2 * kPi / w) * (std::cos(kPi * y / h) - std::cos(kPi * (y + 1) / h));
        bool negative = false;
        for (int c = 0; c < 3; ++c) {
            const double v = it[c];
            s.min[c] = std::min(s.min[c], v);
            s.max[c] = std::max(s.max[c], v);
            s.mean[c] += v;
            s.power[c] += v * weight;  // pixel by pixel (the library sums rows first)
            if (v < 0) ++s.negativeSamples, negative = true;
        }
        s.negativePixels += negative;
    }
    for (double& m : s.mean) m /= double(w) * h;
    return s;
}

void checkSample(const std::string& path) {
    ProbeReader r(path, {});
    const shbake::ProbeSummary sum = shbake::summarizeProbe(r);
    const Independent ref = independentSummary(path);
    for (int c = 0; c < 3; ++c) {
        // Min and max are sample values: identical.
        EXPECT_EQ(sum.min[c], ref.min[c]);
        EXPECT_EQ(sum.max[c], ref.max[c]);
        // Same doubles summed in a different order: relative 1e-12 (sums of
        // 131072 terms; measured ≤ 5e-14 on both samples).
        EXPECT_NEAR(sum.mean[c], ref.mean[c], 1e-12 * std::abs(ref.mean[c]));
        EXPECT_NEAR(sum.power[c], ref.power[c], 1e-12 * std::abs(ref.power[c]));
    }
    EXPECT_EQ(sum.stats.negativePixels, ref.negativePixels);
    EXPECT_EQ(sum.stats.negativeSamples, ref.negativeSamples);
    EXPECT_EQ(sum.stats.nonfiniteReplaced, 0);
}

TEST(SampleProbes, StudioHeader) {
    ProbeReader r(samplePath("studio.exr"), {});
    const auto& h = r.header();
    EXPECT_EQ(h.format, "openexr");
    EXPECT_EQ(h.width, 512);
    EXPECT_EQ(h.height, 256);
    EXPECT_EQ(h.channels, 3);
    EXPECT_EQ(h.channelNames, (std::vector<std::string>{"R", "G", "B"}));
    EXPECT_EQ(h.pixelType, "half");
    EXPECT_EQ(h.compression, "dwab");
    EXPECT_EQ(h.colorspace, "lin_rec709");
    EXPECT_EQ(h.layout, shbake::Layout::LatLong);
    EXPECT_EQ(r.rowsPerBlock(), 256);
}

TEST(SampleProbes, StudioNegativesAndSummary) {
    const std::string path = samplePath("studio.exr");
    const Independent ref = independentSummary(path);
    EXPECT_EQ(ref.negativePixels, 798);  // counted from OIIO's own decode
    EXPECT_EQ(ref.min[2], -149.25);      // the most negative sample (half value)
    ProbeReader r(path, {});
    readAll(r);
    EXPECT_EQ(r.stats().negativePixels, 798);
    EXPECT_EQ(r.stats().negativeSamples, ref.negativeSamples);
    checkSample(path);
}

TEST(SampleProbes, SkySummary) {
    const std::string path = samplePath("sky.exr");
    const Independent ref = independentSummary(path);
    EXPECT_EQ(std::max({ref.max[0], ref.max[1], ref.max[2]}), 22672.0);
    checkSample(path);
}

// ===========================================================================
// Errors: shbake::Error whose what() names the file.

std::string nonFiniteProbe(const std::string& dir, const std::string& name,
                           const std::vector<std::tuple<int, int, int, float>>& bad, int w = 16, int h = 8) {
    std::vector<float> px(std::size_t(w) * h * 3, 0.5f);
    for (auto [x, y, c, v] : bad) px[(std::size_t(y) * w + x) * 3 + c] = v;
    const std::string path = dir + "/" + name;
    writeFloatImage(path, w, h, 3, px);
    return path;
}

TEST(ProbeErrors, NanNamesTheFirstPixelAndChannel) {
    const std::string dir = tempDir("probe_nan");
    const float nan = std::numeric_limits<float>::quiet_NaN();
    // Two NaNs: (5, 3) G comes first in raster order, (2, 6) R later.
    const std::string path = nonFiniteProbe(dir, "nan.exr", {{2, 6, 0, nan}, {5, 3, 1, nan}});
    const Caught e = openAndReadError(path);
    EXPECT_TRUE(contains(e.what, path)) << e.what;
    EXPECT_TRUE(contains(e.cause, "pixel (5, 3) G is NaN")) << e.what;
    // Read one row at a time, the same pixel is named.
    const Caught e1 = errorOf([&] { readProbe(path, {}, {1}); });
    EXPECT_TRUE(contains(e1.cause, "pixel (5, 3) G is NaN")) << e1.what;
}

TEST(ProbeErrors, InfNamesThePixelAndChannel) {
    const std::string dir = tempDir("probe_inf");
    const float inf = std::numeric_limits<float>::infinity();
    for (float v : {inf, -inf}) {
        const std::string path = nonFiniteProbe(dir, v > 0 ? "pinf.exr" : "ninf.exr", {{11, 7, 2, v}});
        const Caught e = openAndReadError(path);
        EXPECT_TRUE(contains(e.what, path)) << e.what;
        EXPECT_TRUE(contains(e.cause, "pixel (11, 7) B is Inf")) << e.what;
    }
    // A half EXR holds Inf too (values above 65504 overflow to it).
    const int w = 16, h = 8;
    std::vector<float> px(std::size_t(w) * h * 3, 1.0f);
    px[(3 * w + 4) * 3 + 0] = 1e6f;
    const std::string path = dir + "/half_overflow.exr";
    writeFloatImage(path, w, h, 3, px, ofType(OIIO::TypeHalf));
    const Caught e = openAndReadError(path);
    EXPECT_TRUE(contains(e.what, path)) << e.what;
    EXPECT_TRUE(contains(e.cause, "pixel (4, 3) R is Inf")) << e.what;
}

TEST(ProbeErrors, NonFiniteZeroReplacesAndCountsExactly) {
    const std::string dir = tempDir("probe_nonfinite_zero");
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    const int w = 16, h = 8;
    const std::vector<std::tuple<int, int, int, float>> bad = {
        {0, 0, 0, nan}, {0, 0, 1, nan}, {0, 0, 2, nan},  // one pixel, three values
        {15, 7, 1, inf}, {3, 4, 2, -inf}, {8, 2, 0, nan},
        {9, 2, 0, -2.0f},  // negative (finite): kept and counted, not replaced
        {10, 2, 1, -0.0f},  // −0 is not negative
    };
    const std::string path = nonFiniteProbe(dir, "mixed.exr", bad, w, h);
    ProbeOptions o;
    o.nonfinite = NonFinite::Zero;
    for (std::vector<int> sizes : {std::vector<int>{}, {1}, {3}}) {
        ProbeReader r(path, o);
        const std::vector<float> got = readAll(r, sizes);
        EXPECT_EQ(r.stats().nonfiniteReplaced, 6);
        EXPECT_EQ(r.stats().negativeSamples, 1);  // −Inf is replaced, not counted as negative
        EXPECT_EQ(r.stats().negativePixels, 1);
        std::vector<float> want(std::size_t(w) * h * 3, 0.5f);
        for (auto [x, y, c, v] : bad) want[(std::size_t(y) * w + x) * 3 + c] = std::isfinite(v) ? v : 0.0f;
        EXPECT_EQ(got, want);
    }
}

TEST(ProbeErrors, WrongAspectRatioIsRefused) {
    const std::string dir = tempDir("probe_aspect");
    for (auto [w, h] : {std::pair{48, 16}, {32, 32}, {16, 16 * 2 + 1}}) {
        const std::string path = dir + "/" + std::to_string(w) + "x" + std::to_string(h) + ".exr";
        writeFloatImage(path, w, h, 3, std::vector<float>(std::size_t(w) * h * 3, 1.0f));
        const Caught e = errorOf([&] { ProbeReader r(path, {}); });
        EXPECT_TRUE(contains(e.what, path)) << e.what;
        // A square image could be an angular map or a mirror ball (SPEC §2:
        // it needs --layout); the others fit no layout at all.
        EXPECT_TRUE(contains(e.cause, w == h ? "--layout" : "fits no layout")) << e.what;
    }
}

TEST(ProbeErrors, MaxPixelsRefusesBeforeAllocating) {
    const std::string path = samplePath("studio.exr");
    ProbeOptions o;
    o.maxPixels = 512 * 256 - 1;
    {
        AllocationTracker track;
        const Caught e = errorOf([&] { ProbeReader r(path, o); });
        EXPECT_TRUE(contains(e.what, path)) << e.what;
        EXPECT_TRUE(contains(e.cause, "512x256")) << e.what;
        // Opening reads the header and the chunk offset table only: far less
        // than the 512·256·3 floats (1.5 MB) of the image.
        RecordProperty("largest_allocation_at_refusal", std::to_string(track.largest()));
        EXPECT_LT(track.largest(), std::size_t(512) * 256 * 3 * 4 / 4);
    }
    o.maxPixels = 512 * 256;  // the limit itself is allowed
    EXPECT_NO_THROW(ProbeReader(path, o));
    {
        // The tracker does see the library's allocations: reading one block
        // allocates at least the block's floats.
        AllocationTracker track;
        ProbeReader r(path, {});
        std::vector<float> rows;
        r.readRows(0, 16, rows);
        EXPECT_GE(track.largest(), std::size_t(512) * 16 * 3 * sizeof(float));
    }
}

TEST(ProbeErrors, AbsurdHdrHeaderIsRefusedBeforeAllocating) {
    const std::string dir = tempDir("probe_absurd_hdr");
    const std::string path = dir + "/huge.hdr";
    // A valid Radiance header for 200000x100000 (2:1, so only the size is
    // wrong) and no pixel data: 2e10 pixels, 240 GB as float RGB.
    writeText(path, "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 200000\n");
    AllocationTracker track;
    // Refused at open, before any pixel is read.
    const Caught e = errorOf([&] { ProbeReader r(path, {}); });
    EXPECT_TRUE(contains(e.what, path)) << e.what;
    EXPECT_TRUE(contains(e.cause, "200000x100000")) << e.what;
    // 64 MB: far above what reading a header needs, far below the image.
    RecordProperty("largest_allocation", std::to_string(track.largest()));
    EXPECT_LT(track.largest(), std::size_t(64) << 20) << "largest single allocation";
}

TEST(ProbeErrors, AbsurdExrHeaderIsRefusedBeforeAllocating) {
    // A real 64x32 EXR whose data and display windows are rewritten to claim
    // 200000x100000 (the pixel data stays 64x32): OpenEXR finds the offset
    // table short or shbake refuses the size; either way nothing image-sized
    // is allocated.
    const std::string dir = tempDir("probe_absurd_exr");
    const int w = 64, h = 32;
    writeFloatImage(dir + "/small.exr", w, h, 3, smoothRgb(w, h), ofType(OIIO::TypeHalf, "zip"));
    std::string bytes = readBytes(dir + "/small.exr");
    for (const std::string name : {"dataWindow", "displayWindow"}) {
        // name\0 "box2i"\0 int32 size, then xmin ymin xmax ymax (little-endian)
        const std::size_t at = bytes.find(name + '\0' + "box2i" + '\0');
        ASSERT_NE(at, std::string::npos) << name;
        const std::int32_t box[4] = {0, 0, 200000 - 1, 100000 - 1};
        std::memcpy(&bytes[at + name.size() + 1 + 6 + 4], box, sizeof box);
    }
    const std::string path = dir + "/huge.exr";
    writeText(path, bytes);
    AllocationTracker track;
    const Caught e = openAndReadError(path);
    EXPECT_TRUE(contains(e.what, path)) << e.what;
    RecordProperty("largest_allocation", std::to_string(track.largest()));
    EXPECT_LT(track.largest(), std::size_t(64) << 20) << "largest single allocation";
}

TEST(ProbeErrors, TruncatedExrThrowsNeverCrashes) {
    const std::string dir = tempDir("probe_truncated");
    // studio.exr (dwab: header, offset table, one 256-line chunk) and a zip
    // file of many 16-line chunks, cut at offsets in the header, in the offset
    // table, inside the first chunk and just before the end.
    const int w = 64, h = 96;
    writeFloatImage(dir + "/zip.exr", w, h, 3, smoothRgb(w, h), ofType(OIIO::TypeFloat, "zip"));
    for (const std::string& source : {samplePath("studio.exr"), dir + "/zip.exr"}) {
        const std::string bytes = readBytes(source);
        ASSERT_GT(bytes.size(), 4000u);
        const std::size_t n = bytes.size();
        for (std::size_t cut : {std::size_t(1), std::size_t(4), std::size_t(10), std::size_t(100), std::size_t(300),
                                std::size_t(400), std::size_t(1000), n / 4, n / 2, 3 * n / 4, n - 100, n - 1}) {
            const std::string path = dir + "/cut_" + fs::path(source).stem().string() + "_" + std::to_string(cut) + ".exr";
            writeText(path, bytes.substr(0, cut));
            SCOPED_TRACE(path);
            const Caught e = openAndReadError(path);
            EXPECT_TRUE(contains(e.what, path)) << e.what;
        }
    }
}

TEST(ProbeErrors, NotAnImage) {
    const std::string dir = tempDir("probe_not_image");
    const std::string text = dir + "/text.exr", empty = dir + "/empty.exr", sub = dir + "/folder.exr",
                      missing = dir + "/missing.exr";
    writeText(text, "this is not an OpenEXR file\n");
    writeText(empty, "");
    fs::create_directories(sub);
    for (const std::string& path : {text, empty, sub, missing, dir}) {
        SCOPED_TRACE(path);
        const Caught e = openAndReadError(path);
        EXPECT_TRUE(contains(e.what, path)) << e.what;
        EXPECT_FALSE(contains(e.what, "\n")) << "one line: " << e.what;
    }
}

}  // namespace
