#include "shbake/lighting/irradiance.h"

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "shbake/lighting/projection.h"
#include "shbake/core/sh.h"
#include "test_util.h"
#include "fixtures.h"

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

// ---------------------------------------------------------------------------
// exactIrradiance's lat-long runs against the brute force, texel by texel.

namespace {

// The largest |fast − brute| over normals and colours, relative to the mean
// of the brute force's values (the mean irradiance).
double runsAgainstBruteForce(const ProbeTexels& t, const std::vector<Vec3>& normals) {
    EXPECT_GT(t.rows, 0) << "not read as lat-long rows: the test would compare the brute force with itself";
    const std::vector<RGB> fast = exactIrradiance(t, normals), brute = bruteForceIrradiance(t, normals);
    double mean = 0, worst = 0;
    for (const RGB& e : brute)
        for (double v : e) mean += v;
    mean /= 3.0 * brute.size();
    for (std::size_t i = 0; i < normals.size(); ++i)
        for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(fast[i][c] - brute[i][c]));
    return mean > 0 ? worst / mean : worst;
}

// Normals on which the runs' ends fall exactly, or to rounding, on texels:
// the axes, the poles, ±45° in longitude, and n ⟂ D_k for a spread of
// texels k (n·D_k = 0 to rounding, so texel k sits on the run's end).
std::vector<Vec3> boundaryNormals(const ProbeTexels& t) {
    std::vector<Vec3> v(kAxes, kAxes + 6);
    for (double s : {1.0, -1.0}) v.push_back({s, 0, s}), v.push_back({s, 0, -s}), v.push_back({s, s, 0}), v.push_back({0, s, s});
    std::mt19937_64 rng(5);
    std::normal_distribution<double> g;
    const std::size_t step = std::max<std::size_t>(1, t.size() / 97);
    for (std::size_t k = 0; k < t.size(); k += step) {
        const Vec3 d{t.x[k], t.y[k], t.z[k]}, a{g(rng), g(rng), g(rng)};
        v.push_back({d[1] * a[2] - d[2] * a[1], d[2] * a[0] - d[0] * a[2], d[0] * a[1] - d[1] * a[0]});
    }
    return v;
}

std::vector<Vec3> testNormals(const ProbeTexels& t) {
    std::vector<Vec3> v = layoutDirections(Layout::LatLong, 32, 16), more = randomNormals(300), edge = boundaryNormals(t);
    v.insert(v.end(), more.begin(), more.end());
    v.insert(v.end(), edge.begin(), edge.end());
    v.push_back({0, 0, 0});  // gives 0 both ways
    return v;
}

// Same texels summed in another order: round-off, ~1e-14 of the mean here.
constexpr double kRunsTolerance = 1e-10;

}  // namespace

class RunsOnSamples : public ::testing::TestWithParam<std::tuple<const char*, int>> {};

TEST_P(RunsOnSamples, MatchTheBruteForce) {
    const auto [name, downsample] = GetParam();
    const ProbeTexels t = texelsOf(test::samplePath(name), downsample);
    const double d = runsAgainstBruteForce(t, testNormals(t));
    std::printf("%s downsample %d (%dx%d blocks): max |runs - brute| = %.3g of the mean\n", name, downsample, t.columns,
                t.rows, d);
    EXPECT_LE(d, kRunsTolerance);
}

// 512×256 samples; 3, 5 and 7 do not divide 512 (a narrower last block per row).
INSTANTIATE_TEST_SUITE_P(SampleProbes, RunsOnSamples,
                         ::testing::Combine(::testing::Values("studio.exr", "sky.exr"), ::testing::Values(1, 2, 3, 5, 7)));

