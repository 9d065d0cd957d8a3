// Hard cases (issue 6, item 4), each asserting a number: suns of 10^4–10^6
// dynamic range (ringing detected, windows keep E ≥ 0), lmax 30 on a near
// delta, the pole rows and the seam column, tiny and very large probes, an
// all-zero probe, and negative pixels from lossy compression; for meshes,
// thin, degenerate and duplicate triangles, coincident vertices, zero and
// non-unit normals, scenes at 1e-3 and 1e4, and a mesh inside a closed room.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <regex>
#include <string>

#include <nlohmann/json.hpp>

#include <sys/resource.h>

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include "shbake/lighting/irradiance.h"
#include "shbake/probe/layout.h"
#include "shbake/lighting/projection.h"
#include "shbake/transfer/raytrace.h"
#include "shbake/quality/report.h"
#include "shbake/mesh/scene.h"
#include "shbake/transfer/transfer.h"
#include "shbake/core/sh.h"
#include "shbake/lighting/window.h"
#include "test_util.h"
#include "fixtures.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;

std::string writeExr(const std::string& path, int w, int h, const std::vector<float>& px,
                     OIIO::TypeDesc type = OIIO::TypeFloat, const char* compression = "zip") {
    shbake::fixtures::writeFloatImage(path, w, h, 3, px.data(), compression, type);
    return path;
}

SHCoefficients project(const std::string& path, int lmax) {
    ProbeReader probe(path, {});
    return projectProbe(probe, {lmax, {}});
}

bool allFinite(const SHCoefficients& sh) {
    for (const RGB& c : sh.rgb)
        for (double v : c)
            if (!std::isfinite(v)) return false;
    return true;
}

// Σ_texels L(d) Y_i(d) Δω with Y evaluated at each pixel centre: the
// projection's sum written directly, (L+1)² basis evaluations per pixel,
// against projectProbe's separable rows (an independent estimator).
std::vector<RGB> directProjection(const std::vector<float>& px, int w, int h, int lmax) {
    std::vector<RGB> out(shCount(lmax), RGB{0, 0, 0});
    std::vector<double> y(shCount(lmax));
    for (int r = 0; r < h; ++r) {
        const double dw = latlongSolidAngle(r, w, h);
        for (int c = 0; c < w; ++c) {
            const Vec3 d = latlongDirection((c + 0.5) / w, (r + 0.5) / h);
            evalSH(lmax, d[0], d[1], d[2], y);
            for (int i = 0; i < shCount(lmax); ++i)
                for (int k = 0; k < 3; ++k) out[i][k] += px[(std::size_t(r) * w + c) * 3 + k] * y[i] * dw;
        }
    }
    return out;
}

// g_L(t) = Σ_{l≤L} Â_l (2l+1)/(4π) P_l(t): the irradiance of a unit point
// light at cosine t, truncated at lmax L (Â_l from REFERENCE-VALUES.md).
double truncatedLobe(int lmax, double t) {
    static const double lobe[] = {kPi, 2 * kPi / 3, kPi / 4, 0, -kPi / 24, 0, kPi / 64, 0, -kPi / 128};
    double p0 = 1, p1 = t, g = lobe[0] / (4 * kPi) + (lmax >= 1 ? lobe[1] * 3 / (4 * kPi) * t : 0);
    for (int l = 2; l <= lmax; ++l) {
        const double p2 = ((2 * l - 1) * t * p1 - (l - 1) * p0) / l;
        p0 = p1, p1 = p2;
        g += lobe[l] * (2 * l + 1) / (4 * kPi) * p2;
    }
    return g;
}
double truncatedLobeMin(int lmax) {
    double m = INFINITY;
    for (int i = 0; i <= 200000; ++i) m = std::min(m, truncatedLobe(lmax, -1 + i * 1e-5));
    return m;
}

// ---------------------------------------------------------------------------
// A sun: sky of radiance 1 and a disc of radius 2° and radiance `range`
// toward s = (0.5, 0.6, −0.62)/|·|, on a 256×128 lat-long probe.
struct SunProbe {
    std::string path;
    double excessPower = 0;  // Σ_sun texels (range − 1) Δω: the sun's power above the sky
};

SunProbe sunProbe(double range) {
    const int w = 256, h = 128;
    Vec3 s = {0.5, 0.6, -0.62};
    const double len = std::hypot(s[0], s[1], s[2]);
    for (double& v : s) v /= len;
    const double cosRadius = std::cos(2 * kPi / 180);
    std::vector<float> px(std::size_t(w) * h * 3, 1.0f);
    SunProbe p;
    for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) {
            const Vec3 d = latlongDirection((c + 0.5) / w, (r + 0.5) / h);
            if (d[0] * s[0] + d[1] * s[1] + d[2] * s[2] < cosRadius) continue;
            for (int k = 0; k < 3; ++k) px[(std::size_t(r) * w + c) * 3 + k] = float(range);
            p.excessPower += (range - 1) * latlongSolidAngle(r, w, h);
        }
    char name[64];
    std::snprintf(name, sizeof name, "/sun%.0e.exr", range);
    p.path = writeExr(test::tempDir("hard-sun") + name, w, h, px);
    return p;
}

class Sun : public ::testing::TestWithParam<double> {};

