// quality.h and report.h: the irradiance error measure against closed
// forms, the choice of the smallest lmax meeting a tolerance (--lmax auto)
// and the gate (--max-error), each checked both ways, the report's tables
// and formats, and svg.h's plots.
#include "shbake/quality/report.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <regex>
#include <sstream>


#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include "shbake/core/error.h"
#include "shbake/lighting/projection.h"
#include "shbake/core/sh.h"
#include "fixtures.h"
#include "process.h"
#include "test_util.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;

std::string writeExr(const std::string& path, int w, int h, const std::vector<float>& px) {
    fixtures::writeFloatImage(path, w, h, 3, px.data());
    return path;
}

// R = 1 + k·d, G = 2 (1 + k·d), B = 1 with |k| = 0.6: bands 0 and 1 only.
// E = π + (2π/3) k·n exactly for lmax ≥ 1 (Â_0 = π, Â_1 = 2π/3); lmax 0
// gives π. With a = (2/3)|k| = 0.4 and c = cos(n, k), channels R and G have
// relative error, over the sphere (mean |c| = ½, mean c² = ⅓),
//   mean = a/2 = 0.2, rms = √((a²/3) / (1 + a²/3)), max = a / (1 − a) at c = −1;
// luminance Y = s (1 + a c) + b with s = 0.2126 + 2 · 0.7152, b = 0.0722
// (B's constant share) has the same with a → s a / (s + b) in the mean and
// rms and max = s a / (s + b − s a).
const Vec3 kK = {0.6 * 0.48, 0.6 * 0.6, 0.6 * 0.64};
constexpr double kA = 0.4;
constexpr double kS = 0.2126 + 2 * 0.7152, kB = 0.0722;
constexpr double kLumA = kS * kA / (kS + kB);  // luminance's a
constexpr double kLumMax = kS * kA / (kS + kB - kS * kA);

std::string linearProbe() {
    static const std::string path = [] {
        const std::string dir = test::tempDir("report-linear");
        return test::writeLatLongExr(dir + "/linear.exr", 256, 128, [](double x, double y, double z, float* rgb) {
            const double v = 1 + kK[0] * x + kK[1] * y + kK[2] * z;
            rgb[0] = float(v), rgb[1] = float(2 * v), rgb[2] = 1;
        });
    }();
    return path;
}

SHCoefficients project(const std::string& path, int lmax) {
    ProbeReader probe(path, {});
    return projectProbe(probe, {lmax, {}});
}

// The first (L+1)² coefficients through the public path: --lmax auto from
// lmaxMin = L meets an infinite tolerance at its first try, unwindowed.
SHCoefficients truncated(const SHCoefficients& sh, int lmax, const IrradianceReference& ref) {
    return chooseLmax(sh, WindowSpec{}, ref, INFINITY, ErrorMetric::Mean, lmax).windowed.sh;
}

// The smallest lmax whose row for `window` has `metric` ≤ tolerance; −1 when none.
int smallestLmaxMeeting(const ProbeErrorTable& t, const std::string& window, double tolerance, ErrorMetric metric = ErrorMetric::Mean) {
    for (const ProbeErrorRow& r : t.rows)  // lmax-major, ascending
        if (r.window == window && metricValue(r.error.luminance, metric) <= tolerance) return r.lmax;
    return -1;
}

// The fewest rays whose row for `mode` meets the tolerance against its own reference; −1 when none.
int smallestRaysMeeting(const MeshErrorTable& t, const std::string& mode, double tolerance) {
    for (const MeshErrorRow& r : t.rows)  // rays ascending within a mode
        if (r.mode == mode && r.rays > 0 && r.error.mean <= tolerance) return r.rays;
    return -1;
}

// e(L) for L = 0..t.lmax through the public path: a negative tolerance is
// never met, so prt's --lmax auto tries every lmax.
std::vector<double> truncationErrors(const TransferResult& t) { return chooseTransferLmax(t, -1).tried; }

IrradianceReference referenceOf(const std::string& path, int normals = kDefaultReferenceNormals) {
    ReferenceOptions o;
    o.normals = normals;
    return exactReference(probeOpener(path, {}), o);
}

// A point light of power P along s: E(n) = P max(n·s, 0), and lmax L gives
// E_L(n) = P g_L(n·s), g_L(t) = Σ_{l≤L} Â_l (2l+1)/(4π) P_l(t) (the clamped
// cosine truncated; Ramamoorthi & Hanrahan 2001, eq. 8). The mean relative
// error over a uniform sphere of normals is then a 1-D integral in t:
//   ∫|g_L − max(t,0)| dt / ∫ max(t,0) dt,
// computed here by the midpoint rule (2·10^5 points, error ~1e-9), with Â_l
// from its closed form through lgamma, independent of shbake's cosineLobe().
double lobe(int l) {
    if (l == 0) return kPi;
    if (l == 1) return 2 * kPi / 3;
    if (l % 2) return 0;
    const double ratio = std::exp(std::lgamma(l + 1.0) - l * std::log(2.0) - 2 * std::lgamma(l / 2 + 1.0));
    return 2 * kPi * ((l / 2 - 1) % 2 ? -1 : 1) / ((l + 2.0) * (l - 1.0)) * ratio;
}
double pointLightMeanError(int lmax) {
    constexpr int n = 200000;
    double diff = 0, ref = 0;
    for (int i = 0; i < n; ++i) {
        const double t = -1 + (i + 0.5) * 2 / n;
        double p0 = 1, p1 = t, g = lobe(0) / (4 * kPi);
        if (lmax >= 1) g += lobe(1) * 3 / (4 * kPi) * t;
        for (int l = 2; l <= lmax; ++l) {
            const double p2 = ((2 * l - 1) * t * p1 - (l - 1) * p0) / l;
            p0 = p1, p1 = p2;
            g += lobe(l) * (2 * l + 1) / (4 * kPi) * p2;
        }
        diff += std::abs(g - std::max(t, 0.0)), ref += std::max(t, 0.0);
    }
    return diff / ref;
}

// One texel of 10^6 on black: a point light.
std::string pointLightProbe() {
    static const std::string path = [] {
        const int w = 128, h = 64;
        std::vector<float> px(std::size_t(w) * h * 3, 0.0f);
        for (int c = 0; c < 3; ++c) px[(std::size_t(20) * w + 37) * 3 + c] = 1e6f;
        return writeExr(test::tempDir("report-point") + "/point.exr", w, h, px);
    }();
    return path;
}

// printf's spelling of a NaN or infinity as a word of its own ("luminance" holds "nan").
bool hasNonFiniteNumber(const std::string& text) {
    return std::regex_search(text, std::regex(R"((^|[^A-Za-z])-?(nan|inf)([^A-Za-z]|$))", std::regex::icase));
}

