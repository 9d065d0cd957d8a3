#include "shbake/lighting/projection.h"

#include <cmath>
#include <numbers>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include "shbake/core/sh.h"
#include "test_util.h"

using namespace shbake;

namespace {

SHCoefficients projectFile(const std::string& path, int lmax, double rotateY = 0) {
    ProbeReader probe(path, {});
    return projectProbe(probe, {lmax, {rotateY, 0, 0}});
}

// Independent reference: per-pixel sum of Y_lm(d) L(d) Δω, with the basis
// from std::assoc_legendre (no Condon–Shortley phase in C++'s definition)
// and factorial normalisation, in the world frame, and the SPEC §2 pixel
// direction written out here. Shares only OpenImageIO with the library.
std::vector<std::array<double, 3>> bruteForce(const std::string& path, int lmax) {
    OIIO::ImageBuf img(path);
    img.read(0, 0, true, OIIO::TypeFloat);
    const int w = img.spec().width, h = img.spec().height, n = shCount(lmax);
    std::vector<float> px(std::size_t(w) * h * img.nchannels());
    img.get_pixels(img.roi(), OIIO::TypeFloat, px.data());
    const double pi = std::numbers::pi;
    std::vector<double> norm(n);  // the factorial normalisation of each (l, m)
    for (int l = 0; l <= lmax; ++l)
        for (int m = -l; m <= l; ++m) {
            const int am = std::abs(m);
            norm[shIndex(l, m)] = std::sqrt((2 * l + 1) / (4 * pi) * std::tgamma(l - am + 1) / std::tgamma(l + am + 1));
        }
    std::vector<std::vector<double>> rows(h, std::vector<double>(std::size_t(n) * 3, 0.0));
    tbb::parallel_for(0, h, [&](int r) {
        const double t0 = pi * r / h, t1 = pi * (r + 1) / h, dw = 2 * pi / w * (std::cos(t0) - std::cos(t1));
        for (int c = 0; c < w; ++c) {
            const double theta = pi * (r + 0.5) / h, phi = 2 * pi * (c + 0.5) / w;
            const double d[3] = {-std::sin(theta) * std::cos(phi), std::cos(theta), -std::sin(theta) * std::sin(phi)};
            const double tw = std::acos(std::clamp(d[2], -1.0, 1.0)), pw = std::atan2(d[1], d[0]);
            const float* p = &px[(std::size_t(r) * w + c) * img.nchannels()];
            for (int l = 0; l <= lmax; ++l)
                for (int m = -l; m <= l; ++m) {
                    const int am = std::abs(m);
                    const double k = norm[shIndex(l, m)], plm = std::assoc_legendre(l, am, std::cos(tw));
                    const double y = m == 0 ? k * plm
                                   : m > 0  ? std::numbers::sqrt2 * k * plm * std::cos(m * pw)
                                            : std::numbers::sqrt2 * k * plm * std::sin(am * pw);
                    for (int ch = 0; ch < 3; ++ch) rows[r][shIndex(l, m) * 3 + ch] += y * dw * p[ch];
                }
        }
    });
    std::vector<std::array<double, 3>> out(n, {0, 0, 0});
    for (int r = 0; r < h; ++r)
        for (int i = 0; i < n; ++i)
            for (int ch = 0; ch < 3; ++ch) out[i][ch] += rows[r][i * 3 + ch];
    return out;
}

}  // namespace

TEST(Projection, WhiteFurnace) {
    // L ≡ 1. Exact pixel solid angles sum to 4π, so L00 = 2√π up to round-off.
    // The other coefficients are sums of Y_lm at row centres (the midpoint
    // rule in θ), which vanish only to O(Δθ²): checked as a convergence rate.
    auto furnace = [](int w, int h) {
        const std::string dir = test::tempDir("white");
        return projectFile(test::writeLatLongExr(dir + "/one.exr", w, h, [](double, double, double, float* rgb) {
                               rgb[0] = rgb[1] = rgb[2] = 1;
                           }),
                           4);
    };
    const SHCoefficients coarse = furnace(512, 256), fine = furnace(1024, 512);
    double worstCoarse = 0, worstFine = 0;
    for (int ch = 0; ch < 3; ++ch) {
        EXPECT_NEAR(fine.rgb[0][ch], 2 * std::sqrt(std::numbers::pi), 1e-12);  // round-off of 5e5 terms
        for (int i = 1; i < shCount(4); ++i) {
            worstCoarse = std::max(worstCoarse, std::abs(coarse.rgb[i][ch]));
            worstFine = std::max(worstFine, std::abs(fine.rgb[i][ch]));
        }
    }
    // Midpoint error ≈ Δθ²/24 · ∫|f''|: ~1e-5 at 512 rows for l ≤ 4, and
    // exactly 4× smaller per halving of Δθ (ratio 3.9–4.1 allows the O(Δθ⁴) term).
    EXPECT_LT(worstFine, 2e-5);
    EXPECT_NEAR(worstCoarse / worstFine, 4.0, 0.1);
    for (const auto& n : {std::array<double, 3>{0, 1, 0}, {0.6, 0, -0.8}, {0, -1, 0}}) {
        const RGB e = irradianceAt(fine, n[0], n[1], n[2]);
        // Â_l|Y_lm| ≤ 1 times the coefficients' O(Δθ²) error above.
        for (double v : e) EXPECT_NEAR(v, std::numbers::pi, 1e-4);
    }
}