// Unwindowed SH of a sun rings: the irradiance minimum is that of the
// truncated clamped cosine, min E ≈ π + P min_t g_L(t), to 3%: a sun of
// ~12 texels is not quite a point light, its disc attenuating band l by
// ≈ l(l+1) r²/8, 1.1% at l = 8 for r = 2° and 2.3% (measured) for the
// pixelated disc, whose texels reach out to ~2.7°. Ringing (E < 0) is
// reported where that is negative; --window auto keeps E ≥ 0 everywhere.
TEST_P(Sun, RingingIsDetectedAndAutoWindowKeepsIrradianceNonNegative) {
    const double range = GetParam();
    const SunProbe sun = sunProbe(range);
    ASSERT_GT(sun.excessPower, 0);
    for (int lmax : {1, 2, 4, 8}) {
        const SHCoefficients sh = project(sun.path, lmax);
        const Windowed none = applyWindow(sh, parseWindow("none"));
        const double predicted = kPi + sun.excessPower * truncatedLobeMin(lmax);
        EXPECT_NEAR(none.minE.value, predicted, 0.03 * sun.excessPower * std::abs(truncatedLobeMin(lmax)) + 0.01)
            << "range " << range << " lmax " << lmax;
        EXPECT_EQ(none.minE.value < 0, predicted < 0) << "range " << range << " lmax " << lmax << " predicted " << predicted;
        const Windowed automatic = applyWindow(sh, parseWindow("auto"));
        EXPECT_GE(automatic.minE.value, 0) << "range " << range << " lmax " << lmax;
        EXPECT_TRUE(automatic.nonNegative);
        EXPECT_EQ(automatic.sh.window == "none", none.minE.value >= 0) << automatic.sh.window;
        // The mildest window for the job: auto's λ keeps min E near 0, not far above it.
        // (λ is bisected to 0.1%, which moves min E by ~1e-4 of the sun's peak P.)
        if (none.minE.value < 0) {
            EXPECT_LT(automatic.minE.value, 1e-3 * (kPi + sun.excessPower)) << "range " << range << " lmax " << lmax;
        }
    }
}

// The same through the report: rows say "ringing", min E < 0 for window
// none at lmax 2 from 10^5 up (P ≈ 380 > π / 0.0396), never for auto.
TEST_P(Sun, ReportFlagsRingingAndAutoRowsStayNonNegative) {
    const double range = GetParam();
    const SunProbe sun = sunProbe(range);
    ProbeReportOptions o;
    o.lmaxMax = 2;
    o.windows = {"none", "auto"};
    o.repeats = 1;
    o.reference.normals = 512;
    const ProbeErrorTable t = measureProbe(probeOpener(sun.path, {}), o);
    for (const ProbeErrorRow& r : t.rows) {
        EXPECT_TRUE(std::isfinite(r.error.luminance.mean) && std::isfinite(r.error.luminance.max)) << r.lmax << r.window;
        if (r.window == "auto") {
            EXPECT_GE(r.minE.value, 0) << r.lmax;
        }
    }
    const bool rings = range >= 1e5;
    EXPECT_EQ(t.find(2, "none")->minE.value < 0, rings) << t.find(2, "none")->minE.value;
    const std::string text = reportText(&t, nullptr, std::nullopt);
    EXPECT_EQ(text.find("lmax 1 window none:") != std::string::npos, true);
    const std::size_t row = text.find("lmax 2 window none:");
    ASSERT_NE(row, std::string::npos);
    const std::string line = text.substr(row, text.find('\n', row) - row);
    EXPECT_EQ(line.find("ringing: E < 0") != std::string::npos, rings) << line;
}

INSTANTIATE_TEST_SUITE_P(DynamicRange, Sun, ::testing::Values(1e4, 1e5, 1e6),
                         [](const auto& info) { return "range1e" + std::to_string(int(std::log10(info.param) + 0.5)); });

// ---------------------------------------------------------------------------
// lmax 30 on a near delta

TEST(HardCases, Lmax30OnANearDeltaHasNoNaNOrInf) {
    const int w = 128, h = 64;
    std::vector<float> px(std::size_t(w) * h * 3, 1e-3f);
    for (int k = 0; k < 3; ++k) px[(std::size_t(21) * w + 77) * 3 + k] = 1e6f;
    const std::string path = writeExr(test::tempDir("hard-delta") + "/delta.exr", w, h, px);
    const SHCoefficients sh = project(path, 30);
    ASSERT_EQ(sh.rgb.size(), 961u);
    EXPECT_TRUE(allFinite(sh));
    // Projection against the direct per-texel sum, every one of the 961
    // coefficients: the separable sums and the rotation into the world frame
    // lose ~1e-13 of the largest coefficient (L00) at most.
    const std::vector<RGB> direct = directProjection(px, w, h, 30);
    double worst = 0;
    for (int i = 0; i < 961; ++i) worst = std::max(worst, std::abs(sh.rgb[i][0] - direct[i][0]) / std::abs(direct[0][0]));
    EXPECT_LT(worst, 1e-11);
    // The window searches at lmax 30 stay finite and reach E ≥ 0.
    for (const char* name : {"none", "hann", "lanczos", "auto"}) {
        const Windowed win = applyWindow(sh, parseWindow(name));
        EXPECT_TRUE(allFinite(win.sh)) << name;
        EXPECT_TRUE(std::isfinite(win.minE.value)) << name;
        if (std::string(name) == "auto") {
            EXPECT_GE(win.minE.value, 0);
        }
    }
    // The error is the truncated clamped cosine's: 0.315% at lmax 30
    // (report_test's closed form), within 10% (Fibonacci sums of the
    // band-30 oscillations at 8192 normals; the 10^-3 sky adds < 0.01%).
    ReferenceOptions o;
    o.normals = 8192;
    const IrradianceReference ref = exactReference(probeOpener(path, {}), o);
    const ShError e = shError(sh, ref);
    EXPECT_TRUE(std::isfinite(e.luminance.mean) && std::isfinite(e.luminance.max));
    EXPECT_NEAR(e.luminance.mean, 0.003152, 0.1 * 0.003152);
}