std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::stringstream in(text);
    for (std::string l; std::getline(in, l);) out.push_back(l);
    return out;
}

}  // namespace

// ---------------------------------------------------------------------------
// Building blocks

TEST(Report, FibonacciSphereIsUnitAndBalanced) {
    const std::vector<Vec3> n = fibonacciSphere(2048);
    ASSERT_EQ(n.size(), 2048u);
    Vec3 mean{0, 0, 0};
    for (const Vec3& v : n) {
        EXPECT_NEAR(std::hypot(v[0], v[1], v[2]), 1, 1e-12);
        for (int k = 0; k < 3; ++k) mean[k] += v[k] / n.size();
    }
    // The z values are the midpoints of 2048 equal bands: mean z is 0 up to
    // round-off; x and y follow the golden angle, balanced to O(1/N).
    EXPECT_NEAR(mean[2], 0, 1e-12);
    EXPECT_NEAR(mean[0], 0, 1e-3);
    EXPECT_NEAR(mean[1], 0, 1e-3);
}

// The downsample the reference picks is the smallest N whose merged texels
// fit the budget: ⌈W/N⌉·⌈H/N⌉ ≤ maxTexels < ⌈W/(N−1)⌉·⌈H/(N−1)⌉.
TEST(Report, ReferenceDownsampleIsTheSmallestWithinTheBudget) {
    const std::string dir = test::tempDir("report-downsample");
    for (const auto& [w, budget] : std::vector<std::pair<int, std::size_t>>{{64, 1u << 18}, {200, 1000}, {778, 1000}, {130, 77}}) {
        const std::string path = writeExr(dir + "/p" + std::to_string(w) + ".exr", w, w / 2, std::vector<float>(std::size_t(w) * (w / 2) * 3, 1));
        ReferenceOptions o;
        o.normals = 1;
        o.maxTexels = budget;
        o.estimateError = false;
        const IrradianceReference ref = exactReference(probeOpener(path, {}), o);
        const int n = ref.downsample, width = w;  // clang 14 lambdas cannot capture structured bindings
        auto texels = [&](int k) { return std::size_t((width + k - 1) / k) * std::size_t((width / 2 + k - 1) / k); };
        EXPECT_EQ(ref.texels, texels(n)) << w << " " << budget;
        EXPECT_LE(texels(n), budget) << w << " " << budget;
        if (n > 1) {
            EXPECT_GT(texels(n - 1), budget) << w << " " << budget;
        }
    }
}

// On grey values luminance equals each channel (0.2126 + 0.7152 + 0.0722 = 1):
// shError's channel errors equal its luminance error. The reference is made
// by hand (three normals, E = 1, 2, 4); lmax 0 coefficients give the same
// E = Â_0 L_00 Y_00 = 1.5 at every normal.
TEST(Report, ChannelErrorMatchesRelativeErrorOnGrey) {
    IrradianceReference ref;
    ref.normals = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}};
    ref.exact = {{1, 1, 1}, {2, 2, 2}, {4, 4, 4}};
    SHCoefficients sh;
    sh.lmax = 0;
    const double l00 = 1.5 / (kPi * 0.5 / std::sqrt(kPi));  // E = Â_0 L_00 Y_00, Y_00 = 1/(2√π)
    sh.rgb = {{l00, l00, l00}};
    const ShError e = shError(sh, ref);
    for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(e.channel[c].mean, e.luminance.mean, 1e-15);
        EXPECT_NEAR(e.channel[c].rms, e.luminance.rms, 1e-15);
        EXPECT_NEAR(e.channel[c].max, e.luminance.max, 1e-15);
    }
    // Σ|Δ| / Σ ref = (0.5 + 0.5 + 2.5) / 7; max |Δ|/ref = 0.625 at E = 4;
    // rms √((0.25 + 0.25 + 6.25) / 21). Round-off of Y_00 and Â_0 only.
    EXPECT_NEAR(e.luminance.mean, 3.5 / 7, 1e-14);
    EXPECT_NEAR(e.luminance.max, 0.625, 1e-14);
    EXPECT_NEAR(e.luminance.rms, std::sqrt(6.75 / 21), 1e-14);
}

// ---------------------------------------------------------------------------
// The measure against closed forms

TEST(Report, LinearProbeErrorsMatchTheClosedForm) {
    const IrradianceReference ref = referenceOf(linearProbe(), 8192);
    // The reference's own error (against downsample 2): texels straddling
    // a horizon, O(texel²) ≈ 1e-4 on this 256×128 probe.
    ASSERT_TRUE(ref.errorEstimated);
    EXPECT_LT(ref.selfError.mean, 3e-4);
    const ShError e0 = shError(project(linearProbe(), 0), ref);
    // Tolerances: the sums over 8192 Fibonacci normals approximate the
    // integrals above to ~1e-4 (|c| has a kink), plus the reference's error.
    const double mean = kA / 2, rms = std::sqrt((kA * kA / 3) / (1 + kA * kA / 3));
    EXPECT_NEAR(e0.luminance.mean, kLumA / 2, 1e-3);
    EXPECT_NEAR(e0.luminance.rms, std::sqrt((kLumA * kLumA / 3) / (1 + kLumA * kLumA / 3)), 1e-3);
    // max: the nearest of 8192 normals to −k is within ~0.02 rad (c = −1 + 2e-4).
    EXPECT_NEAR(e0.luminance.max, kLumMax, 3e-3);
    EXPECT_NEAR(e0.channel[0].max, kA / (1 - kA), 3e-3);
    for (int c : {0, 1}) {  // R and G have the same relative error: G is 2 R
        EXPECT_NEAR(e0.channel[c].mean, mean, 1e-3) << c;
        EXPECT_NEAR(e0.channel[c].rms, rms, 1e-3) << c;
    }
    EXPECT_LT(e0.channel[2].mean, 1e-4);  // B is constant: lmax 0 is exact
    // lmax 1 and 2 hold the whole function: the reference's error alone.
    for (int l : {1, 2}) {
        const ShError e = shError(project(linearProbe(), l), ref);
        EXPECT_LT(e.luminance.mean, 2e-4) << l;
        EXPECT_LT(e.luminance.max, 2e-3) << l;
    }
}