TEST(Projection, ClampedCosineAboutY) {
    // max(y, 0) in the world basis: L00 = √π/2, L1−1 = √(π/3) (Y1−1 ∝ y), and the
    // l=2 zonal √(5π)/8 about +Y rotates into L20 = −½·0.495416 = −0.247708 and
    // L22 = −(√3/2)·0.495416 = −0.429043; every other coefficient is 0.
    const std::string dir = test::tempDir("cosine");
    const std::string path = test::writeLatLongExr(dir + "/cos.exr", 1024, 512, [](double, double y, double, float* rgb) {
        rgb[0] = rgb[1] = rgb[2] = float(std::max(y, 0.0));
    });
    const SHCoefficients sh = projectFile(path, 2);
    const double expected[9] = {0.886227, 1.023327, 0, 0, 0, 0, -0.247708, 0, -0.429043};
    // References have 6 decimals; the pixel-centre rule errs by O(Δθ²) ≈ 4e-5 at
    // 512 rows, and float storage of the pixels by ~1e-7 relative.
    for (int i = 0; i < 9; ++i) EXPECT_NEAR(sh.rgb[i][0], expected[i], 5e-5) << "i " << i;
}

class ProjectionVsBruteForce : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

TEST_P(ProjectionVsBruteForce, MatchesPerPixelSum) {
    const auto [name, lmax] = GetParam();
    const std::string path = test::samplePath(name);
    const SHCoefficients sh = projectFile(path, lmax);
    const auto ref = bruteForce(path, lmax);
    double scale = 0;
    for (const auto& c : ref)
        for (double v : c) scale = std::max(scale, std::abs(v));
    // Relative to the largest coefficient: both sums are in double over 131072
    // pixels in different orders (~1e-13), plus the library's rotation into
    // the world frame and std::assoc_legendre's own round-off at l = 30.
    for (int i = 0; i < shCount(lmax); ++i)
        for (int ch = 0; ch < 3; ++ch) ASSERT_NEAR(sh.rgb[i][ch], ref[i][ch], 1e-10 * scale) << name << " i " << i << " ch " << ch;
}

INSTANTIATE_TEST_SUITE_P(SampleProbes, ProjectionVsBruteForce,
                         ::testing::Combine(::testing::Values("studio.exr", "sky.exr"), ::testing::Values(2, 8, 30)));

TEST(Projection, RotateY90EqualsQuarterWidthColumnShift) {
    // A right-handed quarter turn about +Y takes +X (u = ½) to −Z (u = ¼), so the
    // turned probe's column c is the original column c + W/4. W divisible by 4
    // maps pixel centres onto pixel centres: the two projections are the same
    // sums in another order (round-off only).
    const std::string src = test::samplePath("studio.exr");
    OIIO::ImageBuf img(src);
    img.read(0, 0, true, OIIO::TypeFloat);
    const int w = img.spec().width;
    OIIO::ImageBuf shifted = OIIO::ImageBufAlgo::circular_shift(img, -w / 4, 0);
    shifted.specmod().attribute("compression", "zip");  // the source's DWAB is lossy
    const std::string dir = test::tempDir("rotate");
    ASSERT_TRUE(shifted.write(dir + "/shifted.exr", OIIO::TypeFloat));
    for (int lmax : {2, 8}) {
        const SHCoefficients rotated = projectFile(src, lmax, 90), moved = projectFile(dir + "/shifted.exr", lmax);
        for (int i = 0; i < shCount(lmax); ++i)
            for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(rotated.rgb[i][ch], moved.rgb[i][ch], 1e-10 * std::abs(moved.rgb[0][ch])) << i;
    }
}

TEST(Projection, DeterministicAcrossThreadCounts) {
    const std::string path = test::samplePath("sky.exr");
    const SHCoefficients a = projectFile(path, 8);
    SHCoefficients b;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        b = projectFile(path, 8);
    }
    EXPECT_EQ(a.rgb, b.rgb);  // bit-identical: rows are combined serially in order
}