// ---------------------------------------------------------------------------
// The pole rows and the seam column

TEST(HardCases, PoleRowsProjectAsTheDirectSumAndIntegrateExactly) {
    const int w = 64, h = 32;
    std::vector<float> px(std::size_t(w) * h * 3, 1.0f);
    for (int c = 0; c < w; ++c)
        for (int k = 0; k < 3; ++k) {
            px[std::size_t(c) * 3 + k] = 1000.0f;                       // the top row, around +Y
            px[(std::size_t(h - 1) * w + c) * 3 + k] = 300.0f;          // the bottom row, around −Y
        }
    const std::string path = writeExr(test::tempDir("hard-pole") + "/pole.exr", w, h, px);
    const SHCoefficients sh = project(path, 8);
    const std::vector<RGB> direct = directProjection(px, w, h, 8);
    for (int i = 0; i < shCount(8); ++i)
        EXPECT_NEAR(sh.rgb[i][0], direct[i][0], 1e-12 * direct[0][0]) << "coefficient " << i;
    // Exact irradiance at ±Y: no texel straddles those horizons (H even), so
    // E(+Y) = Σ_rows L_r ∫ cosθ dω = π (1 + 999 sin²(π/H)) to round-off.
    const std::vector<RGB> exact = exactIrradiance([&] {
        ProbeReader probe(path, {});
        return gatherTexels(probe);
    }(), {{0, 1, 0}, {0, -1, 0}});
    const double s2 = std::pow(std::sin(kPi / h), 2);
    EXPECT_NEAR(exact[0][0], kPi * (1 + 999 * s2), 1e-10);
    EXPECT_NEAR(exact[1][0], kPi * (1 + 299 * s2), 1e-10);
}

TEST(HardCases, SeamColumnIsMirrorSymmetric) {
    // Columns 0 and W−1 meet at the seam (u = 0 ≡ 1, toward −X) and mirror
    // each other through z = 0: φ → 2π − φ turns (x, y, z) into (x, y, −z).
    const int w = 64, h = 32;
    std::vector<float> px(std::size_t(w) * h * 3, 1.0f);
    for (int r = 0; r < h; ++r)
        for (int k = 0; k < 3; ++k) px[(std::size_t(r) * w) * 3 + k] = px[(std::size_t(r) * w + w - 1) * 3 + k] = 500.0f;
    const std::string path = writeExr(test::tempDir("hard-seam") + "/seam.exr", w, h, px);
    const SHCoefficients sh = project(path, 8);
    const std::vector<RGB> direct = directProjection(px, w, h, 8);
    for (int i = 0; i < shCount(8); ++i)
        EXPECT_NEAR(sh.rgb[i][0], direct[i][0], 1e-12 * direct[0][0]) << "coefficient " << i;
    ProbeReader probe(path, {});
    const ProbeTexels texels = gatherTexels(probe);
    std::vector<Vec3> normals, mirrored;
    for (const Vec3& n : fibonacciSphere(64)) normals.push_back(n), mirrored.push_back({n[0], n[1], -n[2]});
    const std::vector<RGB> e = shIrradiance(sh, normals), em = shIrradiance(sh, mirrored);
    const std::vector<RGB> x = exactIrradiance(texels, normals), xm = exactIrradiance(texels, mirrored);
    for (std::size_t i = 0; i < normals.size(); ++i) {
        EXPECT_NEAR(e[i][0], em[i][0], 1e-10 * e[i][0]) << i;   // round-off of the projection
        EXPECT_NEAR(x[i][0], xm[i][0], 1e-10 * x[i][0]) << i;   // texel D's mirror exactly
    }
    // The seam is lit brightest: E toward −X exceeds E toward +X.
    const std::vector<RGB> ends = shIrradiance(sh, {{-1, 0, 0}, {1, 0, 0}});
    EXPECT_GT(ends[0][0], 2 * ends[1][0]);
}

// ---------------------------------------------------------------------------
// Tiny probes

class Tiny : public ::testing::TestWithParam<std::pair<int, int>> {};