TEST(Report, PointLightReproducesTheClampedCosineTruncationError) {
    // 16384 normals: the kink of max(t, 0) at the horizon makes the
    // Fibonacci sums converge like N^-1; 16384 gives ~0.2% relative.
    const IrradianceReference ref = referenceOf(pointLightProbe(), 16384);
    for (int l : {0, 1, 2, 4, 6, 8}) {
        const double expected = pointLightMeanError(l);
        const ShError e = shError(project(pointLightProbe(), l), ref);
        EXPECT_NEAR(e.luminance.mean, expected, 5e-3 * expected + 2e-5) << "lmax " << l;
    }
    // The truncated cosine's numbers themselves (independent of shbake): 112.5%,
    // 50%, 12.27% for lmax 0, 1, 2 — a point light is far harder than the
    // 25/8/1% the 2001 paper reports for real probes.
    EXPECT_NEAR(pointLightMeanError(0), 1.125, 1e-6);
    EXPECT_NEAR(pointLightMeanError(1), 0.5, 1e-6);
    EXPECT_NEAR(pointLightMeanError(2), 0.122695, 1e-5);
}

TEST(Report, ShErrorRefusesADifferentRotation) {
    const IrradianceReference ref = referenceOf(linearProbe(), 64);
    SHCoefficients sh = project(linearProbe(), 2);
    rotateCoefficients(sh, rotationY(30));
    EXPECT_THROW(shError(sh, ref), Error);
}

TEST(Report, TurnedReferenceMatchesTurnedCoefficients) {
    // A probe turned by R: the reference integrates the probe at Rᵀn; the
    // error of lmax 1 must stay at the reference's own level (the linear
    // probe is exact at lmax 1), and lmax 0 must keep the closed form.
    const Rotation r{40, -25, 10};
    ReferenceOptions o;
    o.normals = 4096;
    o.rotation = r.matrix();
    const IrradianceReference ref = exactReference(probeOpener(linearProbe(), {}), o);
    ProbeReader probe(linearProbe(), {});
    const SHCoefficients sh = projectProbe(probe, {1, r});
    EXPECT_LT(shError(sh, ref).luminance.mean, 2e-4);
    EXPECT_NEAR(shError(truncated(sh, 0, ref), ref).luminance.mean, kLumA / 2, 1e-3);
}

// ---------------------------------------------------------------------------
// The table and the cheapest setting

TEST(Report, MeasureProbeFillsEveryLmaxAndWindow) {
    ProbeReportOptions o;
    o.lmaxMax = 3;
    o.windows = {"none", "hann", "auto"};
    o.repeats = 1;
    const ProbeErrorTable t = measureProbe(probeOpener(linearProbe(), {}), o);
    ASSERT_EQ(t.rows.size(), 12u);
    for (int l = 0; l <= 3; ++l)
        for (const std::string& w : o.windows) {
            const ProbeErrorRow* r = t.find(l, w);
            ASSERT_NE(r, nullptr) << l << " " << w;
            EXPECT_TRUE(std::isfinite(r->error.luminance.mean) && r->projectSeconds > 0) << l << " " << w;
        }
    EXPECT_EQ(t.find(2, "hann")->applied, "hann");
    EXPECT_EQ(t.find(2, "auto")->applied, "none");  // 1 + 0.6 cos ≥ 0.4: nothing rings
    EXPECT_EQ(t.find(3, "lanczos"), nullptr);
    // Unwindowed lmax 0 is the closed form; lmax ≥ 1 is exact.
    EXPECT_NEAR(t.find(0, "none")->error.luminance.mean, kLumA / 2, 1e-3);
    EXPECT_LT(t.find(1, "none")->error.luminance.mean, 2e-4);
    // Hann at lmax 1 halves band 1 (w_1 = ½(1 + cos π/2) = ½): mean error a/4.
    EXPECT_NEAR(t.find(1, "hann")->error.luminance.mean, kLumA / 4, 1e-3);
}

TEST(Report, SmallestLmaxMeetsTheToleranceAndTheNextCheaperDoesNot) {
    ProbeReportOptions o;
    o.lmaxMax = 4;
    o.windows = {"none", "hann"};
    o.repeats = 1;
    const ProbeErrorTable t = measureProbe(probeOpener(linearProbe(), {}), o);
    // lmax 0 has 19% error, lmax 1 ~0: 5% picks 1.
    EXPECT_EQ(smallestLmaxMeeting(t, "none", 0.05), 1);
    EXPECT_LE(t.find(1, "none")->error.luminance.mean, 0.05);
    EXPECT_GT(t.find(0, "none")->error.luminance.mean, 0.05);
    // Hann needs more bands: at lmax L band 1 keeps w_1 = ½(1 + cos(π/(L+1))),
    // error (1 − w_1) 19.2% — 9.6%, 4.8%, 2.8%, 1.8% for L = 1..4: 3% picks 3.
    const int hann = smallestLmaxMeeting(t, "hann", 0.03);
    EXPECT_EQ(hann, 3);
    EXPECT_LE(t.find(hann, "hann")->error.luminance.mean, 0.03);
    EXPECT_GT(t.find(hann - 1, "hann")->error.luminance.mean, 0.03);
    // The cheapest over all windows: lmax 1, window none.
    const ProbeErrorRow* c = cheapestMeeting(t, 0.05);
    ASSERT_NE(c, nullptr);
    EXPECT_EQ(c->lmax, 1);
    EXPECT_EQ(c->window, "none");
    // Nothing meets a negative tolerance.
    EXPECT_EQ(smallestLmaxMeeting(t, "none", -1), -1);
    EXPECT_EQ(cheapestMeeting(t, -1), nullptr);
    // Another metric: max error of lmax 0 is 62% (kLumMax).
    EXPECT_EQ(smallestLmaxMeeting(t, "none", 0.5, ErrorMetric::Max), 1);
    EXPECT_EQ(smallestLmaxMeeting(t, "none", 0.7, ErrorMetric::Max), 0);
}

// ---------------------------------------------------------------------------
// --lmax auto and --max-error

TEST(Report, TruncationEqualsProjectionAtTheSmallerLmax) {
    ProbeReader probe(test::samplePath("sky.exr"), {});
    const SHCoefficients eight = projectProbe(probe, {8, {30, 10, 0}});
    ProbeReader again(test::samplePath("sky.exr"), {});
    const SHCoefficients two = projectProbe(again, {2, {30, 10, 0}});
    IrradianceReference ref;  // any reference turned alike: only the truncation is looked at
    ref.normals = {{0, 0, 1}};
    ref.exact = {{1, 1, 1}};
    ref.rotation = Rotation{30, 10, 0}.matrix();
    const SHCoefficients cut = truncated(eight, 2, ref);
    ASSERT_EQ(cut.rgb.size(), 9u);
    for (int i = 0; i < 9; ++i)
        for (int c = 0; c < 3; ++c)  // round-off of the separable sums and the rotation only
            EXPECT_NEAR(cut.rgb[i][c], two.rgb[i][c], 1e-12 * std::abs(two.rgb[0][c])) << i << " " << c;
    EXPECT_THROW(truncated(two, 3, ref), Error);
    SHCoefficients windowed = eight;
    windowed.window = "hann";
    EXPECT_THROW(truncated(windowed, 2, ref), Error);
}

