#include "shbake/irradiance.h"

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "shbake/projection.h"
#include "shbake/sh.h"
#include "test_util.h"

using namespace shbake;

namespace {

const Vec3 kAxes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};

ProbeTexels texelsOf(const std::string& path, int downsample = 1) {
    ProbeReader probe(path, {});
    return gatherTexels(probe, downsample);
}

std::vector<Vec3> randomNormals(int n) {
    std::mt19937_64 rng(11);
    std::normal_distribution<double> g;
    std::vector<Vec3> v(n);
    for (auto& d : v) {
        d = {g(rng), g(rng), g(rng)};
        const double len = std::hypot(d[0], d[1], d[2]);
        for (double& x : d) x /= len;
    }
    return v;
}

}  // namespace

TEST(ExactIrradiance, ConstantEnvironmentIsPi) {
    const std::string dir = test::tempDir("irr-const");
    const std::string path = test::writeLatLongExr(dir + "/one.exr", 256, 128, [](double, double, double, float* rgb) {
        rgb[0] = rgb[1] = rgb[2] = 1;
    });
    const ProbeTexels t = texelsOf(path);
    // Axis normals: their horizons fall on texel edges (W divisible by 4, H
    // even), so every texel is wholly in or out and n·D is exact: round-off only.
    const std::vector<RGB> axes = exactIrradiance(t, {kAxes, kAxes + 6});
    for (const RGB& e : axes)
        for (double v : e) EXPECT_NEAR(v, std::numbers::pi, 1e-12);
    // Any other normal clamps the texels its horizon cuts: O(texel²) ≈ 1e-4 here.
    for (const RGB& e : exactIrradiance(t, randomNormals(100)))
        for (double v : e) EXPECT_NEAR(v, std::numbers::pi, 2e-4);
}

TEST(ExactIrradiance, SingleBrightTexelFollowsTheCosineLaw) {
    const int w = 64, h = 32, row = 10, col = 40;
    std::vector<float> px(std::size_t(w) * h * 3, 0.0f);
    for (int c = 0; c < 3; ++c) px[(std::size_t(row) * w + col) * 3 + c] = 1000.0f;
    const std::string dir = test::tempDir("irr-texel");
    const std::string path = test::writeLatLongExr(dir + "/texel.exr", w, h, [&](double x, double y, double z, float* rgb) {
        const Vec3 d = latlongDirection((col + 0.5) / w, (row + 0.5) / h);
        const bool hit = std::abs(x - d[0]) + std::abs(y - d[1]) + std::abs(z - d[2]) < 1e-9;
        rgb[0] = rgb[1] = rgb[2] = hit ? 1000.0f : 0.0f;
    });
    const Texel tx = texelGeometry(Layout::LatLong, col, row, w, h);
    const double len = std::hypot(tx.vector[0], tx.vector[1], tx.vector[2]);
    // |∫ω dω| falls short of ∫dω by ~Δω·(texel angle)²/24.
    EXPECT_NEAR(len, tx.solidAngle, 1e-3 * tx.solidAngle);
    std::vector<Vec3> normals = randomNormals(200);
    const std::vector<RGB> e = exactIrradiance(texelsOf(path), normals);
    for (std::size_t i = 0; i < normals.size(); ++i) {
        const double cosine = (normals[i][0] * tx.vector[0] + normals[i][1] * tx.vector[1] + normals[i][2] * tx.vector[2]) / len;
        EXPECT_NEAR(e[i][0], 1000.0 * len * std::max(0.0, cosine), 1e-10) << i;  // one term: round-off only
    }
}

TEST(ExactIrradiance, DownsamplingAConstantProbeIsStillExact) {
    const std::string dir = test::tempDir("irr-down");
    const std::string path = test::writeLatLongExr(dir + "/one.exr", 256, 128, [](double, double, double, float* rgb) {
        rgb[0] = rgb[1] = rgb[2] = 2;
    });
    const ProbeTexels t = texelsOf(path, 4);
    EXPECT_EQ(t.size(), 64u * 32u);
    // Summed vector solid angles of 4×4 blocks are exact, and block edges are
    // texel edges, so the axis normals stay exact.
    for (const RGB& e : exactIrradiance(t, {kAxes, kAxes + 6})) EXPECT_NEAR(e[1], 2 * std::numbers::pi, 1e-12);
}

class ShVsExact : public ::testing::TestWithParam<const char*> {};

TEST_P(ShVsExact, ErrorFallsWithLmaxAndIsInThePapersRange) {
    const std::string path = test::samplePath(GetParam());
    const ProbeTexels t = texelsOf(path);
    const std::vector<Vec3> normals = layoutDirections(Layout::LatLong, 64, 32);
    const std::vector<RGB> exact = exactIrradiance(t, normals);
    double previous = INFINITY;
    for (int lmax : {2, 4, 8}) {
        ProbeReader probe(path, {});
        const IrradianceError err = relativeError(shIrradiance(projectProbe(probe, {lmax, {}}), normals), exact);
        std::printf("%s lmax %d: mean %.3f%% rms %.3f%% max %.3f%%\n", GetParam(), lmax, 100 * err.mean, 100 * err.rms, 100 * err.max);
        EXPECT_LT(err.mean, previous) << "lmax " << lmax;  // converges as lmax grows
        previous = err.mean;
        // R&H 2001 report ~1% at lmax 2 on their probes; these two have small
        // bright lights (studio softboxes, a sun), so allow up to 10%.
        if (lmax == 2) {
            EXPECT_LT(err.mean, 0.10);
        }
    }
}

INSTANTIATE_TEST_SUITE_P(SampleProbes, ShVsExact, ::testing::Values("studio.exr", "sky.exr"));

TEST(ExactIrradiance, BandLimitedLightingMatchesSHAtLmax2) {
    // L = 1 + 0.5x + 0.3y² − 0.2xz has bands ≤ 2, so E from 9 coefficients is
    // E itself; exact and SH differ by the two quadratures' O(texel²) only.
    const std::string dir = test::tempDir("irr-band");
    const std::string path = test::writeLatLongExr(dir + "/band.exr", 512, 256, [](double x, double y, double z, float* rgb) {
        rgb[0] = rgb[1] = rgb[2] = float(1 + 0.5 * x + 0.3 * y * y - 0.2 * x * z);
    });
    const auto normals = randomNormals(200);
    ProbeReader probe(path, {});
    const auto sh = shIrradiance(projectProbe(probe, {2, {}}), normals);
    const auto exact = exactIrradiance(texelsOf(path), normals);
    for (std::size_t i = 0; i < normals.size(); ++i) EXPECT_NEAR(sh[i][0], exact[i][0], 2e-4 * std::numbers::pi) << i;
}

TEST(ExactIrradiance, DeterministicAcrossThreadCounts) {
    const ProbeTexels t = texelsOf(test::samplePath("sky.exr"), 2);
    const auto normals = randomNormals(64);
    const auto a = exactIrradiance(t, normals);
    std::vector<RGB> b;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        b = exactIrradiance(t, normals);
    }
    EXPECT_EQ(a, b);  // each normal's sum runs in one fixed order
}