TEST_P(Tiny, ConstantProbeProjectsItsPowerExactlyAndTheReportSaysHowGoodItsReferenceIs) {
    const auto [w, h] = GetParam();
    std::vector<float> px(std::size_t(w) * h * 3, 1.0f);
    const std::string path = writeExr(test::tempDir("hard-tiny") + "/c" + std::to_string(w) + ".exr", w, h, px);
    const SHCoefficients sh = project(path, 4);
    EXPECT_TRUE(allFinite(sh));
    // Exact solid angles sum to 4π: L00 = 2√π whatever the size.
    EXPECT_NEAR(sh.rgb[0][0], 2 * std::sqrt(kPi), 1e-12);
    ProbeReportOptions o;
    o.lmaxMax = 4;
    o.windows = {"none", "auto"};
    o.repeats = 1;
    o.reference.normals = 256;
    const ProbeErrorTable t = measureProbe(probeOpener(path, {}), o);
    ASSERT_EQ(t.rows.size(), 10u);
    for (const ProbeErrorRow& r : t.rows) EXPECT_TRUE(std::isfinite(r.error.luminance.mean) && std::isfinite(r.minE.value));
    // lmax 0 is π everywhere. The reference clamps whole texels at each
    // horizon; for 2×1 (two hemispheres) E(n) = π|n·z| (mean π/2), and the
    // report's own estimate (against 2×2-merged texels: one texel of D = 0)
    // says 100%: the reference is unusable and the report says so.
    const double lmax0 = t.find(0, "none")->error.luminance.mean;
    if (w == 2) {
        EXPECT_NEAR(lmax0, 1.0, 0.02);  // Σ|π − π|c|| / Σ π|c| over the sphere: (1 − ½)/½
        EXPECT_NEAR(t.reference.selfError.mean, 1.0, 1e-9);
    } else {
        // 8×4: texels of 45°; the clamping costs ~5% on average (measured
        // 4.2%), and the estimate at 4×2 texels bounds it from above.
        EXPECT_LT(lmax0, 0.06);
        EXPECT_GT(t.reference.selfError.mean, lmax0);
        // The projection's midpoint rule in θ over 4 rows leaks the constant
        // into band 2 (L20 ∝ Σ Δω_r P2(cos θ_r) ≠ 0): E from lmax 2 stays
        // within 4% of π (1.25 · 0.0303 · max|P2|, worked in the test's notes).
        for (const RGB& v : shIrradiance(project(path, 2), fibonacciSphere(256))) EXPECT_NEAR(v[0], kPi, 0.04 * kPi);
    }
}

INSTANTIATE_TEST_SUITE_P(Sizes, Tiny, ::testing::Values(std::pair{2, 1}, std::pair{8, 4}),
                         [](const auto& info) { return std::to_string(info.param.first) + "x" + std::to_string(info.param.second); });

// ---------------------------------------------------------------------------
// A very large probe, streamed

// Peak resident memory of this process in KiB, after resetting the peak
// (Linux: writing 5 to clear_refs resets VmHWM). Returns the current peak.
long peakKiB() {
    std::ifstream status("/proc/self/status");
    for (std::string line; std::getline(status, line);)
        if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
    return -1;
}
bool resetPeak() {
    std::ofstream f("/proc/self/clear_refs");
    f << "5";
    return bool(f.flush());
}

TEST(HardCases, VeryLargeProbeIsProjectedWithoutHoldingTheImage) {
    // 4096×2048 RGB: 96 MiB as float once decoded (192 MiB as double),
    // stored as uncompressed half (48 MiB, quick to write and read) and
    // written one scanline at a time, so the test never holds it either.
    // Radiance 1 + 0.6 x (exact in half to 1e-3): lmax 0 has the closed-form
    // mean error a/2 = 0.2 with a = (2/3)·0.6 (report_test), lmax 1 none.
    const int w = 4096, h = 2048;
    const std::string path = test::tempDir("hard-large") + "/large.exr";
    {
        auto out = OIIO::ImageOutput::create(path);
        OIIO::ImageSpec spec(w, h, 3, OIIO::TypeHalf);
        spec.attribute("compression", "none");
        ASSERT_TRUE(out && out->open(path, spec));
        std::vector<float> row(std::size_t(w) * 3);
        for (int r = 0; r < h; ++r) {
            for (int c = 0; c < w; ++c) {
                const Vec3 d = latlongDirection((c + 0.5) / w, (r + 0.5) / h);
                row[std::size_t(c) * 3] = row[std::size_t(c) * 3 + 1] = row[std::size_t(c) * 3 + 2] = float(1 + 0.6 * d[0]);
            }
            ASSERT_TRUE(out->write_scanline(r, 0, OIIO::TypeFloat, row.data()));
        }
        ASSERT_TRUE(out->close());
    }
    const bool reset = resetPeak();
    const long before = peakKiB();
    ProbeReportOptions o;
    o.lmaxMax = 1;
    o.windows = {"none"};
    o.repeats = 1;
    o.reference.normals = 1024;
    const ProbeErrorTable t = measureProbe(probeOpener(path, {}), o);
    const long grown = peakKiB() - before;
    // The reference merged 6×6 texels (the smallest N within 2^18 texels)
    // and says so; the projection streamed blocks of ~2^19 pixels.
    EXPECT_EQ(t.reference.downsample, 6);
    EXPECT_LE(t.reference.texels, kDefaultReferenceTexels);
    EXPECT_NE(reportText(&t, nullptr, std::nullopt).find("downsample 6 ("), std::string::npos);
    // Budget: 12 MiB of reference texels, ~6 MiB row blocks for each of the
    // projection pipeline's 3 tokens, OpenEXR's chunk buffers: well under
    // the 96 MiB a held image would need.
    // Not under AddressSanitizer: its quarantine keeps up to 256 MiB of
    // freed blocks resident on purpose.
    if (test::underAddressSanitizer()) {
        std::printf("peak grew by %ld KiB (not checked under AddressSanitizer)\n", grown);
    } else if (reset) {
        EXPECT_LT(grown, 60 * 1024) << "peak grew by " << grown << " KiB";
    } else {
        ADD_FAILURE() << "cannot reset the peak RSS (/proc/self/clear_refs)";
    }
    // Tolerances: Fibonacci sums over 1024 normals of |c| (~1e-3) and the
    // half-float pixels (~2e-4 relative).
    EXPECT_NEAR(t.find(0, "none")->error.luminance.mean, 0.2, 2e-3);
    EXPECT_LT(t.find(1, "none")->error.luminance.mean, 1e-3);
    std::filesystem::remove(path);  // 48 MiB
}