class LmaxAuto : public ::testing::TestWithParam<std::tuple<std::string, std::string, double>> {};

// For each sample probe, window and tolerance: the chosen lmax meets the
// tolerance and the next cheaper one does not, both measured again from
// scratch (a fresh projection at that lmax, not the prefix chooseLmax used).
TEST_P(LmaxAuto, ChosenLmaxMeetsToleranceAndTheNextCheaperDoesNot) {
    const auto [probeName, windowName, tolerance] = GetParam();
    const std::string path = test::samplePath(probeName);
    const IrradianceReference ref = referenceOf(path);
    const WindowSpec window = parseWindow(windowName);
    const LmaxChoice choice = chooseLmax(project(path, 8), window, ref, tolerance);
    ASSERT_TRUE(choice.met) << probeName << " " << windowName << " " << tolerance;
    ASSERT_GE(choice.lmax, 1);
    ASSERT_EQ(choice.tried.size(), std::size_t(choice.lmax + 1));
    auto measured = [&](int l) { return shError(applyWindow(project(path, l), window).sh, ref).luminance.mean; };
    const double at = measured(choice.lmax), below = measured(choice.lmax - 1);
    EXPECT_LE(at, tolerance) << probeName << " lmax " << choice.lmax;
    EXPECT_GT(below, tolerance) << probeName << " lmax " << choice.lmax - 1;
    EXPECT_NEAR(at, choice.error.luminance.mean, 1e-9);
    EXPECT_EQ(choice.windowed.sh.lmax, choice.lmax);
}

// Tolerances picked to fall between table rows (measured: studio 66.7, 39.1,
// 8.07, 8.07, 4.23% for lmax 0..4 unwindowed; sky 73.9, 28.4, 6.60, 6.60,
// 3.21%), so the choice is far from a tie.
INSTANTIATE_TEST_SUITE_P(Samples, LmaxAuto,
                         ::testing::Values(std::tuple{"studio.exr", "none", 0.10}, std::tuple{"studio.exr", "auto", 0.05},
                                           std::tuple{"sky.exr", "none", 0.05}, std::tuple{"sky.exr", "hann", 0.10},
                                           std::tuple{"sky.exr", "none", 0.025}));

TEST(Report, LmaxAutoSaysWhenNothingMeetsTheTolerance) {
    const IrradianceReference ref = referenceOf(test::samplePath("sky.exr"));
    const LmaxChoice c = chooseLmax(project(test::samplePath("sky.exr"), 2), {}, ref, 0.01);
    EXPECT_FALSE(c.met);
    EXPECT_EQ(c.lmax, 2);
    EXPECT_EQ(c.tried.size(), 3u);
    EXPECT_GT(c.tried.back(), 0.01);
    EXPECT_THROW(chooseLmax(project(test::samplePath("sky.exr"), 2), {}, ref, 0.01, ErrorMetric::Mean, 3), Error);
}

TEST(Report, GatePassesAtItsErrorAndFailsJustBelowIt) {
    const std::string path = test::samplePath("studio.exr");
    const IrradianceReference ref = referenceOf(path);
    const SHCoefficients sh = project(path, 2);
    const double e = shError(sh, ref).luminance.mean;
    ASSERT_GT(e, 0.01);
    const GateResult pass = checkMaxError(sh, ref, e * 1.001), fail = checkMaxError(sh, ref, e * 0.999);
    EXPECT_TRUE(pass.passed);
    EXPECT_FALSE(fail.passed);
    EXPECT_DOUBLE_EQ(pass.value, e);
    EXPECT_NE(gateLine(pass, ref).find(": PASS"), std::string::npos) << gateLine(pass, ref);
    EXPECT_NE(gateLine(fail, ref).find(": FAILURE"), std::string::npos) << gateLine(fail, ref);
    EXPECT_NE(gateLine(fail, ref).find("max-error: mean "), std::string::npos) << gateLine(fail, ref);
    // Another metric gates on its own number.
    const GateResult rms = checkMaxError(sh, ref, e, ErrorMetric::Rms);
    EXPECT_DOUBLE_EQ(rms.value, rms.error.luminance.rms);
}

// The sample probes' table (quoted in the README against the paper's 25/8/1%):
// they have a sun and studio lights, so lmax 2 is several times the paper's 1%.
TEST(Report, SampleProbesLmax012) {
    for (const char* name : {"studio.exr", "sky.exr"}) {
        const std::string path = test::samplePath(name);
        const IrradianceReference ref = referenceOf(path);
        double previous = INFINITY;
        for (int l = 0; l <= 2; ++l) {
            const double e = shError(project(path, l), ref).luminance.mean;
            EXPECT_LT(e, previous) << name << " lmax " << l;  // each band helps
            previous = e;
        }
        EXPECT_GT(previous, 0.01) << name;  // harder than the paper's probes
        EXPECT_LT(previous, 0.10) << name;
    }
}

// ---------------------------------------------------------------------------
// Formats

class ReportFormats : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        ProbeReportOptions o;
        o.lmaxMax = 2;
        o.windows = {"none", "sloan=0.01"};
        o.repeats = 1;
        table_ = new ProbeErrorTable(measureProbe(probeOpener(linearProbe(), {}), o));
    }
    static void TearDownTestSuite() { delete table_; }
    static ProbeErrorTable* table_;
};
ProbeErrorTable* ReportFormats::table_ = nullptr;

TEST_F(ReportFormats, TextHasOneGreppableLinePerRowAndTheCheapest) {
    const std::string text = reportText(table_, nullptr, ReportTolerance{0.05, ErrorMetric::Mean});
    const std::regex row(R"(^lmax (\d+) window (\S+): +mean +([0-9.]+)% +rms +([0-9.]+)% +max +([0-9.]+)% +R +[0-9.]+% +G +[0-9.]+% +B +[0-9.]+% +min E +\S+ +time +[0-9.]+ ms.*$)");
    int rows = 0;
    std::size_t column = 0;
    for (const std::string& l : lines(text)) {
        std::smatch m;
        if (!std::regex_match(l, m, row)) continue;
        ++rows;
        // Aligned: "mean" starts in the same column on every row.
        const std::size_t at = l.find(" mean ");
        if (column == 0) column = at;
        EXPECT_EQ(at, column) << l;
        const ProbeErrorRow* r = table_->find(std::stoi(m[1]), m[2]);
        ASSERT_NE(r, nullptr) << l;
        EXPECT_NEAR(std::stod(m[3]), 100 * r->error.luminance.mean, 6e-4) << l;
    }
    EXPECT_EQ(rows, 6) << text;
    EXPECT_NE(text.find("\ncheapest: lmax 1 window none (mean "), std::string::npos) << text;
    EXPECT_NE(text.find("reference: exact irradiance at 2048 normals"), std::string::npos) << text;
    const std::string none = reportText(table_, nullptr, ReportTolerance{1e-9, ErrorMetric::Mean});
    EXPECT_NE(none.find("\ncheapest: none meets mean "), std::string::npos) << none;
}

