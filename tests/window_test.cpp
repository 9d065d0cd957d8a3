#include "shbake/lighting/window.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "shbake/core/error.h"
#include "shbake/lighting/projection.h"
#include "shbake/core/sh.h"
#include "test_util.h"

using namespace shbake;

namespace {

// A 1°-radius source `ratio` times brighter than a uniform background of 1.
SHCoefficients smallSun(int lmax, float ratio) {
    const std::string dir = test::tempDir("window-sun");
    const double cosRadius = std::cos(1.0 * std::numbers::pi / 180);
    const std::string path = test::writeLatLongExr(dir + "/sun.exr", 2048, 1024, [&](double x, double y, double z, float* rgb) {
        const bool sun = 0.48 * x + 0.8 * y + 0.36 * z > cosRadius;
        rgb[0] = rgb[1] = rgb[2] = sun ? ratio : 1.0f;
    });
    ProbeReader probe(path, {});
    return projectProbe(probe, {lmax, {}});
}

}  // namespace

TEST(Window, Weights) {
    const auto hann = windowWeights(parseWindow("hann"), 3), lanczos = windowWeights(parseWindow("lanczos"), 3);
    EXPECT_DOUBLE_EQ(hann[0], 1.0);
    EXPECT_NEAR(hann[2], 0.5, 1e-15);                     // ½(1 + cos(π/2))
    EXPECT_NEAR(lanczos[2], 2 / std::numbers::pi, 1e-15);  // sin(π/2)/(π/2)
    const auto sloan = windowWeights(parseWindow("sloan=0.5"), 2);
    EXPECT_DOUBLE_EQ(sloan[1], 1 / (1 + 0.5 * 4));
    EXPECT_DOUBLE_EQ(sloan[2], 1 / (1 + 0.5 * 36));
    for (const char* bad : {"sloan=", "sloan=-1", "sloan=x", "gauss"}) EXPECT_THROW(parseWindow(bad), Error) << bad;
}

// A delta of power P rings down to min_γ P/4π Σ_l (2l+1) Â_l P_l(cos γ):
// −0.040 P at lmax 2 (γ ≈ 122°), −0.031 P at 4, −0.014 P at 8, against the
// background's E = π. A 1° sun (9.6e-4 sr) at 10⁴:1 has P ≈ 9.6: no ringing
// below zero; at 10⁶:1 (a real sun's range) P ≈ 960: E goes negative.
TEST(Window, SunAt1e4StaysPositive) {
    const Windowed w = applyWindow(smallSun(4, 1e4f), parseWindow("auto"));
    EXPECT_GT(w.minE.value, 0);
    EXPECT_EQ(w.sh.window, "none");  // auto keeps the mildest window: none
}

TEST(Window, AutoRemovesRingingOfASmallSun) {
    for (int lmax : {2, 4, 8}) {
        const SHCoefficients sh = smallSun(lmax, 1e6f);
        const Windowed none = applyWindow(sh, parseWindow("none"));
        const Windowed automatic = applyWindow(sh, parseWindow("auto"));
        EXPECT_LT(none.minE.value, 0) << "lmax " << lmax;
        EXPECT_GE(automatic.minE.value, 0) << "lmax " << lmax;
        ASSERT_EQ(automatic.sh.window.rfind("sloan=", 0), 0u) << automatic.sh.window;
        // Mildest: a 10% smaller λ rings again (the search stops within 0.1%, then widens by 5% steps).
        const double lambda = std::stod(automatic.sh.window.substr(6));
        EXPECT_LT(applyWindow(sh, {WindowSpec::Kind::Sloan, lambda * 0.9}).minE.value, 0) << "lmax " << lmax;
        EXPECT_EQ(automatic.sh.rgb[0], sh.rgb[0]);  // the DC term is never windowed
        std::printf("lmax %d: min E unwindowed %.4g, auto %s min E %.4g\n", lmax, none.minE.value, automatic.sh.window.c_str(),
                    automatic.minE.value);
    }
}

TEST(Window, AutoLeavesNonNegativeLightingAlone) {
    SHCoefficients sh;
    sh.lmax = 2;
    sh.rgb.assign(9, {0, 0, 0});
    sh.rgb[0] = {1, 1, 1};
    sh.rgb[2] = {0.2, 0.2, 0.2};  // E = π Y00 + (2π/3) 0.2 Y10 > 0 everywhere
    const Windowed w = applyWindow(sh, parseWindow("auto"));
    EXPECT_EQ(w.sh.window, "none");
    EXPECT_EQ(w.sh.rgb, sh.rgb);
}

TEST(Window, NoWindowHelpsNegativeMeanRadiance) {
    SHCoefficients sh;
    sh.lmax = 2;
    sh.rgb.assign(9, {0, 0, 0});
    sh.rgb[0] = {-1, -1, -1};
    const Windowed w = applyWindow(sh, parseWindow("auto"));
    EXPECT_FALSE(w.nonNegative);
    EXPECT_LT(w.minE.value, 0);
}