// ---------------------------------------------------------------------------
// All zero

TEST(HardCases, AllZeroProbeGivesZeroErrorsAndNoNaN) {
    const int w = 32, h = 16;
    const std::string path = writeExr(test::tempDir("hard-zero") + "/zero.exr", w, h, std::vector<float>(std::size_t(w) * h * 3, 0.0f));
    ProbeReportOptions o;
    o.lmaxMax = 4;
    o.repeats = 1;
    o.reference.normals = 256;
    const ProbeErrorTable t = measureProbe(probeOpener(path, {}), o);
    ASSERT_EQ(t.rows.size(), 25u);
    for (const ProbeErrorRow& r : t.rows) {
        EXPECT_EQ(r.error.luminance.mean, 0) << r.lmax << " " << r.window;
        EXPECT_EQ(r.error.luminance.max, 0) << r.lmax << " " << r.window;
        EXPECT_EQ(r.minE.value, 0) << r.lmax << " " << r.window;
    }
    EXPECT_EQ(t.find(2, "auto")->applied, "none");  // E = 0 ≥ 0: nothing to window
    const ProbeErrorRow* c = cheapestMeeting(t, 0);
    ASSERT_NE(c, nullptr);
    EXPECT_EQ(c->lmax, 0);
    const LmaxChoice choice = chooseLmax(project(path, 4), {}, t.reference, 0);
    EXPECT_TRUE(choice.met);
    EXPECT_EQ(choice.lmax, 0);
    const std::string text = reportText(&t, nullptr, ReportTolerance{0, ErrorMetric::Mean});
    EXPECT_FALSE(std::regex_search(text, std::regex(R"((^|[^A-Za-z])-?(nan|inf)([^A-Za-z]|$))", std::regex::icase))) << text;
    EXPECT_NE(text.find("cheapest: lmax 0 window none"), std::string::npos) << text;
}

// ---------------------------------------------------------------------------
// Negative pixels from lossy compression

TEST(HardCases, NegativePixelsOfADwabProbeAreKeptCountedAndMeasured) {
    // studio.exr is half float, DWAB: 798 pixels came out of the lossy
    // compression below 0 (samples/README.md). They are kept: L00 is the
    // solid-angle sum with them, not with them clamped.
    const std::string path = test::samplePath("studio.exr");
    ProbeReader probe(path, {});
    const int w = probe.header().width, h = probe.header().height;
    std::vector<float> px;
    probe.readRows(0, h, px);
    EXPECT_EQ(probe.stats().negativePixels, 798);
    double sum = 0, clamped = 0;
    for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) {
            const double v = px[(std::size_t(r) * w + c) * 3], dw = latlongSolidAngle(r, w, h);
            sum += v * dw, clamped += std::max(0.0, v) * dw;
        }
    const SHCoefficients sh = project(path, 2);
    const double y00 = 0.282094791773878;
    EXPECT_NEAR(sh.rgb[0][0], sum * y00, 1e-9 * std::abs(sum * y00));
    ASSERT_GT(std::abs(clamped - sum) * y00, 1e-6 * sum * y00) << "the negatives matter at this precision";
    // The report reads them, says so, and measures finite errors.
    ProbeReportOptions o;
    o.lmaxMax = 2;
    o.windows = {"none"};
    o.repeats = 1;
    const ProbeErrorTable t = measureProbe(probeOpener(path, {}), o);
    EXPECT_EQ(t.reference.stats.negativePixels, 798);
    EXPECT_NE(reportText(&t, nullptr, std::nullopt).find("798 pixels with negative values (kept)"), std::string::npos);
    for (const ProbeErrorRow& r : t.rows) EXPECT_TRUE(std::isfinite(r.error.luminance.mean) && std::isfinite(r.error.luminance.max));
}

TEST(HardCases, NegativePixelsOfASyntheticProbeAreCountedExactly) {
    // A dim region of −0.01 (what ringing lossy codecs leave beside a bright
    // edge), 10 × 4 pixels on a sky of 1: counted exactly, kept in the
    // projection, and measured.
    const int w = 64, h = 32;
    std::vector<float> px(std::size_t(w) * h * 3, 1.0f);
    for (int r = 10; r < 14; ++r)
        for (int c = 20; c < 30; ++c)
            for (int k = 0; k < 3; ++k) px[(std::size_t(r) * w + c) * 3 + k] = -0.01f;
    const std::string path = writeExr(test::tempDir("hard-negative") + "/neg.exr", w, h, px);
    ProbeReportOptions o;
    o.lmaxMax = 2;
    o.windows = {"none"};
    o.repeats = 1;
    o.reference.normals = 256;
    const ProbeErrorTable t = measureProbe(probeOpener(path, {}), o);
    EXPECT_EQ(t.reference.stats.negativePixels, 40);
    EXPECT_EQ(t.reference.stats.negativeSamples, 120);
    for (const ProbeErrorRow& r : t.rows) EXPECT_TRUE(std::isfinite(r.error.luminance.mean)) << r.lmax;
    // L00 falls by exactly the pixels' 1.01 deficit each, weighted by solid angle.
    double deficit = 0;
    for (int r = 10; r < 14; ++r) deficit += 10 * (1 - double(-0.01f)) * latlongSolidAngle(r, w, h);
    EXPECT_NEAR(project(path, 0).rgb[0][0], (4 * kPi - deficit) * 0.282094791773878, 1e-12);
}

