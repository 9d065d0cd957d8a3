// The directional lights in every pipeline (render_lights.h): a
// ground plane with a box on it, lit by a light and a constant SH, seen from
// above, against a CPU reference (a ray from each ground point toward the
// light against the box): lit pixels gain the light's clamped cosine,
// shadowed ones lose exactly that term, and the shadow follows the light as
// it turns.
#include <cmath>
#include <numbers>
#include <optional>

#include <gtest/gtest.h>

#include "shbake/core/error.h"
#include "shbake/render/render.h"
#include "shbake/core/rotation.h"
#include "shbake/core/sh.h"

namespace shbake {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kSize = 128;
constexpr double kHalf = 1.2;                 // orthographic half extent of the view
const Float3 kBoxMin{-0.25f, 0, -0.3f}, kBoxMax{0.25f, 0.5f, 0.2f};
constexpr float kAlbedo = 0.8f;

void quad(ScenePrimitive& p, const Float3& o, const Float3& a, const Float3& b, const Float3& n) {
    const auto base = std::uint32_t(p.positions.size());
    for (const auto& [s, t] : {std::pair{0, 0}, {1, 0}, {1, 1}, {0, 1}}) {
        p.positions.push_back({o[0] + s * a[0] + t * b[0], o[1] + s * a[1] + t * b[1], o[2] + s * a[2] + t * b[2]});
        p.normals.push_back(n);
    }
    p.triangles.insert(p.triangles.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

RenderScene groundAndBox() {
    ScenePrimitive p;
    p.node = p.mesh = p.primitive = 0;
    p.baseColorFactor = {kAlbedo, kAlbedo, kAlbedo, 1};
    quad(p, {-1, 0, -1}, {0, 0, 2}, {2, 0, 0}, {0, 1, 0});
    const Float3 lo = kBoxMin, hi = kBoxMax;
    const float dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    quad(p, {lo[0], hi[1], lo[2]}, {0, 0, dz}, {dx, 0, 0}, {0, 1, 0});   // top
    quad(p, {hi[0], lo[1], lo[2]}, {0, dy, 0}, {0, 0, dz}, {1, 0, 0});   // +X
    quad(p, {lo[0], lo[1], lo[2]}, {0, 0, dz}, {0, dy, 0}, {-1, 0, 0});  // −X
    quad(p, {lo[0], lo[1], hi[2]}, {dx, 0, 0}, {0, dy, 0}, {0, 0, 1});   // +Z
    quad(p, {lo[0], lo[1], lo[2]}, {0, dy, 0}, {dx, 0, 0}, {0, 0, -1});  // −Z
    RenderScene rs;
    rs.scene.path = "ground-and-box";
    rs.scene.primitives.push_back(p);
    rs.scene.boundsMin = {-1, 0, -1};
    rs.scene.boundsMax = {1, 0.5f, 1};
    return rs;
}

// Looking down −Y from above, image top toward −Z: pixel (x, y) sees the
// world column at (ndcX kHalf, ·, −ndcY kHalf).
Camera topDown() {
    Camera c;
    c.orthographic = true;
    c.xmag = c.ymag = kHalf;
    c.znear = 0.1, c.zfar = 10;
    c.view = {{{1, 0, 0, 0}, {0, 0, -1, 0}, {0, 1, 0, -5}, {0, 0, 0, 1}}};
    return c;
}

// Does the segment from p toward unit d (to infinity) meet the box? (slabs)
bool blocked(const Vec3& p, const Vec3& d) {
    double t0 = 1e-9, t1 = INFINITY;
    for (int i = 0; i < 3; ++i) {
        if (d[i] == 0) {
            if (p[i] < kBoxMin[i] || p[i] > kBoxMax[i]) return false;
            continue;
        }
        double a = (kBoxMin[i] - p[i]) / d[i], b = (kBoxMax[i] - p[i]) / d[i];
        if (a > b) std::swap(a, b);
        t0 = std::max(t0, a), t1 = std::min(t1, b);
    }
    return t0 <= t1;
}

struct Counts {
    int lit = 0, shadowed = 0;
};

// Compares every ground pixel clear of an edge (of the box seen from above,
// or of the shadow: 3 pixels, about 20 shadow-map texels, away) with the CPU
// reference for light direction d.
Counts expectGround(const Image& img, const Vec3& d, const RGB& lightE, double shE) {
    Counts n;
    const double pixel = 2 * kHalf / kSize, margin = 3 * pixel;
    for (int y = 0; y < kSize; ++y)
        for (int x = 0; x < kSize; ++x) {
            const double wx = ((x + 0.5) / kSize * 2 - 1) * kHalf, wz = -(1 - (y + 0.5) / kSize * 2) * kHalf;
            if (std::abs(wx) > 1 - margin || std::abs(wz) > 1 - margin) continue;  // off the ground
            if (wx > kBoxMin[0] - margin && wx < kBoxMax[0] + margin && wz > kBoxMin[2] - margin && wz < kBoxMax[2] + margin)
                continue;  // the box and its silhouette
            const bool shade = blocked({wx, 0, wz}, d);
            bool edge = false;
            for (const auto& [ox, oz] : {std::pair{margin, 0.0}, {-margin, 0.0}, {0.0, margin}, {0.0, -margin}})
                edge |= blocked({wx + ox, 0, wz + oz}, d) != shade;
            if (edge) continue;
            const float* px = &img.rgba[(std::size_t(y) * kSize + x) * 4];
            for (int c = 0; c < 3; ++c) {
                const double want = kAlbedo / kPi * (shE + (shade ? 0.0 : lightE[c] * std::max(0.0, d[1])));
                // 1e-5: float32 shading of values of order 1 (the lit/shadowed difference is ~0.2).
                if (!(std::abs(px[c] - want) <= 1e-5)) {
                    ADD_FAILURE() << "pixel " << x << "," << y << " channel " << c << (shade ? " shadowed" : " lit") << ": " << px[c]
                                  << " against " << want;
                    return n;  // one failure says it; the counts then fail too
                }
            }
            ++(shade ? n.shadowed : n.lit);
        }
    return n;
}

TEST(RenderLights, ShadowedGroundLosesExactlyTheLightsTermAndTheShadowTurnsWithIt) {
    const RenderScene rs = groundAndBox();
    Renderer r(rs, RenderSettings{kSize, kSize});
    SHCoefficients sh;
    sh.lmax = 0;
    sh.rgb = {RGB{1, 1, 1}};
    DirectionalLight light;
    light.direction = normalized({0.6, 1.0, 0.3});
    light.irradiance = {3, 2, 1};
    sh.lights.push_back(light);
    r.setLighting(sh);
    const double shE = kPi * 0.5 / std::sqrt(kPi);  // E = Â_0 Y00 L00 for L00 = 1
    const Image still = r.render(topDown(), identityMat3());
    const Counts a = expectGround(still, light.direction, light.irradiance, shE);
    // Enough of both (the shadow's interior is ~280 of the 128² pixels), so that a renderer
    // without shadows (every pixel lit) fails.
    EXPECT_GT(a.shadowed, 150);
    EXPECT_GT(a.lit, 3000);
    // The light turned by 120° about +Y: its shadow is elsewhere, and still exact.
    const Mat3 turn = Rotation{120, 0, 0}.matrix();
    const Image turned = r.render(topDown(), turn);
    const Counts b = expectGround(turned, multiply(turn, light.direction), light.irradiance, shE);
    EXPECT_GT(b.shadowed, 150);
    // Negative control: the turned image against the unturned light's reference fails somewhere.
    int moved = 0;
    for (std::size_t i = 0; i < still.rgba.size(); i += 4) moved += std::abs(still.rgba[i] - turned.rgba[i]) > 0.1;
    EXPECT_GT(moved, 300);
}

// The visibility pipelines (GL and CPU resolve), with matrix shading and
// with PRT (a constant transfer whose SH term equals the matrices'), against
// the same reference and tolerance; the shadow maps, rendered again only when
// the light turns, follow it there and back.
TEST(RenderLights, VisibilityPipelinesShadeTheLightsAsTheReference) {
    DirectionalLight light;
    light.direction = normalized({-0.5, 1.0, 0.4});
    light.irradiance = {1, 2, 3};
    const double shE = kPi * 0.5 / std::sqrt(kPi);  // E = Â_0 Y00 L00 for L00 = 1, as above
    const Mat3 turn = Rotation{-100, 0, 0}.matrix();
    for (const Shading shading : {Shading::Matrix, Shading::Prt}) {
        RenderScene rs = groundAndBox();
        if (shading == Shading::Prt) {  // T_0 = E / (π L00): the PRT sum Σ L_i T_i gives E / π, as the matrices do
            PrimitiveTransfer t;
            t.lmax = 0, t.channels = 1;
            t.coeffs.assign(rs.scene.primitives[0].positions.size(), float(shE / kPi));
            rs.transfer.push_back(t);
        }
        RenderSettings settings{kSize, kSize};
        settings.shading = shading;
        Renderer r(rs, settings);
        SHCoefficients sh;
        sh.lmax = 0;
        sh.rgb = {RGB{1, 1, 1}};
        sh.lights.push_back(light);
        r.setLighting(sh);
        for (const Pipeline pipeline : {Pipeline::Visibility, Pipeline::VisibilityGl}) {
            SCOPED_TRACE(std::string(shading == Shading::Prt ? "prt " : "matrix ") +
                         (pipeline == Pipeline::Visibility ? "visibility" : "visibility-gl"));
            const Image still = r.render(topDown(), identityMat3(), pipeline);
            const Counts a = expectGround(still, light.direction, light.irradiance, shE);
            EXPECT_GT(a.shadowed, 150);  // as above: a pipeline without shadows fails here
            EXPECT_GT(a.lit, 3000);
            const Image turned = r.render(topDown(), turn, pipeline);
            const Counts b = expectGround(turned, multiply(turn, light.direction), light.irradiance, shE);
            EXPECT_GT(b.shadowed, 150);
            // Back to the first direction: its maps again, the first image exactly.
            const Image again = r.render(topDown(), identityMat3(), pipeline);
            EXPECT_EQ(again.rgba, still.rgba);
        }
    }
    // Negative control: without the light the same reference fails on the lit ground (by ~0.2 there).
    Renderer r(groundAndBox(), RenderSettings{kSize, kSize});
    SHCoefficients sh;
    sh.lmax = 0;
    sh.rgb = {RGB{1, 1, 1}};
    r.setLighting(sh);
    const Image dark = r.render(topDown(), identityMat3(), Pipeline::Visibility);
    const float* px = &dark.rgba[(std::size_t(kSize / 8) * kSize + kSize / 8) * 4];  // ground, clear of the box and its shadow
    const double want = kAlbedo / kPi * (shE + light.irradiance[0] * light.direction[1]);
    EXPECT_GT(std::abs(px[0] - want), 0.1);
}

}  // namespace
}  // namespace shbake