TEST(ExactIrradiance, RunsMatchTheBruteForceNextToASun) {
    // One texel 1e6 times brighter than the rest: the prefix sums of its row
    // jump by ~1e6 there, and a run ending just past it subtracts two large
    // values (the compensated prefix sums keep the difference to ~1e-16 of them).
    const int w = 256, h = 128, row = 37, col = 101;
    const Vec3 sun = latlongDirection((col + 0.5) / w, (row + 0.5) / h);
    const std::string dir = test::tempDir("irr-runs-sun");
    const std::string path = test::writeLatLongExr(dir + "/sun.exr", w, h, [&](double x, double y, double z, float* rgb) {
        const bool hit = std::abs(x - sun[0]) + std::abs(y - sun[1]) + std::abs(z - sun[2]) < 1e-9;
        rgb[0] = hit ? 1e6f : float(1 + 0.5 * x);
        rgb[1] = hit ? 2e6f : float(1 + 0.3 * y);
        rgb[2] = hit ? 5e5f : float(1 - 0.2 * z);
    });
    const ProbeTexels t = texelsOf(path);
    // Normals whose horizons pass through the sun texel and its neighbours
    // (n ⟂ their D), and normals facing away from the sun: its row's sum is
    // then a difference of prefix sums on either side of it.
    std::vector<Vec3> normals = testNormals(t);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> g;
    for (int dc = -2; dc <= 2; ++dc)
        for (int i = 0; i < 20; ++i) {
            const Texel tx = texelGeometry(Layout::LatLong, col + dc, row, w, h);
            const Vec3 a{g(rng), g(rng), g(rng)}, d = tx.vector;
            normals.push_back({d[1] * a[2] - d[2] * a[1], d[2] * a[0] - d[0] * a[2], d[0] * a[1] - d[1] * a[0]});
        }
    for (int i = 0; i < 50; ++i) {
        const Vec3 a{g(rng), g(rng), g(rng)};
        normals.push_back({-sun[0] + 0.3 * a[0], -sun[1] + 0.3 * a[1], -sun[2] + 0.3 * a[2]});
    }
    // Horizons that pass the sun texel's centre at 1e-9 … 3e-7 rad, either
    // side: closer than the run prediction's ~2e-8 rad error, so only the
    // check of the ends (not the sinusoid alone) keeps the brute force's
    // decision there (the sun's term, ~1e-6 of the mean per 1e-8 rad, is far
    // above the tolerance).
    const Texel st = texelGeometry(Layout::LatLong, col, row, w, h);
    const double len = std::hypot(st.vector[0], st.vector[1], st.vector[2]);
    for (int i = 0; i < 10; ++i) {
        const Vec3 a{g(rng), g(rng), g(rng)}, d = st.vector;
        const Vec3 p{d[1] * a[2] - d[2] * a[1], d[2] * a[0] - d[0] * a[2], d[0] * a[1] - d[1] * a[0]};
        const double plen = std::hypot(p[0], p[1], p[2]);
        for (double eps : {1e-9, 3e-9, 1e-8, 2e-8, 3e-8, 1e-7, 3e-7})
            for (double sign : {1.0, -1.0})
                normals.push_back({p[0] / plen + sign * eps * d[0] / len, p[1] / plen + sign * eps * d[1] / len,
                                   p[2] / plen + sign * eps * d[2] / len});
    }
    const double d = runsAgainstBruteForce(t, normals);
    std::printf("sun: max |runs - brute| = %.3g of the mean\n", d);
    EXPECT_LE(d, kRunsTolerance);
}

TEST(ExactIrradiance, RunsMatchTheBruteForceOnTinyAndOddProbes) {
    // 2×1 (one row, two texels), 6×3 and 14×7 (odd heights: an equator row
    // with Y ≈ 0), merged into odd block counts (7 of 14), blocks that do not
    // divide W (a narrower last block), and one block per row (no run at all).
    const std::string dir = test::tempDir("irr-runs-tiny");
    for (auto [w, h] : {std::pair{2, 1}, {6, 3}, {14, 7}, {10, 5}, {34, 17}}) {
        const std::string path =
            test::writeLatLongExr(dir + "/p" + std::to_string(w) + ".exr", w, h, [](double x, double y, double z, float* rgb) {
                rgb[0] = float(2 + std::sin(7 * x + 3 * y));
                rgb[1] = float(2 + std::cos(5 * z - 2 * x));
                rgb[2] = float(1 + y * y);
            });
        for (int n : {1, 2, 3, 4, 7, 16}) {
            const ProbeTexels t = texelsOf(path, n);
            EXPECT_EQ(t.columns, (w + n - 1) / n);
            EXPECT_EQ(t.uniform, w / n);
            const double d = runsAgainstBruteForce(t, testNormals(t));
            EXPECT_LE(d, kRunsTolerance) << w << "x" << h << " downsample " << n;
        }
    }
}

