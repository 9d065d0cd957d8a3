#include "shbake/probe/layout.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "shbake/core/error.h"
#include "shbake/lighting/projection.h"
#include "shbake/core/sh.h"
#include "test_util.h"
#include "fixtures.h"

using namespace shbake;

namespace {

double totalSolidAngle(Layout layout, int w, int h) {
    double sum = 0;
    for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) sum += texelGeometry(layout, c, r, w, h).solidAngle;
    return sum;
}

// A smooth environment with a soft lobe, so every band up to 4 is populated.
void environment(double x, double y, double z, float* rgb) {
    const double lobe = std::exp(6 * (0.48 * x + 0.6 * y + 0.64 * z - 1));
    rgb[0] = float(1 + 0.5 * x + 0.3 * y * y - 0.2 * x * z + 4 * lobe);
    rgb[1] = float(0.5 + 0.25 * z + 2 * lobe);
    rgb[2] = float(0.7 - 0.3 * y + lobe);
}

void writeImage(const std::string& path, int w, int h, const std::vector<float>& px) {
    shbake::fixtures::writeFloatImage(path, w, h, 3, px.data(), "");
}

// Renders the environment into `layout` at the texel directions of layout.h.
std::string render(const std::string& dir, Layout layout, int w, int h) {
    std::vector<float> px(std::size_t(w) * h * 3, 0.0f);
    for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) {
            const Texel t = texelGeometry(layout, c, r, w, h);
            if (t.solidAngle > 0) environment(t.direction[0], t.direction[1], t.direction[2], &px[(std::size_t(r) * w + c) * 3]);
        }
    const std::string path = dir + "/" + layoutName(layout) + "-" + std::to_string(w) + ".exr";
    writeImage(path, w, h, px);
    return path;
}

SHCoefficients project(const std::string& path, Layout layout, int lmax = 4) {
    ProbeOptions options;
    options.layout = layout;
    ProbeReader probe(path, options);
    return projectProbe(probe, {lmax, {}});
}

double maxDifference(const SHCoefficients& a, const SHCoefficients& b) {
    double worst = 0;
    for (std::size_t i = 0; i < a.rgb.size(); ++i)
        for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(a.rgb[i][c] - b.rgb[i][c]));
    return worst;
}

}  // namespace