// ===========================================================================
// Meshes: glTF files through loadScene (where the loader's rules apply), and
// measureMesh for what the report says about them.

struct MeshPart {
    std::vector<Float3> positions, normals;
    std::vector<std::uint32_t> indices;
};

using shbake::fixtures::base64;

// One node (uniform `scale`) and one mesh per part, data-URI buffers.
std::string writeGltf(const std::string& path, const std::vector<MeshPart>& parts, double scale = 1) {
    nlohmann::json j;
    j["asset"] = {{"version", "2.0"}};
    j["scene"] = 0;
    j["scenes"] = {{{"nodes", nlohmann::json::array()}}};
    for (std::size_t k = 0; k < parts.size(); ++k) {
        const MeshPart& m = parts[k];
        std::string bytes;
        auto append = [&](const void* data, std::size_t n) { bytes.append(static_cast<const char*>(data), n); };
        append(m.positions.data(), m.positions.size() * 12);
        append(m.normals.data(), m.normals.size() * 12);
        append(m.indices.data(), m.indices.size() * 4);
        const int b = int(j["buffers"].size()), v = int(j["bufferViews"].size()), a = int(j["accessors"].size());
        j["buffers"].push_back({{"byteLength", bytes.size()}, {"uri", "data:application/octet-stream;base64," + base64(bytes)}});
        const std::size_t pn = m.positions.size() * 12;
        j["bufferViews"].push_back({{"buffer", b}, {"byteOffset", 0}, {"byteLength", pn}});
        j["bufferViews"].push_back({{"buffer", b}, {"byteOffset", pn}, {"byteLength", pn}});
        j["bufferViews"].push_back({{"buffer", b}, {"byteOffset", 2 * pn}, {"byteLength", m.indices.size() * 4}});
        Float3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
        for (const Float3& p : m.positions)
            for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], p[c]), hi[c] = std::max(hi[c], p[c]);
        j["accessors"].push_back({{"bufferView", v}, {"componentType", 5126}, {"count", m.positions.size()}, {"type", "VEC3"},
                                  {"min", {lo[0], lo[1], lo[2]}}, {"max", {hi[0], hi[1], hi[2]}}});
        j["accessors"].push_back({{"bufferView", v + 1}, {"componentType", 5126}, {"count", m.normals.size()}, {"type", "VEC3"}});
        j["accessors"].push_back({{"bufferView", v + 2}, {"componentType", 5125}, {"count", m.indices.size()}, {"type", "SCALAR"}});
        nlohmann::json prim = {{"attributes", {{"POSITION", a}, {"NORMAL", a + 1}}}, {"indices", a + 2}, {"mode", 4}};
        nlohmann::json mesh;
        mesh["primitives"] = nlohmann::json::array({prim});
        j["meshes"].push_back(mesh);
        j["nodes"].push_back({{"mesh", int(k)}, {"name", "part" + std::to_string(k)}, {"scale", {scale, scale, scale}}});
        j["scenes"][0]["nodes"].push_back(int(k));
    }
    std::ofstream(path) << j.dump();
    return path;
}

// The plane y = 0 over [−h, h]², n×n cells, counter-clockwise seen from +y.
MeshPart planePart(double h, int n) {
    MeshPart m;
    for (int i = 0; i <= n; ++i)
        for (int k = 0; k <= n; ++k) {
            m.positions.push_back({float(-h + 2 * h * k / n), 0, float(-h + 2 * h * i / n)});
            m.normals.push_back({0, 1, 0});
        }
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) {
            const std::uint32_t a = i * (n + 1) + k, b = a + 1, c = a + n + 1, d = c + 1;
            m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
        }
    return m;
}

MeshPart spherePart(double cy, double r, int stacks, int slices) {
    MeshPart m;
    for (int i = 0; i <= stacks; ++i)
        for (int k = 0; k <= slices; ++k) {  // a seam column of duplicate vertices at φ = 0 and 2π
            const double theta = kPi * i / stacks, phi = 2 * kPi * k / slices;
            const double n[3] = {std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi)};
            m.positions.push_back({float(r * n[0]), float(cy + r * n[1]), float(r * n[2])});
            m.normals.push_back({float(n[0]), float(n[1]), float(n[2])});
        }
    for (int i = 0; i < stacks; ++i)
        for (int k = 0; k < slices; ++k) {
            const std::uint32_t a = i * (slices + 1) + k, b = a + 1, c = a + slices + 1, d = c + 1;
            m.indices.insert(m.indices.end(), {a, b, c, b, d, c});  // poles give repeated-position slivers, skipped
        }
    return m;
}

