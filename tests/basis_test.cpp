// Lighting representations (basis.h): ZH3 reproduces lighting that is L1
// plus a zonal band 2 along the L1 axis exactly; the zonal fit is the
// least-squares one; Geomerics' reconstruction keeps the mean irradiance E0
// and is exact at a delta light's direction; the hallucinated zonal
// coefficient is the paper's curve; sizes, names and refusals.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "shbake/lighting/basis.h"
#include "shbake/core/error.h"
#include "shbake/core/sh.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;

SHCoefficients radiance(int lmax) {
    SHCoefficients sh;
    sh.lmax = lmax;
    sh.rgb.assign(shCount(lmax), RGB{0, 0, 0});
    return sh;
}

// A delta light of power 1 per channel toward d: L_lm = Y_lm(d).
SHCoefficients delta(const Vec3& d, int lmax) {
    SHCoefficients sh = radiance(lmax);
    const std::vector<double> y = evalSH(lmax, d[0], d[1], d[2]);
    for (int i = 0; i < shCount(lmax); ++i) sh.rgb[i] = {y[i], y[i], y[i]};
    return sh;
}

}  // namespace

TEST(Basis, Zh3IsExactForL1PlusAZonalBandAlongItsAxis) {
    const Vec3 a = normalized({0.3, 0.8, -0.5});
    SHCoefficients sh = radiance(2);
    const std::vector<double> y = evalSH(2, a[0], a[1], a[2]);
    const double z[3] = {0.2, -0.1, 0.35};  // zonal coefficients per channel
    for (int c = 0; c < 3; ++c) {
        sh.rgb[0][c] = 1.0 + c;
        for (int m = -1; m <= 1; ++m) sh.rgb[shIndex(1, m)][c] = (0.5 + 0.1 * c) * y[shIndex(1, m)];  // L1 along a
        // z Y20(a·ω) = z √(4π/5) Σ_m Y2m(a) Y2m(ω) (the addition theorem).
        for (int m = -2; m <= 2; ++m) sh.rgb[shIndex(2, m)][c] = z[c] * std::sqrt(4 * kPi / 5) * y[shIndex(2, m)];
    }
    const BasisLighting b = toBasis(sh, LightingBasis::Zh3);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(b.axis[k], a[k], 1e-12);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(b.zonal[c], z[c], 1e-12) << c;
    const std::vector<Vec3> normals = fibonacciSphere(500);
    const std::vector<RGB> zh3 = basisIrradiance(b, normals), full = basisIrradiance(toBasis(sh, LightingBasis::Sh), normals);
    for (std::size_t i = 0; i < normals.size(); ++i)
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(zh3[i][c], full[i][c], 1e-12) << i;  // rounding only
    // Band-2 energy off the zonal harmonic is dropped: a tesseral L2-2 alone along +Z axis fits to 0.
    SHCoefficients off = radiance(2);
    off.rgb[0] = {1, 1, 1};
    off.rgb[shIndex(1, 0)] = {0.5, 0.5, 0.5};  // axis +Z
    off.rgb[shIndex(2, -2)] = {0.3, 0.3, 0.3};
    const BasisLighting ob = toBasis(off, LightingBasis::Zh3);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(ob.zonal[c], 0, 1e-15);
}

TEST(Basis, GeomericsKeepsTheMeanAndIsExactAtADeltaLight) {
    const Vec3 d = normalized({-0.2, 0.6, 0.7});
    const SHCoefficients sh = delta(d, 1);
    const BasisLighting b = toBasis(sh, LightingBasis::L1Geomerics);
    // A delta of power 1: E(d) = 1, the mean E0 = 1/4; r = 1, so E = 4 E0 q³.
    const std::vector<RGB> at = basisIrradiance(b, {d, scale(d, -1)});
    EXPECT_NEAR(at[0][0], 1.0, 1e-12);
    EXPECT_NEAR(at[1][0], 0.0, 1e-12);
    // A blend of a delta and a constant: the mean over the sphere is E0, and E ≥ 0.
    SHCoefficients mixed = sh;
    for (int c = 0; c < 3; ++c) mixed.rgb[0][c] += 0.5;
    const std::vector<Vec3> normals = fibonacciSphere(200000);
    const std::vector<RGB> e = basisIrradiance(toBasis(mixed, LightingBasis::L1Geomerics), normals);
    double mean = 0, lowest = INFINITY;
    for (const RGB& v : e) mean += v[1] / e.size(), lowest = std::min(lowest, v[1]);
    const double e0 = kPi * 0.5 / std::sqrt(kPi) * mixed.rgb[0][1];
    EXPECT_NEAR(mean, e0, 1e-4 * e0);  // 1e-4: the Fibonacci sphere's quadrature of a smooth function at 2e5 points
    EXPECT_GE(lowest, 0);
}

TEST(Basis, HallucinatedZonalIsThePapersCurve) {
    const Vec3 d{0, 1, 0};
    const SHCoefficients sh = delta(d, 1);
    const BasisLighting b = toBasis(sh, LightingBasis::Zh3Hallucinated);
    const double t = std::sqrt(3.0);  // |L1| / L00 of a delta: 0.488603 / 0.282095
    EXPECT_NEAR(b.zonal[0], sh.rgb[0][0] * (0.08 * t + 0.6 * t * t), 1e-12);
    // No L1, no axis: nothing hallucinated.
    SHCoefficients flat = radiance(1);
    flat.rgb[0] = {1, 1, 1};
    EXPECT_EQ(toBasis(flat, LightingBasis::Zh3Hallucinated).zonal, (RGB{0, 0, 0}));
}

TEST(Basis, SizesNamesAndRefusals) {
    EXPECT_EQ(basisFloats(LightingBasis::Sh, 2), 27);
    EXPECT_EQ(basisFloats(LightingBasis::L1Geomerics, 1), 12);
    EXPECT_EQ(basisFloats(LightingBasis::Zh3, 1), 15);
    EXPECT_EQ(basisFloats(LightingBasis::Zh3Hallucinated, 1), 12);
    for (LightingBasis b : {LightingBasis::Sh, LightingBasis::L1Geomerics, LightingBasis::Zh3, LightingBasis::Zh3Hallucinated})
        EXPECT_EQ(basisFromName(basisName(b)), b);
    EXPECT_THROW(basisFromName("zh4"), Error);
    EXPECT_THROW(toBasis(radiance(1), LightingBasis::Zh3), Error);  // needs band 2
    EXPECT_THROW(toBasis(radiance(0), LightingBasis::L1Geomerics), Error);
}