TEST_F(ReportFormats, CsvHasAHeaderAndTheSameColumnsOnEveryLine) {
    MeshErrorTable mesh;
    mesh.mesh = "m.glb";
    mesh.rows.push_back({"shadowed", 64, 0.5, {0.1, 0.2, 0.3}, 0.01, 0.001, "2 x 4096-ray bakes", {0.2, 0.3, 0.4}});
    const std::vector<std::string> l = lines(reportCsv(table_, &mesh));
    ASSERT_EQ(l.size(), 1u + 6 + 1);
    auto fields = [](const std::string& s) { return std::count(s.begin(), s.end(), ',') + 1; };
    EXPECT_EQ(l[0].rfind("table,lmax,window,", 0), 0u);
    for (const std::string& s : l) EXPECT_EQ(fields(s), fields(l[0])) << s;
    EXPECT_EQ(l[1].rfind("probe,0,none,none,,,", 0), 0u) << l[1];
    EXPECT_EQ(l.back().rfind("mesh,0,,,shadowed,64,", 0), 0u) << l.back();
}

TEST_F(ReportFormats, JsonSaysWhatItHolds) {
    const nlohmann::ordered_json j = reportJson(table_, nullptr, ReportTolerance{0.05, ErrorMetric::Mean});
    EXPECT_EQ(j["schema"], "shbake-report/1");
    ASSERT_EQ(j["probe"]["rows"].size(), 6u);
    EXPECT_EQ(j["probe"]["reference"]["normals"], 2048);
    EXPECT_EQ(j["probe"]["rows"][2]["lmax"], 1);
    EXPECT_EQ(j["probe"]["rows"][2]["coefficients"], 4);
    EXPECT_EQ(j["probe"]["rows"][3]["applied_window"], "sloan=0.01");
    EXPECT_DOUBLE_EQ(j["probe"]["rows"][0]["luminance"]["mean"].get<double>(), table_->rows[0].error.luminance.mean);
    EXPECT_EQ(j["tolerance"]["cheapest"]["lmax"], 1);
    EXPECT_TRUE(reportJson(table_, nullptr, ReportTolerance{-1, ErrorMetric::Mean})["tolerance"]["cheapest"].is_null());
    EXPECT_FALSE(j.contains("mesh"));
}

TEST_F(ReportFormats, SvgHasASeriesPerWindowAxesAndTheTolerance) {
    const std::string svg = svgPlots(reportPlots(table_, nullptr, ErrorMetric::Mean, 0.05));
    auto count = [&](const std::string& what) {
        std::size_t n = 0;
        for (std::size_t at = svg.find(what); at != std::string::npos; at = svg.find(what, at + 1)) ++n;
        return n;
    };
    EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
    EXPECT_EQ(count("<svg"), 1u);
    EXPECT_EQ(count("</svg>"), 1u);
    EXPECT_EQ(count("<g class=\"series\""), 2u);
    EXPECT_EQ(count("<g"), count("</g>"));
    EXPECT_EQ(count("class=\"tolerance\""), 1u);
    EXPECT_NE(svg.find("data-name=\"window sloan=0.01\""), std::string::npos);
    EXPECT_NE(svg.find("class=\"xlabel\""), std::string::npos);
    EXPECT_NE(svg.find("time (s) (log)"), std::string::npos);
    EXPECT_NE(svg.find("mean relative error of irradiance (luminance) (log)"), std::string::npos);
    EXPECT_GE(count("class=\"tick\""), 4u);
    // lmax 1 and 2 of window none are (near) exact: drawn if > 0, never NaN.
    EXPECT_FALSE(hasNonFiniteNumber(svg)) << svg;
}

TEST(ReportSvg, ZeroAndEmptySeriesDoNotBreakTheAxes) {
    Plot p;
    p.series = {{"empty", {}}, {"zero", {{0.01, 0, "0"}, {0, 0.1, "1"}, {0.02, 0.05, "2"}}}};
    const std::string svg = svgPlots({p});
    EXPECT_NE(svg.find("2 point(s) with zero time or error are not drawn"), std::string::npos);
    EXPECT_FALSE(hasNonFiniteNumber(svg)) << svg;
}

// ---------------------------------------------------------------------------
// The command: exit status of --tolerance (0 when met, 3 when nothing meets)

namespace {
// The exit status of `shbake ARGS...` (words split on spaces); `out` gets its
// stdout and stderr.
int runStatus(const std::string& args, std::string& out) {
    std::vector<std::string> words;
    std::istringstream in(args);
    for (std::string w; in >> w;) words.push_back(w);
    const test::RunResult r = test::runShbake(words);
    out = r.out + r.err;
    return r.status;
}
}  // namespace

TEST(ReportCli, ToleranceExitStatusBothWays) {
    const std::string probe = test::samplePath("sky.exr");
    std::string out;
    const std::string common = "report --lmax-max 4 --windows none,auto --repeats 1 " + probe;
    EXPECT_EQ(runStatus(common + " --tolerance 5%", out), 0) << out;
    EXPECT_NE(out.find("cheapest: lmax 4 window none (mean 3."), std::string::npos) << out;
    EXPECT_EQ(runStatus(common + " --tolerance 1%", out), 3) << out;
    EXPECT_NE(out.find("cheapest: none meets mean 1%"), std::string::npos) << out;
    EXPECT_NE(out.find("FAILURE"), std::string::npos) << out;
    EXPECT_EQ(runStatus(common + " --tolerance abc", out), 2) << out;
    EXPECT_EQ(runStatus("report --lmax-max 1 --windows bogus " + probe, out), 2) << out;
}

// ===========================================================================
// The mesh table (measureMesh): in-memory scenes, lit by a sky 1 + y/2.