// A constant environment of radiance 1: B = L00 T00 = 2√π Y00 = 1 at every
// vertex that no ray from it is blocked for (T00 = Y00 (1/N) Σ V exactly).
SHCoefficients whiteLight(int lmax) {
    SHCoefficients sh;
    sh.lmax = lmax;
    sh.rgb.assign(shCount(lmax), RGB{0, 0, 0});
    sh.rgb[0] = {2 * std::sqrt(kPi), 2 * std::sqrt(kPi), 2 * std::sqrt(kPi)};
    return sh;
}

MeshReportOptions meshOptions(std::vector<TransferMode> modes, std::vector<int> rays, int referenceRays) {
    MeshReportOptions o;
    o.modes = modes;
    o.rays = rays;
    o.referenceRays = referenceRays;
    return o;
}

TEST(HardMeshes, ThinDegenerateDuplicateTrianglesAndCoincidentVertices) {
    // An open plane, plus: 10 duplicated triangles; 5 with a repeated index
    // and 3 of zero area (three vertices of one grid row); a sliver 0.8 long
    // and 1e-6 wide (kept: its area is not 0); and a second plane on the
    // first (coincident vertices, another node). Nothing is above the plane,
    // so with white light every vertex must have B = 1 exactly: a single ray
    // of 64 caught by a neighbour would take 1/64 off.
    MeshPart p = planePart(1, 8);
    for (int t = 0; t < 10; ++t) p.indices.insert(p.indices.end(), p.indices.begin() + 3 * t, p.indices.begin() + 3 * t + 3);
    for (std::uint32_t t = 0; t < 5; ++t) p.indices.insert(p.indices.end(), {t, t, t + 9});
    for (std::uint32_t t = 0; t < 3; ++t) p.indices.insert(p.indices.end(), {t, t + 1, t + 2});
    const std::uint32_t s0 = std::uint32_t(p.positions.size());
    for (const Float3& v : {Float3{-0.4f, 0, 0.1f}, Float3{0.4f, 0, 0.1f}, Float3{0, 0, 0.100001f}}) {
        p.positions.push_back(v);
        p.normals.push_back({0, 1, 0});
    }
    p.indices.insert(p.indices.end(), {s0, s0 + 2, s0 + 1});
    const std::string path = writeGltf(test::tempDir("hard-triangles") + "/plane.gltf", {p, planePart(1, 8)});
    const Scene scene = loadScene(path, {});
    EXPECT_EQ(scene.degenerateTriangles, 8);
    ASSERT_EQ(scene.primitives.size(), 2u);
    EXPECT_EQ(scene.primitives[0].triangles.size(), 3u * (128 + 10 + 1));
    const MeshErrorTable t = measureMesh(scene, whiteLight(4), meshOptions({TransferMode::Unshadowed, TransferMode::Shadowed}, {16}, 64));
    EXPECT_EQ(t.vertices, 81u + 3 + 81);
    // The closed form is 1 everywhere: so is the shadowed reference.
    EXPECT_LT(t.find("unshadowed", 0)->total.max, 1e-6);
    EXPECT_LT(t.find("shadowed", 16)->error.max, 1e-6);
    EXPECT_EQ(t.find("shadowed", 16)->referenceStandardError, 0);
}

TEST(HardMeshes, ZeroAndNonUnitNormalsAreRepairedAndNormalised) {
    // A flat plane whose NORMAL has 5 zero vectors, 5 of length 3 and 5 of
    // length 0.2, all along +y: the loader replaces the zeros with the
    // face normal (+y) and normalises the rest, so every vertex has the
    // same transfer. Under a sky 1 + y/2 the closed form gives
    // B = E(+y)/π = (π + (2π/3)·½)/π = 4/3 at every vertex.
    MeshPart p = planePart(1, 4);
    for (int i = 0; i < 5; ++i) p.normals[i] = {0, 0, 0}, p.normals[5 + i] = {0, 3, 0}, p.normals[10 + i] = {0, 0.2f, 0};
    const std::string path = writeGltf(test::tempDir("hard-normals") + "/normals.gltf", {p});
    const Scene scene = loadScene(path, {});
    EXPECT_EQ(scene.zeroNormals, 5);
    for (const Float3& n : scene.primitives[0].normals) {
        EXPECT_NEAR(n[0], 0, 1e-6);
        EXPECT_NEAR(n[1], 1, 1e-6);
        EXPECT_NEAR(n[2], 0, 1e-6);
    }
    SHCoefficients sky = whiteLight(4);
    const double l1 = 0.5 * 0.488602511902920 * 4 * kPi / 3;  // ½ y projected on Y1−1 = 0.488603 y
    sky.rgb[1] = {l1, l1, l1};
    std::vector<TriangleMeshView> views{{scene.primitives[0].positions, scene.primitives[0].triangles}};
    const RayTracer tracer(views);
    std::vector<std::int64_t> offset;
    const SampleSet samples = vertexSamples(scene, {1}, offset);
    const TransferResult closed = unshadowedTransfer(samples, 4);
    for (std::size_t v = 0; v < samples.size(); ++v) {
        double b = 0;
        for (int i = 0; i < 25; ++i) b += sky.rgb[i][0] * closed.values[v * 25 + i];
        EXPECT_NEAR(b, 4.0 / 3, 1e-6) << "vertex " << v;
    }
    const MeshErrorTable t = measureMesh(scene, sky, meshOptions({TransferMode::Unshadowed, TransferMode::Shadowed}, {16}, 64));
    for (const MeshErrorRow& r : t.rows) EXPECT_TRUE(std::isfinite(r.error.max) && std::isfinite(r.total.max)) << r.mode << r.rays;
}

