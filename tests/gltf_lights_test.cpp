// The lights of a glTF output (gltf_lights.h): Babylon's RGBD encoding
// against its decoding, the node rotation of a KHR_lights_punctual light,
// and EXT_lights_image_based's numbers (coefficient signs and scale, the
// mip chain's α, the mirrored face directions).
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "shbake/core/error.h"
#include "shbake/lighting/prefilter.h"
#include "shbake/mesh/gltf_lights.h"
#include "shbake/probe/layout.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;

// Babylon's fromRGBD: toLinearSpace(rgb) / d, toLinearSpace = pow(2.2).
std::array<double, 3> decodeRgbd(const std::array<unsigned char, 4>& c) {
    const double d = c[3] / 255.0;
    return {std::pow(c[0] / 255.0, 2.2) / d, std::pow(c[1] / 255.0, 2.2) / d, std::pow(c[2] / 255.0, 2.2) / d};
}

TEST(GltfLights, RgbdRoundTrip) {
    double worst = 0;
    for (double m : {0.001, 0.02, 0.3, 0.99, 1.0, 3.7, 42.0, 254.0}) {
        const auto c = encodeRgbd(float(m), float(0.5 * m), float(0.1 * m));
        const double e = std::abs(decodeRgbd(c)[0] - m) / m;
        // Half an 8-bit step of v = (m D)^(1/2.2) is a relative 2.2 · 0.5/(255 v)
        // of m: v >= 252/255 for m >= 1 (D = floor(255/m)/255), so 0.44%;
        // below 1, D = 1 and v = m^(1/2.2) (plain 8-bit gamma), plus float32 input.
        const double bound = 1.1 / (255 * std::min(1.0, std::pow(m, 1 / 2.2)) * (m >= 1 ? 252.0 / 255 : 1)) + 1e-6;
        EXPECT_LE(e, bound) << m;
        if (m >= 1) worst = std::max(worst, e);
    }
    std::printf("RGBD: largest relative error of the largest channel >= 1: %.3g\n", worst);
    EXPECT_EQ(encodeRgbd(1000, 0, 0)[0], 255);  // beyond 255: clipped
    EXPECT_EQ(encodeRgbd(0, 0, 0)[3], 255);     // black: D = 1
}

TEST(GltfLights, RotationTurnsZToTheLight) {
    for (const Vec3 to : {Vec3{0, 0, 1}, Vec3{0, 0, -1}, Vec3{1, 0, 0}, normalized(Vec3{0.2, 0.9, -0.3})}) {
        const auto q = rotationFromZ(to);
        // v' = v + 2w (u × v) + 2 u × (u × v) for v = +Z, u = (x, y, z).
        const Vec3 u{q[0], q[1], q[2]}, v{0, 0, 1};
        const Vec3 uv = cross(u, v), uuv = cross(u, uv);
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(v[k] + 2 * q[3] * uv[k] + 2 * uuv[k], to[k], 1e-12);
        EXPECT_NEAR(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1, 1e-12);
    }
}

TEST(GltfLights, ImageBasedLightNumbers) {
    ProbeTexels t;
    const int W = 64, H = 32;
    for (int r = 0; r < H; ++r)
        for (int c = 0; c < W; ++c) {
            const Texel tx = texelGeometry(Layout::LatLong, c, r, W, H);
            t.x.push_back(tx.vector[0]), t.y.push_back(tx.vector[1]), t.z.push_back(tx.vector[2]);
            const double x = std::max(0.0, tx.direction[0]);  // bright toward +X
            t.r.push_back(0.1 + x), t.g.push_back(0.1), t.b.push_back(0.1);
        }
    SHCoefficients sh;
    sh.lmax = 2;
    sh.rgb.assign(9, RGB{1, 2, 3});
    const ImageBasedLight ibl = imageBasedLight(sh, t, 16);
    const double Ahat[9] = {kPi, 2 * kPi / 3, 2 * kPi / 3, 2 * kPi / 3, kPi / 4, kPi / 4, kPi / 4, kPi / 4, kPi / 4};
    const double sign[9] = {1, -1, 1, 1, -1, -1, 1, 1, 1};  // Condon–Shortley (1, 3, 5, 7) times the x mirror (3, 4, 7)
    for (int i = 0; i < 9; ++i)
        for (int c = 0; c < 3; ++c) EXPECT_DOUBLE_EQ(ibl.irradianceCoefficients[i][c], sign[i] * Ahat[i] * (c + 1)) << i;
    ASSERT_EQ(ibl.faces.size(), 2u);  // 16, 8
    EXPECT_DOUBLE_EQ(ibl.alpha[0], 1.0 / 16);
    EXPECT_DOUBLE_EQ(ibl.alpha[1], 1.0);
    EXPECT_EQ(ibl.faces[1][0].size(), 8u * 8 * 3);
    // Babylon's +X face holds the glTF frame's −X: darker than its −X face.
    const double centrePlusX = ibl.faces[1][0][(4 * 8 + 4) * 3], centreMinusX = ibl.faces[1][1][(4 * 8 + 4) * 3];
    EXPECT_LT(centrePlusX, centreMinusX);
    // +X's centre texel (s, t) = (1/8, 1/8) looks toward (1, −t, −s); mirrored, (−1, −t, −s).
    const std::vector<RGB> want = prefilterGgx(t, 1.0, {{-1, -0.125, -0.125}});
    EXPECT_EQ(centrePlusX, float(want[0][0]));
    EXPECT_THROW(imageBasedLight(sh, t, 24), Error);
    EXPECT_THROW(imageBasedLight(sh, t, 4), Error);
}

}  // namespace