namespace {

using test::plane;
using test::sphere;

// Radiance 1 + y/2: L00 = 2√π, L1−1 = ½ · 0.488603 · 4π/3 (Y1−1 = 0.488603 y).
SHCoefficients skyLight(int lmax) {
    SHCoefficients sh;
    sh.lmax = lmax;
    sh.rgb.assign(shCount(lmax), RGB{0, 0, 0});
    sh.rgb[0] = {2 * std::sqrt(kPi), 2 * std::sqrt(kPi), 2 * std::sqrt(kPi)};
    const double l1 = 0.5 * 0.488602511902920 * 4 * kPi / 3;
    sh.rgb[1] = {l1, l1, l1};
    return sh;
}

MeshReportOptions meshOptions(std::vector<TransferMode> modes, std::vector<int> rays, int referenceRays) {
    MeshReportOptions o;
    o.modes = modes;
    o.rays = rays;
    o.referenceRays = referenceRays;
    return o;
}

}  // namespace

// A convex sphere casts no shadow on itself: the shadowed reference is the
// unshadowed closed form up to its own Monte Carlo error, so the closed form
// is the cheapest setting (no rays for a convex mesh).
TEST(ReportMesh, ConvexSphereNeedsNoRays) {
    Scene scene;
    scene.path = "sphere";
    scene.primitives.push_back(sphere(0, 0, 0, 1, 16, 32));
    const MeshErrorTable t = measureMesh(scene, skyLight(4), meshOptions({TransferMode::Unshadowed, TransferMode::Shadowed}, {16, 64}, 1024));
    ASSERT_EQ(t.rows.size(), 5u);  // unshadowed 0, 16, 64; shadowed 16, 64
    EXPECT_EQ(t.completeMode, "shadowed");
    EXPECT_EQ(t.vertices, scene.primitives[0].positions.size());
    const MeshErrorRow* closed = t.find("unshadowed", 0);
    ASSERT_NE(closed, nullptr);
    EXPECT_EQ(closed->reference, "closed form");
    EXPECT_EQ(closed->error.mean, 0);
    const double refStderr = t.find("shadowed", 16)->referenceStandardError;
    EXPECT_GT(refStderr, 0);
    // The closed form against the shadowed reference is the reference's own
    // noise (3σ; the rms of a few hundred vertices is itself within ~10%).
    EXPECT_LT(closed->total.rms, 3 * refStderr);
    const MeshErrorRow* c = cheapestMeshMeeting(t, 0.01);
    ASSERT_NE(c, nullptr);
    EXPECT_EQ(c->mode, "unshadowed");
    EXPECT_EQ(c->rays, 0);
}

// A sphere resting on a plane: the plane is shadowed, so the unshadowed
// closed form is far off, and the shadowed bakes converge to their reference.
class ReportMeshScene : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        Scene scene;
        scene.path = "sphere-on-plane";
        scene.primitives.push_back(sphere(0, 1, 0, 1, 16, 32));
        scene.primitives.push_back(plane(3, 16));
        table_ = new MeshErrorTable(
            measureMesh(scene, skyLight(4), meshOptions({TransferMode::Unshadowed, TransferMode::Shadowed}, {16, 64, 256}, 2048)));
    }
    static void TearDownTestSuite() { delete table_; }
    static MeshErrorTable* table_;
};
MeshErrorTable* ReportMeshScene::table_ = nullptr;

TEST_F(ReportMeshScene, ErrorFallsWithRaysAndTheStandardErrorPredictsIt) {
    const MeshErrorTable& t = *table_;
    double previous = INFINITY;
    for (int rays : {16, 64, 256}) {
        const MeshErrorRow* r = t.find("shadowed", rays);
        ASSERT_NE(r, nullptr) << rays;
        EXPECT_LT(r->error.rms, previous) << rays;
        previous = r->error.rms;
        // The replicate's estimate against the measured rms error, which also
        // holds the reference's error (added in quadrature): within a factor
        // 1.5 (one replicate pair over ~800 correlated vertices).
        const double measured = std::sqrt(std::max(0.0, r->error.rms * r->error.rms - r->referenceStandardError * r->referenceStandardError));
        EXPECT_GT(r->standardError, measured / 1.5) << rays;
        EXPECT_LT(r->standardError, measured * 1.5) << rays;
    }
    // The shadowed reference (2 × 2048 rays) is far better than any row.
    EXPECT_LT(t.find("shadowed", 256)->referenceStandardError, 0.5 * t.find("shadowed", 256)->error.rms);
    // The plane under the sphere sees it: the closed form is more than 5% off.
    EXPECT_GT(t.find("unshadowed", 0)->total.mean, 0.05);
}

TEST_F(ReportMeshScene, FewestRaysMeetTheToleranceAndTheNextCheaperDoNot) {
    const MeshErrorTable& t = *table_;
    // Halfway between the 64- and 256-ray rows (measured 1.15% and 0.40%) picks 256.
    const double tolerance = 0.5 * (t.find("shadowed", 64)->error.mean + t.find("shadowed", 256)->error.mean);
    const int rays = smallestRaysMeeting(t, "shadowed", tolerance);
    ASSERT_EQ(rays, 256);
    EXPECT_LE(t.find("shadowed", rays)->error.mean, tolerance);
    EXPECT_GT(t.find("shadowed", 64)->error.mean, tolerance);
    EXPECT_EQ(smallestRaysMeeting(t, "shadowed", 1e-9), -1);
    // The cheapest over modes, on the error against the complete reference:
    // shadowed (every unshadowed bake is ~24% off), 64 rays (1.15%; 16 rays
    // give 3.4%) for 2%.
    const MeshErrorRow* c = cheapestMeshMeeting(t, 0.02);
    ASSERT_NE(c, nullptr);
    EXPECT_EQ(c->mode, "shadowed");
    EXPECT_EQ(c->rays, 64);
    EXPECT_LE(c->total.mean, 0.02);
    EXPECT_GT(t.find("shadowed", 16)->total.mean, 0.02);
    EXPECT_GT(t.find("unshadowed", 0)->total.mean, 0.02);
}

TEST_F(ReportMeshScene, TextCsvJsonAndSvgCarryTheMeshRows) {
    const std::string text = reportText(nullptr, table_, ReportTolerance{0.05, ErrorMetric::Mean});
    const std::regex row(R"(^mode (\w+) rays (\d+): +mean +\S+% +rms +\S+% +max +\S+% +stderr +\S+% +total mean +\S+% +time +[0-9.]+ ms$)");
    int rows = 0;
    for (const std::string& l : lines(text)) rows += std::regex_match(l, row);
    EXPECT_EQ(rows, int(table_->rows.size())) << text;
    EXPECT_NE(text.find("reference shadowed: 2 x 2048-ray bakes, its stderr "), std::string::npos) << text;
    EXPECT_NE(text.find("\ncheapest mesh: mode shadowed rays "), std::string::npos) << text;
    const nlohmann::ordered_json j = reportJson(nullptr, table_, ReportTolerance{0.05, ErrorMetric::Mean});
    EXPECT_EQ(j["mesh"]["rows"].size(), table_->rows.size());
    EXPECT_EQ(j["mesh"]["complete_mode"], "shadowed");
    EXPECT_EQ(j["tolerance"]["cheapest_mesh"]["mode"], "shadowed");
    const std::vector<std::string> csv = lines(reportCsv(nullptr, table_));
    EXPECT_EQ(csv.size(), 1 + table_->rows.size());
    const std::string svg = svgPlots(reportPlots(nullptr, table_, ErrorMetric::Mean, 0.05));
    EXPECT_NE(svg.find("data-name=\"transfer shadowed\""), std::string::npos);
    EXPECT_NE(svg.find("bake time (s) (log)"), std::string::npos);
    EXPECT_FALSE(hasNonFiniteNumber(svg));
}

