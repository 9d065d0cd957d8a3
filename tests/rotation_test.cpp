#include "shbake/core/rotation.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "shbake/lighting/projection.h"
#include "shbake/core/sh.h"
#include "test_util.h"

using namespace shbake;

namespace {
std::array<double, 3> rotate(const Mat3& r, const std::array<double, 3>& v) {
    std::array<double, 3> o{};
    for (int i = 0; i < 3; ++i) o[i] = r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2];
    return o;
}
}  // namespace

TEST(Rotation, IdentityIsExact) {
    SHRotation rot(identityMat3(), 8);
    std::vector<double> c(shCount(8) * 3);
    for (std::size_t i = 0; i < c.size(); ++i) c[i] = std::sin(double(i));
    auto r = c;
    rot.apply(r, 3);
    EXPECT_EQ(r, c);
}

TEST(Rotation, RotatedBasisEqualsBasisOfRotatedDirection) {
    // Definition: Y(R s) = D Y(s), i.e. Σ_b D_ab Y_b(s) = Y_a(R s).
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-180, 180);
    for (int lmax : {8, 30}) {
        const Mat3 r = rotationYawPitchRoll(u(rng), u(rng), u(rng));
        SHRotation rot(r, lmax);
        for (int t = 0; t < 20; ++t) {
            std::array<double, 3> s{u(rng), u(rng), u(rng)};
            const double len = std::hypot(s[0], s[1], s[2]);
            for (double& v : s) v /= len;
            std::vector<double> ys = evalSH(lmax, s[0], s[1], s[2]);
            const auto rs = rotate(r, s);
            const std::vector<double> expected = evalSH(lmax, rs[0], rs[1], rs[2]);
            rot.apply(ys, 1);
            // Quadrature is exact; round-off of (2l+1)-term sums of |Y| ≤ √((2l+1)/4π).
            for (std::size_t i = 0; i < ys.size(); ++i) ASSERT_NEAR(ys[i], expected[i], lmax < 10 ? 1e-13 : 1e-11) << "lmax " << lmax << " i " << i;
        }
    }
}

TEST(Rotation, ComposesAndIsOrthogonal) {
    const Mat3 a = rotationYawPitchRoll(30, 40, 50), b = rotationYawPitchRoll(-70, 10, 120);
    const int lmax = 10;
    SHRotation ra(a, lmax), rb(b, lmax), rab(multiply(a, b), lmax);
    std::vector<double> c(shCount(lmax));
    for (std::size_t i = 0; i < c.size(); ++i) c[i] = std::cos(3.0 * i) / (1 + i);
    auto twoSteps = c, oneStep = c;
    rb.apply(twoSteps, 1);
    ra.apply(twoSteps, 1);
    rab.apply(oneStep, 1);
    for (std::size_t i = 0; i < c.size(); ++i) EXPECT_NEAR(twoSteps[i], oneStep[i], 1e-13);  // round-off only
    for (int l = 0; l <= lmax; ++l) {
        const int n = 2 * l + 1;
        const auto& d = ra.band(l);
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                double dot = 0;
                for (int k = 0; k < n; ++k) dot += d[i * n + k] * d[j * n + k];
                EXPECT_NEAR(dot, i == j ? 1.0 : 0.0, 1e-13);
            }
    }
}

TEST(Rotation, GimbalPitchPlusMinus90) {
    // At pitch ±90° yaw and roll act about the same axis; the SH rotation must
    // still equal the rotation of the directions.
    for (double pitch : {90.0, -90.0}) {
        const Mat3 r = rotationYawPitchRoll(25, pitch, 40);
        SHRotation rot(r, 6);
        const std::array<double, 3> s{0.48, -0.6, 0.64};
        std::vector<double> ys = evalSH(6, s[0], s[1], s[2]);
        const auto rs = rotate(r, s);
        const auto expected = evalSH(6, rs[0], rs[1], rs[2]);
        rot.apply(ys, 1);
        for (std::size_t i = 0; i < ys.size(); ++i) EXPECT_NEAR(ys[i], expected[i], 1e-13);
    }
}

TEST(Rotation, QuarterTurnsAreExactMatrices) {
    const Mat3 r = rotationY(90);
    EXPECT_EQ(rotate(r, {1, 0, 0}), (std::array<double, 3>{0, 0, -1}));  // right-handed about +Y: +X → −Z
    EXPECT_EQ(rotate(rotationY(-270), {1, 0, 0}), (std::array<double, 3>{0, 0, -1}));
}

TEST(Rotation, EqualsReprojectionOfTheRotatedProbe) {
    // f(d) smooth with all bands ≤ 8 populated; g(d) = f(R⁻¹ d) rendered and
    // projected must equal D(R)·proj(f). Both projections are midpoint rules
    // at 1024×512 (error O(Δθ²) ≈ 5e-5 on coefficients of ~1).
    auto f = [](const std::array<double, 3>& d) {
        return 1 + 0.6 * d[0] - 0.3 * d[1] * d[2] + 2 * std::exp(5 * (0.6 * d[0] + 0.8 * d[1] - 1));
    };
    const Mat3 r = rotationYawPitchRoll(35, -50, 20);
    const std::string dir = test::tempDir("rotation-reproject");
    auto write = [&](const std::string& name, bool rotated) {
        return test::writeLatLongExr(dir + "/" + name, 1024, 512, [&](double x, double y, double z, float* rgb) {
            std::array<double, 3> d{x, y, z}, src = d;
            if (rotated)
                for (int i = 0; i < 3; ++i) src[i] = r[0][i] * d[0] + r[1][i] * d[1] + r[2][i] * d[2];  // R⁻¹ = Rᵀ
            rgb[0] = rgb[1] = rgb[2] = float(f(src));
        });
    };
    const std::string plain = write("f.exr", false), turned = write("g.exr", true);
    ProbeReader a(plain, {}), b(turned, {});
    const SHCoefficients viaRotation = projectProbe(a, {8, {35, -50, 20}});
    const SHCoefficients viaImage = projectProbe(b, {8, {}});
    for (int i = 0; i < shCount(8); ++i) EXPECT_NEAR(viaRotation.rgb[i][0], viaImage.rgb[i][0], 2e-4) << "i " << i;
}
