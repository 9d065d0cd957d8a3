#include "shbake/lighting/matrix.h"

#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "shbake/core/sh.h"

using namespace shbake;

namespace {
SHCoefficients fromTable(const double (*rgb)[3], int lmax) {
    SHCoefficients sh;
    sh.lmax = lmax;
    for (int i = 0; i < shCount(lmax); ++i) sh.rgb.push_back({rgb[i][0], rgb[i][1], rgb[i][2]});
    return sh;
}
// Ramamoorthi & Hanrahan 2001, Grace Cathedral (REFERENCE-VALUES.md).
const double kGrace[9][3] = {{.78908, .43710, .54161},   {.39499, .34989, .60488},   {-.33974, -.18236, -.26940},
                             {-.29213, -.05562, .00944}, {-.11141, -.05090, -.12231}, {-.26240, -.22401, -.47479},
                             {-.15570, -.09471, -.14733}, {.56014, .21444, .13915},   {.21205, -.05432, -.30374}};
}  // namespace

TEST(Matrix, EqualsSHIrradianceOnRandomNormals) {
    std::mt19937_64 rng(3);
    std::normal_distribution<double> g;
    double c[9][3];
    for (auto& row : c)
        for (double& v : row) v = g(rng);
    const SHCoefficients sh = fromTable(c, 2);
    const IrradianceMatrices m = irradianceMatrices(sh);
    for (int t = 0; t < 1000; ++t) {
        double n[3] = {g(rng), g(rng), g(rng)};
        const double len = std::hypot(n[0], n[1], n[2]);
        for (double& v : n) v /= len;
        const RGB e = irradianceAt(sh, n[0], n[1], n[2]);
        // Two exact forms of the same quadratic; round-off of ~20 terms of O(1).
        for (int ch = 0; ch < 3; ++ch) ASSERT_NEAR(evalMatrix(m.rgb[ch], n[0], n[1], n[2]), e[ch], 1e-12);
    }
}

TEST(Matrix, WhiteFurnaceIsDiagPi) {
    SHCoefficients sh;
    sh.lmax = 2;
    sh.rgb.assign(9, {0, 0, 0});
    sh.rgb[0] = {2 * std::sqrt(std::numbers::pi), 2 * std::sqrt(std::numbers::pi), 2 * std::sqrt(std::numbers::pi)};
    const IrradianceMatrices m = irradianceMatrices(sh);
    for (int ch = 0; ch < 3; ++ch)
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) EXPECT_NEAR(m.rgb[ch][i][j], i == 3 && j == 3 ? std::numbers::pi : 0.0, 1e-15);
}

TEST(Matrix, GraceCathedralMatchesPaper) {
    const IrradianceMatrices m = irradianceMatrices(fromTable(kGrace, 2));
    const double red[4][4] = {{.09098, -.04780, .24032, -.14947},
                              {-.04780, -.09098, -.11258, .20210},
                              {.24032, -.11258, -.11570, -.17383},
                              {-.14947, .20210, -.17383, .73787}};
    // The paper prints 5 decimals: half a unit in the last place, plus the
    // rounding of c1..c5 to 6 digits in its own computation.
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) EXPECT_NEAR(m.rgb[0][i][j], red[i][j], 1e-5) << i << "," << j;
    const double axes[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    const double e[6][3] = {{.52991, .33061, .39583}, {1.12780, .44444, .37651}, {1.05110, .79219, 1.26579},
                            {.24269, .07608, .02781}, {.27450, .15383, .13132}, {.96983, .52706, .68268}};
    for (int a = 0; a < 6; ++a)
        for (int ch = 0; ch < 3; ++ch)
            EXPECT_NEAR(evalMatrix(m.rgb[ch], axes[a][0], axes[a][1], axes[a][2]), e[a][ch], 2e-5) << a << " " << ch;
}

TEST(Matrix, LowLmaxCountsMissingBandsAsZero) {
    SHCoefficients sh;
    sh.lmax = 0;
    sh.rgb = {{1, 2, 3}};
    const IrradianceMatrices m = irradianceMatrices(sh);
    EXPECT_NEAR(m.rgb[1][3][3], 0.886226925452758 * 2, 1e-14);
    EXPECT_EQ(m.rgb[1][0][0], 0.0);
}

TEST(Matrix, RefusesIrradianceCoefficients) {
    SHCoefficients sh;
    sh.lmax = 2;
    sh.quantity = Quantity::Irradiance;
    sh.rgb.assign(9, {0, 0, 0});
    EXPECT_THROW(irradianceMatrices(sh), std::exception);
}