TEST(ReportMesh, BadSettingsAreErrors) {
    Scene scene;
    scene.primitives.push_back(sphere(0, 0, 0, 1, 4, 8));
    EXPECT_THROW(measureMesh(scene, skyLight(2), meshOptions({TransferMode::Shadowed}, {16}, 64)), Error);  // lighting lmax 2 < 4
    EXPECT_THROW(measureMesh(scene, skyLight(4), meshOptions({TransferMode::Auto}, {16}, 64)), Error);
    EXPECT_THROW(measureMesh(scene, skyLight(4), meshOptions({TransferMode::Shadowed}, {0}, 64)), Error);
    EXPECT_THROW(measureMesh(Scene{}, skyLight(4), meshOptions({TransferMode::Shadowed}, {16}, 64)), Error);
}

// --rays auto: the fewest doubling ray count whose replicate standard error
// meets the tolerance; recomputed here from fresh bakes, the chosen count
// meets it and half of it does not, and the estimate is the bake's actual
// error against a 2 × 2048-ray reference to within a factor 1.5.
TEST(ReportMesh, RaysAutoMeetsTheToleranceAndHalfTheRaysDoNot) {
    Scene scene;
    scene.primitives.push_back(sphere(0, 1, 0, 1, 12, 24));
    scene.primitives.push_back(plane(3, 12));
    std::vector<TriangleMeshView> views;
    for (const ScenePrimitive& p : scene.primitives) views.push_back({p.positions, p.triangles});
    const RayTracer tracer(views);
    std::vector<std::int64_t> offset;
    const SampleSet samples = vertexSamples(scene, {1, 1}, offset);
    TransferSettings settings;
    settings.mode = TransferMode::Shadowed;
    const double tolerance = 0.01;
    const RaysChoice c = chooseRays(tracer, samples, nullptr, settings, tolerance);
    ASSERT_TRUE(c.met);
    ASSERT_GE(c.rays, 32);
    ASSERT_EQ(c.tried.back().first, c.rays);
    auto stderrAt = [&](int rays) {
        TransferSettings t = settings;
        t.rays = rays;
        const TransferResult a = computeTransfer(tracer, samples, nullptr, t);
        t.seed = hashSeed(settings.seed, 1);
        return transferStandardError(a, computeTransfer(tracer, samples, nullptr, t));
    };
    EXPECT_LE(stderrAt(c.rays), tolerance) << c.rays;
    EXPECT_GT(stderrAt(c.rays / 2), tolerance) << c.rays / 2;
    // The estimate against the actual error (a reference of two 2048-ray
    // bakes, ~4× better than the chosen bake's).
    TransferSettings r = settings;
    r.rays = 2048;
    r.seed = 101;
    TransferResult ref = computeTransfer(tracer, samples, nullptr, r);
    r.seed = 102;
    const TransferResult ref2 = computeTransfer(tracer, samples, nullptr, r);
    for (std::size_t i = 0; i < ref.values.size(); ++i) ref.values[i] = 0.5f * (ref.values[i] + ref2.values[i]);
    double d2 = 0, r2 = 0;
    for (std::size_t i = 0; i < ref.values.size(); ++i) {
        const double d = double(c.result.values[i]) - ref.values[i];
        d2 += d * d, r2 += double(ref.values[i]) * ref.values[i];
    }
    const double actual = std::sqrt(d2 / r2);
    // The replicate it kept gives the same estimate (prt truncates both for --lmax auto).
    EXPECT_EQ(transferStandardError(c.result, c.replicate), c.standardError);
    EXPECT_GT(c.standardError, actual / 1.5);
    EXPECT_LT(c.standardError, actual * 1.5);
    // Unshadowed needs no rays.
    settings.mode = TransferMode::Unshadowed;
    const RaysChoice none = chooseRays(tracer, samples, nullptr, settings, tolerance);
    EXPECT_TRUE(none.met);
    EXPECT_EQ(none.rays, 0);
}

// prt --max-error measures a bake's standard error from one replicate: the
// same number on every run (fixed seeds), 0 for the closed form.
TEST(ReportMesh, BakeStandardErrorIsDeterministicAndZeroForTheClosedForm) {
    Scene scene;
    scene.primitives.push_back(sphere(0, 1, 0, 1, 8, 16));
    scene.primitives.push_back(plane(3, 8));
    std::vector<TriangleMeshView> views;
    for (const ScenePrimitive& p : scene.primitives) views.push_back({p.positions, p.triangles});
    const RayTracer tracer(views);
    std::vector<std::int64_t> offset;
    const SampleSet samples = vertexSamples(scene, {1, 1}, offset);
    TransferSettings settings;
    settings.rays = 64;
    const TransferResult baked = computeTransfer(tracer, samples, nullptr, settings);
    const double e = bakeStandardError(tracer, samples, nullptr, settings, baked);
    EXPECT_GT(e, 0.005);  // 64 rays: a few percent
    EXPECT_LT(e, 0.1);
    EXPECT_EQ(bakeStandardError(tracer, samples, nullptr, settings, baked), e);  // deterministic
    EXPECT_EQ(bakeStandardError(tracer, samples, nullptr, settings, unshadowedTransfer(samples, 4)), 0);
}

// ---------------------------------------------------------------------------
// prt --lmax auto: the truncation error of transfer