TEST(ExactIrradiance, RunsMatchTheBruteForceUnderRotation) {
    // The CLI's --rotate turns the normals: every direction, not only the map's.
    const ProbeTexels t = texelsOf(test::samplePath("studio.exr"));
    std::vector<Vec3> normals = layoutDirections(Layout::LatLong, 64, 32);
    const double c = std::cos(0.3), s = std::sin(0.3);
    for (Vec3& n : normals) n = {c * n[0] + s * n[1], -s * n[0] + c * n[1], n[2]};
    EXPECT_LE(runsAgainstBruteForce(t, normals), kRunsTolerance);
}

TEST(ExactIrradiance, OtherLayoutsTakeTheBruteForce) {
    // A cube cross has no lat-long rows: exactIrradiance is the brute force itself.
    const int n = 8;
    const std::string dir = test::tempDir("irr-cross");
    const std::string path = dir + "/cross.exr";
    {
        std::vector<float> img(std::size_t(4 * n) * 3 * n * 3, 0.0f);
        for (std::size_t i = 0; i < img.size(); ++i) img[i] = float(1 + (i * 2654435761u % 97) / 97.0);
        shbake::fixtures::writeFloatImage(path, 4 * n, 3 * n, 3, img.data());
    }
    const ProbeTexels t = texelsOf(path);
    EXPECT_EQ(t.rows, 0);
    const std::vector<Vec3> normals = randomNormals(50);
    EXPECT_EQ(exactIrradiance(t, normals), bruteForceIrradiance(t, normals));
}

TEST(ExactIrradiance, ReadingBandByBandGivesTheSameBits) {
    // exactIrradiance(probe, …) never holds the whole probe's texels, but sums
    // the same rows in the same order as exactIrradiance(gatherTexels(…), …).
    const std::vector<Vec3> normals = randomNormals(200);
    for (int n : {1, 3}) {
        ProbeReader a(test::samplePath("studio.exr"), {}), b(test::samplePath("studio.exr"), {});
        std::size_t count = 0;
        const std::vector<RGB> streamed = exactIrradiance(a, n, normals, &count);
        const ProbeTexels t = gatherTexels(b, n);
        EXPECT_EQ(count, t.size()) << "downsample " << n;
        EXPECT_EQ(streamed, exactIrradiance(t, normals)) << "downsample " << n;
    }
}

TEST(ExactIrradiance, ReadingBandByBandIsTheSameForEveryThreadCount) {
    // The CLI's path: a lat-long probe's pixels straight into the runs'
    // tables, band by band (downsample 1), and merged blocks (3).
    const std::vector<Vec3> normals = randomNormals(200);
    for (int n : {1, 3}) {
        auto exact = [&] {
            ProbeReader probe(test::samplePath("studio.exr"), {});
            return exactIrradiance(probe, n, normals);
        };
        const std::vector<RGB> a = exact();
        std::vector<RGB> b;
        {
            tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
            b = exact();
        }
        EXPECT_EQ(a, b) << "downsample " << n;  // each normal adds its rows in one fixed order
    }
}

TEST(ExactIrradiance, GatheredLatLongVectorsAreTexelGeometrys) {
    // gatherTexels turns each row's first texel (and block) about +Y instead
    // of integrating every texel: the same D as texelGeometry's sums, to rounding.
    const std::string path = test::samplePath("sky.exr");
    const int w = 512, h = 256;
    for (int n : {1, 3}) {
        const ProbeTexels t = texelsOf(path, n);
        const int bw = (w + n - 1) / n;
        double worst = 0;
        for (int br = 0; br < t.rows; ++br)
            for (int bc = 0; bc < bw; ++bc) {
                Vec3 sum{0, 0, 0};
                for (int r = br * n; r < std::min(h, (br + 1) * n); ++r)
                    for (int c = bc * n; c < std::min(w, (bc + 1) * n); ++c)
                        for (int k = 0; k < 3; ++k) sum[k] += texelGeometry(Layout::LatLong, c, r, w, h).vector[k];
                const std::size_t i = std::size_t(br) * bw + bc;
                const double d = std::hypot(t.x[i] - sum[0], t.y[i] - sum[1], t.z[i] - sum[2]);
                worst = std::max(worst, d / std::hypot(sum[0], sum[1], sum[2]));
            }
        EXPECT_LT(worst, 1e-13) << "downsample " << n;  // a few roundings of the rotation and the sums
    }
}