TEST(Layout, CubeFaceCentresLookWhereOpenGLSays) {
    const Vec3 expected[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (int f = 0; f < 6; ++f) EXPECT_EQ(cubeFaceDirection(f, 0, 0), expected[f]) << f;
    // OpenGL table: +X face, s right → −Z, t down → −Y; +Y face, t down → +Z.
    EXPECT_EQ(cubeFaceDirection(0, 1, 0), (Vec3{1, 0, -1}));
    EXPECT_EQ(cubeFaceDirection(0, 0, 1), (Vec3{1, -1, 0}));
    EXPECT_EQ(cubeFaceDirection(2, 0, 1), (Vec3{0, 1, 1}));
    EXPECT_EQ(cubeFaceDirection(4, 1, 0), (Vec3{1, 0, 1}));
    EXPECT_EQ(cubeFaceDirection(5, 1, 0), (Vec3{-1, 0, -1}));
    // In a horizontal cross the centre of the second row's second face is +Z,
    // and of the top face +Y.
    const int n = 8;
    auto centre = [&](Layout l, int fc, int fr, int w, int h) {
        const Texel a = texelGeometry(l, fc * n + n / 2 - 1, fr * n + n / 2 - 1, w, h);
        const Texel b = texelGeometry(l, fc * n + n / 2, fr * n + n / 2, w, h);
        Vec3 d{};
        for (int i = 0; i < 3; ++i) d[i] = std::round((a.direction[i] + b.direction[i]) * 10) / 10;
        return d;
    };
    EXPECT_EQ(centre(Layout::CrossHorizontal, 1, 1, 4 * n, 3 * n), (Vec3{0, 0, 2}));
    EXPECT_EQ(centre(Layout::CrossHorizontal, 1, 0, 4 * n, 3 * n), (Vec3{0, 2, 0}));
    EXPECT_EQ(centre(Layout::CrossHorizontal, 3, 1, 4 * n, 3 * n), (Vec3{0, 0, -2}));
    EXPECT_EQ(centre(Layout::CrossVertical, 1, 3, 3 * n, 4 * n), (Vec3{0, 0, -2}));
    EXPECT_EQ(texelGeometry(Layout::CrossHorizontal, 0, 0, 4 * n, 3 * n).solidAngle, 0.0);  // padding
}

TEST(Layout, DiscCentresAndRims) {
    EXPECT_EQ(angularDirection(0, 0), (Vec3{0, 0, -1}));  // Debevec: centre looks forward, −Z
    const Vec3 up = angularDirection(0, 0.5);               // half way out along +v: 90° from −Z, toward +Y
    EXPECT_NEAR(up[1], 1.0, 1e-15);
    EXPECT_NEAR(angularDirection(0.999999, 0)[2], 1.0, 1e-10);  // the rim is +Z
    EXPECT_EQ(mirrorBallDirection(0, 0), (Vec3{0, 0, 1}));       // reflects the camera's direction
    const Vec3 side = mirrorBallDirection(std::sqrt(0.5), 0);   // normal at 45° reflects to +X
    EXPECT_NEAR(side[0], 1.0, 1e-15);
    EXPECT_NEAR(side[2], 0.0, 1e-15);
}

TEST(Layout, SolidAnglesSumTo4Pi) {
    const double fourPi = 4 * std::numbers::pi;
    // Exact per-texel formulas: round-off only.
    EXPECT_NEAR(totalSolidAngle(Layout::LatLong, 64, 32), fourPi, 1e-12);
    EXPECT_NEAR(totalSolidAngle(Layout::CrossHorizontal, 64, 48), fourPi, 1e-12);
    EXPECT_NEAR(totalSolidAngle(Layout::CrossVertical, 48, 64), fourPi, 1e-12);
    EXPECT_NEAR(totalSolidAngle(Layout::StripHorizontal, 96, 16), fourPi, 1e-12);
    EXPECT_NEAR(totalSolidAngle(Layout::StripVertical, 16, 96), fourPi, 1e-12);
    // Disc layouts: a 4×4 sub-grid per pixel approximates the rim's cut;
    // the error falls with resolution.
    for (Layout l : {Layout::Angular, Layout::MirrorBall}) {
        const double coarse = std::abs(totalSolidAngle(l, 64, 64) - fourPi), fine = std::abs(totalSolidAngle(l, 256, 256) - fourPi);
        EXPECT_LT(fine, 2e-3) << layoutName(l);
        EXPECT_LT(fine, coarse) << layoutName(l);
    }
}

TEST(Layout, DetectionAndErrors) {
    EXPECT_EQ(detectLayout(1024, 512, "p"), Layout::LatLong);
    EXPECT_EQ(detectLayout(1024, 768, "p"), Layout::CrossHorizontal);
    EXPECT_EQ(detectLayout(768, 1024, "p"), Layout::CrossVertical);
    EXPECT_EQ(detectLayout(768, 128, "p"), Layout::StripHorizontal);
    EXPECT_EQ(detectLayout(128, 768, "p"), Layout::StripVertical);
    for (auto [w, h] : {std::pair{512, 512}, std::pair{300, 100}}) {
        try {
            detectLayout(w, h, "probe.exr");
            ADD_FAILURE() << w << "x" << h;
        } catch (const Error& e) {
            const std::string m = e.what();
            EXPECT_NE(m.find("probe.exr"), std::string::npos);
            EXPECT_NE(m.find(w == h ? "--layout" : "latlong (2:1)"), std::string::npos) << m;
        }
    }
    EXPECT_THROW(checkLayout(Layout::StripHorizontal, 700, 100, "p"), Error);  // --layout that does not fit
    EXPECT_THROW(checkLayout(Layout::Angular, 512, 256, "p"), Error);
    EXPECT_THROW(layoutFromName("sphere"), Error);
    EXPECT_EQ(layoutFromName("mirrorball"), Layout::MirrorBall);
}

TEST(Layout, EveryLayoutProjectsToTheSameCoefficients) {
    const std::string dir = test::tempDir("layouts");
    const SHCoefficients ref = project(render(dir, Layout::LatLong, 1024, 512), Layout::LatLong);
    // Cube layouts at 128-texel faces (~the lat-long's 0.35° rows): both are
    // midpoint rules erring by O(texel²), ~1.6e-4 here on coefficients of ~3.
    for (auto [layout, w, h] : {std::tuple{Layout::CrossHorizontal, 512, 384}, {Layout::CrossVertical, 384, 512},
                                {Layout::StripHorizontal, 768, 128}, {Layout::StripVertical, 128, 768}}) {
        const double e = maxDifference(project(render(dir, layout, w, h), layout), ref);
        EXPECT_LT(e, 5e-4) << layoutName(layout);
        std::printf("%s: max coefficient error %.2e\n", layoutName(layout), e);
    }
    // Disc layouts at 512²: the rim compresses the back hemisphere into a few
    // pixels (mirror ball) or stretches it (angular), so the error is larger
    // and must fall when the resolution doubles.
    for (Layout layout : {Layout::Angular, Layout::MirrorBall}) {
        const double coarse = maxDifference(project(render(dir, layout, 256, 256), layout), ref);
        const double fine = maxDifference(project(render(dir, layout, 512, 512), layout), ref);
        EXPECT_LT(fine, 2e-3) << layoutName(layout);  // measured 6e-5 (angular), 7e-4 (mirror ball)
        EXPECT_LT(fine, 0.7 * coarse) << layoutName(layout);
        std::printf("%s: max coefficient error %.2e at 256², %.2e at 512²\n", layoutName(layout), coarse, fine);
    }
}

TEST(Layout, SixFaceFilesEqualTheVerticalStrip) {
    const std::string dir = test::tempDir("faces");
    const int n = 64;
    const std::string strip = render(dir, Layout::StripVertical, n, 6 * n);
    std::vector<float> px(std::size_t(n) * n * 3);
    const char* names[6] = {"px", "nx", "py", "ny", "pz", "nz"};
    for (int f = 0; f < 6; ++f) {
        for (int r = 0; r < n; ++r)
            for (int c = 0; c < n; ++c) {
                const Texel t = texelGeometry(Layout::StripVertical, c, f * n + r, n, 6 * n);
                environment(t.direction[0], t.direction[1], t.direction[2], &px[(std::size_t(r) * n + c) * 3]);
            }
        writeImage(dir + "/sky_" + names[f] + ".exr", n, n, px);
    }
    ProbeOptions options;
    options.faces = facePaths(dir + "/sky_{face}.exr");
    ProbeReader faces(dir + "/sky_{face}.exr", options);
    EXPECT_EQ(faces.header().layout, Layout::Faces);
    const SHCoefficients a = projectProbe(faces, {4, {}}), b = project(strip, Layout::StripVertical);
    EXPECT_EQ(a.rgb, b.rgb);  // the same texels in the same order
    EXPECT_THROW(facePaths("a.exr,b.exr"), Error);
}