// Unshadowed transfer at normal n is T_lm = (1/π) Â_l Y_lm(n), and
// Σ_m Y_lm(n)² = (2l+1)/(4π) for every n (the addition theorem), so band l
// holds energy ∝ (2l+1) Â_l², whatever the normals. With the clamped
// cosine's Â_l (Ramamoorthi & Hanrahan 2001, eq. 8): π, 2π/3, π/4, 0,
// −π/24, 0, π/64, 0, −π/128 for l = 0..8, the truncation error at L is
// √(Σ_{l>L} (2l+1) Â_l² / Σ_{l≤8} (2l+1) Â_l²): only bands 0–2 and the
// even tail l = 4, 6, 8 are non-zero. Float storage limits the agreement to
// ~1e-6 relative.
TEST(ReportPrt, TruncationErrorOfUnshadowedTransferIsTheClampedCosineTail) {
    const double A[9] = {kPi, 2 * kPi / 3, kPi / 4, 0, -kPi / 24, 0, kPi / 64, 0, -kPi / 128};
    double band[9], total = 0;
    for (int l = 0; l <= 8; ++l) total += band[l] = (2 * l + 1) * A[l] * A[l];
    auto tail = [&](int L) {
        double t = 0;
        for (int l = L + 1; l <= 8; ++l) t += band[l];
        return std::sqrt(t / total);
    };
    SampleSet s;
    s.normals = {{0, 0, 1}, {1, 0, 0}, {0.48f, 0.6f, 0.64f}, {-0.6f, 0.0f, -0.8f}};
    s.positions = s.origins = std::vector<Float3>(s.normals.size(), Float3{0, 0, 0});
    s.excludedStart.assign(s.normals.size() + 1, 0);
    const TransferResult t = unshadowedTransfer(s, 8);
    const std::vector<double> e = truncationErrors(t);
    ASSERT_EQ(e.size(), 9u);
    for (int L = 0; L <= 8; ++L) EXPECT_NEAR(e[L], tail(L), 1e-6) << "L " << L;
    EXPECT_NEAR(tail(2), 0.08627, 1e-5);  // what bands 0–2 (nine coefficients) leave out of the clamped cosine
    EXPECT_EQ(tail(2), tail(3));          // Â_3 = 0
    EXPECT_EQ(e[8], 0);

    // The smallest L meeting each tolerance, and the next cheaper does not:
    // 10% → 2 (35.3% at 1), 5% → 4 (8.63% at 3), 3% → 6 (3.97% at 5), 1% → 8.
    for (const auto& [tolerance, expected] : std::vector<std::pair<double, int>>{{0.1, 2}, {0.05, 4}, {0.03, 6}, {0.01, 8}}) {
        const TransferLmaxChoice c = chooseTransferLmax(t, tolerance);
        EXPECT_EQ(c.lmax, expected) << tolerance;
        EXPECT_LE(c.error, tolerance);
        EXPECT_GT(tail(c.lmax - 1), tolerance);
        ASSERT_EQ(c.tried.size(), std::size_t(c.lmax + 1));
        EXPECT_EQ(c.tried.back(), c.error);
    }
    EXPECT_EQ(chooseTransferLmax(t, 1.0).lmax, 0);

    // Truncating is the bake at the smaller lmax (same values, same layout).
    const TransferResult t4 = truncateTransfer(t, 4), direct = unshadowedTransfer(s, 4);
    EXPECT_EQ(t4.lmax, 4);
    EXPECT_EQ(t4.values, direct.values);
    EXPECT_EQ(t4.sampleCount(), s.size());
    EXPECT_THROW(truncateTransfer(t4, 5), Error);
    EXPECT_THROW(truncateTransfer(t4, -1), Error);
}

// The measure on hand-made RGB transfer: the RMS is over every (sample,
// channel) vector, so e(0) = √(dropped / all) of the pooled sums; all-zero
// transfer (a closed room) has nothing to drop.
TEST(ReportPrt, TruncationErrorPoolsSamplesAndChannels) {
    TransferResult t;
    t.mode = TransferMode::Interreflected;
    t.lmax = 1;
    t.channels = 3;
    // Sample 0: R (1,0,0,0), G (2,0,0,0), B (0,0,0,0); sample 1: R (0,1,1,1), G (1,0,0,1), B (0,2,0,0).
    t.values = {1, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 0, 0, 1, 0, 2, 0, 0};
    // all = 1 + 4 + 3 + 2 + 4 = 14; dropped (i ≥ 1) = 3 + 1 + 4 = 8.
    EXPECT_NEAR(truncationErrors(t)[0], std::sqrt(8.0 / 14.0), 1e-12);
    EXPECT_EQ(truncationErrors(t)[1], 0);
    const TransferResult t0 = truncateTransfer(t, 0);
    EXPECT_EQ(t0.values, (std::vector<float>{1, 2, 0, 0, 1, 0}));
    EXPECT_EQ(t0.channels, 3);
    t.values.assign(t.values.size(), 0.0f);
    EXPECT_EQ(truncationErrors(t)[0], 0);
    EXPECT_EQ(chooseTransferLmax(t, 0).lmax, 0);
}

// Glossy rows (issue 15): a rough metal sphere on a plane under --brdf
// material, lmax 2. The head-on exit radiance of shadowed glossy transfer
// converges to its 2 × 1024-ray reference as the rays grow (rms error falls
// at each step), each row stores vertices × 81 float32 values, the
// unshadowed closed form (M = I, nothing stored) misses the plane's shadow
// by more than 5%, and the text shows the glossy header and the bytes.
TEST(ReportMesh, GlossyRowsConvergeAndCountTheirBytes) {
    Scene scene;
    scene.path = "glossy-sphere-on-plane";
    scene.primitives.push_back(sphere(0, 1, 0, 1, 8, 16));
    scene.primitives.push_back(plane(3, 8));
    for (ScenePrimitive& p : scene.primitives) p.roughnessFactor = 0.5f, p.metallicFactor = 1.0f;
    MeshReportOptions o = meshOptions({TransferMode::Unshadowed, TransferMode::Shadowed}, {16, 64, 256}, 1024);
    o.lmax = 2;
    o.brdf = parseBrdf("material");
    const MeshErrorTable t = measureMesh(scene, skyLight(2), o);
    EXPECT_EQ(t.brdf, "material");
    double previous = INFINITY;
    for (int rays : {16, 64, 256}) {
        const MeshErrorRow* r = t.find("shadowed", rays);
        ASSERT_NE(r, nullptr) << rays;
        EXPECT_LT(r->error.rms, previous) << rays;
        previous = r->error.rms;
        EXPECT_EQ(r->bytes, t.vertices * 81 * 4) << rays;
    }
    EXPECT_EQ(t.find("unshadowed", 0)->bytes, 0u);
    EXPECT_GT(t.find("unshadowed", 0)->total.mean, 0.05);
    const std::string text = reportText(nullptr, &t, std::nullopt);
    EXPECT_NE(text.find("glossy rows, --brdf material"), std::string::npos) << text;
    EXPECT_NE(text.find("bytes " + std::to_string(t.vertices * 81 * 4)), std::string::npos) << text;
    std::printf("%s", text.c_str());
}