TEST(HardMeshes, TheReportIsTheSameAt1em3And1e4Scale) {
    // A sphere resting on a plane, scaled by its node. Ray origins and
    // offsets scale with the scene, so the bakes agree up to float rounding
    // of the scaled coordinates, which flips the odd grazing ray: the
    // measured errors agree to 2% of themselves, and how far the closed
    // form is from the shadowed reference (how much shadow there is) to 1%.
    std::vector<MeshErrorTable> tables;
    for (double scale : {1e-3, 1.0, 1e4}) {
        const std::string path = writeGltf(test::tempDir("hard-scale") + "/scene.gltf", {spherePart(1, 1, 12, 24), planePart(3, 12)}, scale);
        const Scene scene = loadScene(path, {});
        EXPECT_NEAR(scene.boundsMax[1], 2 * scale, 1e-5 * scale) << scale;
        tables.push_back(measureMesh(scene, whiteLight(4), meshOptions({TransferMode::Unshadowed, TransferMode::Shadowed}, {64}, 256)));
    }
    const double shadow = tables[1].find("unshadowed", 0)->total.mean, error = tables[1].find("shadowed", 64)->error.mean;
    ASSERT_GT(shadow, 0.02);  // the sphere does shade the plane
    for (int k : {0, 2}) {
        EXPECT_NEAR(tables[k].find("unshadowed", 0)->total.mean, shadow, 0.01 * shadow) << k;
        EXPECT_NEAR(tables[k].find("shadowed", 64)->error.mean, error, 0.02 * error) << k;
    }
}

TEST(HardMeshes, InsideAClosedRoomNoLightArrives) {
    // A sphere inside a closed box whose faces look inward: every ray from
    // every vertex hits something, so shadowed and interreflected transfer
    // are exactly 0 (no light enters to bounce), their Monte Carlo error is
    // 0, and the closed form, which ignores the walls, is infinitely wrong
    // against that reference (report.h: a zero reference).
    Scene scene;
    scene.path = "room";
    auto face = [&](Float3 o, Float3 u, Float3 v) {
        ScenePrimitive p;
        p.nodeName = "wall";
        const int n = 4;
        const Float3 nrm{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
        const float len = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
        for (int i = 0; i <= n; ++i)
            for (int k = 0; k <= n; ++k) {
                p.positions.push_back({o[0] + (u[0] * i + v[0] * k) / n, o[1] + (u[1] * i + v[1] * k) / n, o[2] + (u[2] * i + v[2] * k) / n});
                p.normals.push_back({nrm[0] / len, nrm[1] / len, nrm[2] / len});
            }
        for (int i = 0; i < n; ++i)
            for (int k = 0; k < n; ++k) {
                const std::uint32_t a = i * (n + 1) + k, b = (i + 1) * (n + 1) + k;
                p.triangles.insert(p.triangles.end(), {a, b, b + 1, a, b + 1, a + 1});
            }
        scene.primitives.push_back(p);
    };
    // The cube [−2, 2]³; each face's u × v points into the room.
    face({-2, -2, -2}, {0, 0, 4}, {4, 0, 0});   // floor, normal +y
    face({-2, 2, -2}, {4, 0, 0}, {0, 0, 4});    // ceiling, −y
    face({-2, -2, -2}, {0, 4, 0}, {0, 0, 4});   // x = −2, +x
    face({2, -2, -2}, {0, 0, 4}, {0, 4, 0});    // x = 2, −x
    face({-2, -2, -2}, {4, 0, 0}, {0, 4, 0});   // z = −2, +z
    face({-2, -2, 2}, {0, 4, 0}, {4, 0, 0});    // z = 2, −z
    {
        ScenePrimitive ball;
        ball.nodeName = "ball";
        const MeshPart m = spherePart(0, 0.5, 8, 16);
        ball.positions = m.positions;
        ball.normals = m.normals;
        for (std::size_t t = 0; t < m.indices.size(); t += 3) {
            const Float3 &a = m.positions[m.indices[t]], &b = m.positions[m.indices[t + 1]], &c = m.positions[m.indices[t + 2]];
            if (a == b || b == c || a == c) continue;  // the pole slivers, as loadScene drops them
            ball.triangles.insert(ball.triangles.end(), {m.indices[t], m.indices[t + 1], m.indices[t + 2]});
        }
        scene.primitives.push_back(ball);
    }
    const MeshErrorTable t = measureMesh(scene, whiteLight(4), meshOptions({TransferMode::Unshadowed, TransferMode::Shadowed,
                                                                             TransferMode::Interreflected}, {16}, 64));
    EXPECT_EQ(t.completeMode, "interreflected");
    for (const char* mode : {"shadowed", "interreflected"}) {
        const MeshErrorRow* r = t.find(mode, 16);
        ASSERT_NE(r, nullptr) << mode;
        EXPECT_EQ(r->error.mean, 0) << mode;
        EXPECT_EQ(r->error.max, 0) << mode;
        EXPECT_EQ(r->standardError, 0) << mode;
        EXPECT_EQ(r->referenceStandardError, 0) << mode;
        EXPECT_EQ(r->total.mean, 0) << mode;
    }
    EXPECT_TRUE(std::isinf(t.find("unshadowed", 0)->total.mean));
    EXPECT_TRUE(std::isinf(t.find("unshadowed", 16)->total.mean));
}

}  // namespace
