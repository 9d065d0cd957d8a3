// GGX prefiltering (prefilter.h) against closed forms and an independent
// estimator: a constant probe stays constant; a smooth analytic probe
// against Karis's importance-sampled estimator (GGX half vectors, the
// analytic radiance at each reflected direction, weights n·l); a wrong α
// fails that comparison; bad α is refused.
#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "shbake/core/error.h"
#include "shbake/core/sampling.h"
#include "shbake/lighting/prefilter.h"
#include "shbake/probe/layout.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;

// A smooth probe, brighter toward +Y and +X, never zero.
RGB radiance(const Vec3& d) {
    const double up = std::max(0.0, d[1]);
    return {0.2 + up * up * up + 0.5 * std::max(0.0, d[0]), 0.3 + up * up, 0.4 + 0.2 * d[2]};
}

ProbeTexels latlongTexels(int W, int H) {
    ProbeTexels t;
    for (int r = 0; r < H; ++r)
        for (int c = 0; c < W; ++c) {
            const Texel tx = texelGeometry(Layout::LatLong, c, r, W, H);
            const RGB L = radiance(tx.direction);
            t.x.push_back(tx.vector[0]), t.y.push_back(tx.vector[1]), t.z.push_back(tx.vector[2]);
            t.r.push_back(L[0]), t.g.push_back(L[1]), t.b.push_back(L[2]);
        }
    return t;
}

// Karis's estimator: h from GGX's D(h)(n·h) (θ_h = atan(α √(u/(1−u)))),
// l = 2 (n·h) h − n, Σ L(l) (n·l) / Σ (n·l) over the l above the horizon.
RGB karis(const Vec3& n, double alpha, int samples) {
    std::array<double, 3> t, b;
    orthonormalBasis({n[0], n[1], n[2]}, t, b);
    RGB sum{0, 0, 0};
    double weight = 0;
    for (int j = 0; j < samples; ++j) {
        const auto [u, v] = samplePoint2D(Sequence::Sobol, 7, std::uint32_t(j));
        const double theta = std::atan(alpha * std::sqrt(u / (1 - u))), phi = 2 * kPi * v;
        const double s = std::sin(theta), c = std::cos(theta);
        Vec3 h;
        for (int k = 0; k < 3; ++k) h[k] = s * std::cos(phi) * t[k] + s * std::sin(phi) * b[k] + c * n[k];
        const double nh = dot(n, h);
        Vec3 l;
        for (int k = 0; k < 3; ++k) l[k] = 2 * nh * h[k] - n[k];
        const double nl = dot(n, l);
        if (nl <= 0) continue;
        const RGB L = radiance(l);
        for (int k = 0; k < 3; ++k) sum[k] += L[k] * nl;
        weight += nl;
    }
    return {sum[0] / weight, sum[1] / weight, sum[2] / weight};
}

TEST(Prefilter, ConstantProbeStaysConstant) {
    ProbeTexels t = latlongTexels(64, 32);
    for (std::size_t k = 0; k < t.size(); ++k) t.r[k] = 2, t.g[k] = 3, t.b[k] = 5;
    const std::vector<Vec3> dirs = {{1, 0, 0}, {0, -1, 0}, {0.3, 0.4, -0.5}};
    for (double alpha : {0.05, 0.5, 1.0})
        for (const RGB& L : prefilterGgx(t, alpha, dirs)) {
            // A weighted mean of equal values: rounding only.
            EXPECT_NEAR(L[0], 2, 1e-12);
            EXPECT_NEAR(L[1], 3, 1e-12);
            EXPECT_NEAR(L[2], 5, 1e-12);
        }
}

TEST(Prefilter, MatchesImportanceSampledEstimator) {
    const ProbeTexels t = latlongTexels(512, 256);
    const std::vector<Vec3> dirs = {{0, 1, 0}, {1, 0, 0}, {0, 0, -1}, normalized(Vec3{0.5, 0.6, 0.62})};
    double worst = 0, control = 0;
    for (double alpha : {0.25, 0.6, 1.0}) {
        const std::vector<RGB> q = prefilterGgx(t, alpha, dirs);
        const std::vector<RGB> wrong = prefilterGgx(t, alpha * alpha, dirs);  // roughness taken for α
        for (std::size_t i = 0; i < dirs.size(); ++i) {
            const RGB ref = karis(dirs[i], alpha, 1 << 16);
            for (int c = 0; c < 3; ++c) {
                worst = std::max(worst, std::abs(q[i][c] - ref[c]) / ref[c]);
                control = std::max(control, std::abs(wrong[i][c] - ref[c]) / ref[c]);
            }
        }
    }
    std::printf("prefilter against Karis's estimator (65536 samples): largest relative difference %.3g; alpha^2 for alpha: %.3g\n",
                worst, control);
    // 65536 Sobol samples of a smooth integrand plus the 0.7° texels'
    // quadrature error of the kinked max(0, ·) terms: 1.5e-5 measured.
    EXPECT_LT(worst, 1e-4);
    EXPECT_GT(control, 2e-2);
}

// A correction adds to the numerator only: taking texels' whole radiance
// out through it equals zeroing them in the probe.
TEST(Prefilter, CorrectionTakesRadianceOut) {
    ProbeTexels t = latlongTexels(64, 32), zeroed = t, correction;
    for (std::size_t k : {std::size_t(0), std::size_t(1), std::size_t(16), std::size_t(40), std::size_t(70)}) {  // around +Y
        correction.x.push_back(t.x[k]), correction.y.push_back(t.y[k]), correction.z.push_back(t.z[k]);
        correction.r.push_back(-t.r[k]), correction.g.push_back(-t.g[k]), correction.b.push_back(-t.b[k]);
        zeroed.r[k] = zeroed.g[k] = zeroed.b[k] = 0;
    }
    const std::vector<Vec3> dirs = {{0, 1, 0}, {1, 0.5, 0}, {0.2, 0.9, -0.3}};
    for (double alpha : {0.1, 1.0}) {
        const std::vector<RGB> a = prefilterGgx(t, alpha, dirs, &correction), b = prefilterGgx(zeroed, alpha, dirs);
        const std::vector<RGB> whole = prefilterGgx(t, alpha, dirs);
        double moved = 0;
        for (std::size_t i = 0; i < dirs.size(); ++i)
            for (int c = 0; c < 3; ++c) {
                EXPECT_NEAR(a[i][c], b[i][c], 1e-12 * whole[i][c]);  // the same sums in another order
                moved = std::max(moved, std::abs(whole[i][c] - b[i][c]) / whole[i][c]);
            }
        EXPECT_GT(moved, 1e-4) << alpha;  // the texels mattered
    }
}

TEST(Prefilter, RefusesBadAlpha) {
    const ProbeTexels t = latlongTexels(8, 4);
    EXPECT_THROW(prefilterGgx(t, 0, {{0, 1, 0}}), Error);
    EXPECT_THROW(prefilterGgx(t, 1.5, {{0, 1, 0}}), Error);
}

}  // namespace
