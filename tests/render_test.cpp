// Tests of the OpenGL renderer (render.h) on llvmpipe: shader values against
// a CPU evaluation at the surface point each pixel sees, the visibility
// pipeline against the forward one, lighting rotation, the background
// lookup, determinism, the glTF readers (transfer attributes, cameras) and
// the errors.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>


#include "shbake/core/error.h"
#include "shbake/mesh/gltf.h"
#include "shbake/probe/layout.h"
#include "shbake/probe/probe.h"
#include "shbake/lighting/matrix.h"
#include "shbake/render/render.h"
#include "render/render_glossy.h"
#include "shbake/transfer/brdf.h"
#include "shbake/transfer/glossy_transfer.h"
#include "shbake/core/sampling.h"
#include "shbake/core/rotation.h"
#include "shbake/mesh/scene.h"
#include "shbake/mesh/tangent_frame.h"
#include "shbake/core/sh.h"
#include "test_util.h"
#include "fixtures.h"

namespace shbake {
namespace {

constexpr double kPi = std::numbers::pi;
using V3 = std::array<double, 3>;

V3 sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 cross(const V3& a, const V3& b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }
double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 toV3(const Float3& f) { return {f[0], f[1], f[2]}; }

// A UV sphere of radius `r` about `c`, normals radial (exact on the sphere),
// without texture coordinates.
ScenePrimitive sphere(int rings, int segments, double r = 1, V3 c = {0, 0, 0}) {
    ScenePrimitive p = test::seamSphere(rings, segments, r, c);
    p.uv0.clear();
    p.node = 0, p.mesh = 0, p.primitive = 0;
    return p;
}

Scene sceneOf(std::vector<ScenePrimitive> prims) {
    Scene s;
    s.path = "test-scene";
    s.primitives = std::move(prims);
    bool first = true;
    for (const auto& p : s.primitives)
        for (const auto& v : p.positions)
            for (int c = 0; c < 3; ++c) {
                s.boundsMin[c] = first ? v[c] : std::min(s.boundsMin[c], v[c]);
                s.boundsMax[c] = first ? v[c] : std::max(s.boundsMax[c], v[c]);
                if (c == 2) first = false;
            }
    return s;
}

using test::testLighting;

// Unshadowed transfer (1/π) Â_l Y_i(n) of every vertex (SPEC §1).
PrimitiveTransfer unshadowed(const ScenePrimitive& p, int lmax) {
    PrimitiveTransfer t;
    t.lmax = lmax, t.channels = 1;
    const int n = shCount(lmax);
    std::vector<double> y(n);
    for (const Float3& nv : p.normals) {
        evalSH(lmax, nv[0], nv[1], nv[2], y);
        for (int l = 0; l <= lmax; ++l)
            for (int m = -l; m <= l; ++m) t.coeffs.push_back(float(cosineLobe(l) * y[shIndex(l, m)] / kPi));
    }
    return t;
}

// RGB transfer varying smoothly with position, all coefficients non-zero.
PrimitiveTransfer smoothRgb(const ScenePrimitive& p, int lmax) {
    PrimitiveTransfer t;
    t.lmax = lmax, t.channels = 3;
    const int n = shCount(lmax);
    for (const Float3& v : p.positions)
        for (int c = 0; c < 3; ++c)
            for (int i = 0; i < n; ++i)
                t.coeffs.push_back(float((i == 0 ? 0.3 : 0.08 / (1 + i)) * (1.2 + std::sin(1.3 * v[0] + 0.7 * c + i) * std::cos(0.9 * v[1] - i))));
    return t;
}

struct Hit {
    std::size_t prim = 0;
    std::uint32_t tri = 0;
    double b0 = 0, b1 = 0, b2 = 0;  // barycentrics of the hit point
    double cosView = 0;             // |cos| between the ray and the geometric normal
};

// The pixel centre's ray from the same matrices the renderer uses, then the
// nearest triangle (Möller–Trumbore, brute force): barycentrics of the exact
// surface point the pixel sees.
std::optional<Hit> castPixel(const Scene& scene, const Camera& cam, int w, int h, int px, int py) {
    // The ray through the pixel centre: camera-space direction
    // (ndc x / P00, ndc y / P11, −1) for a perspective projection P.
    const double ndcX = (px + 0.5) / w * 2 - 1, ndcY = 1 - (py + 0.5) / h * 2;  // py counts from the top row
    const Mat4 P = projectionMatrix(cam, double(w) / h);
    const V3 dirCam{ndcX / P[0][0], ndcY / P[1][1], -1};
    // view = [R t]: world = Rᵀ (cam − t).
    V3 eye{}, dir{};
    for (int i = 0; i < 3; ++i) {
        eye[i] = 0, dir[i] = 0;
        for (int k = 0; k < 3; ++k) {
            eye[i] -= cam.view[k][i] * cam.view[k][3];
            dir[i] += cam.view[k][i] * dirCam[k];
        }
    }
    std::optional<Hit> best;
    double bestT = 1e300;
    for (std::size_t k = 0; k < scene.primitives.size(); ++k) {
        const ScenePrimitive& p = scene.primitives[k];
        for (std::size_t t = 0; t < p.triangles.size() / 3; ++t) {
            const V3 a = toV3(p.positions[p.triangles[3 * t]]), b = toV3(p.positions[p.triangles[3 * t + 1]]),
                     c = toV3(p.positions[p.triangles[3 * t + 2]]);
            const V3 e1 = sub(b, a), e2 = sub(c, a), pv = cross(dir, e2);
            const double det = dot(e1, pv);
            if (std::abs(det) < 1e-300) continue;
            const V3 tv = sub(eye, a);
            const double u = dot(tv, pv) / det;
            if (u < 0 || u > 1) continue;
            const V3 qv = cross(tv, e1);
            const double v = dot(dir, qv) / det;
            if (v < 0 || u + v > 1) continue;
            const double tt = dot(e2, qv) / det;
            if (tt <= 0 || tt >= bestT) continue;
            bestT = tt;
            const V3 ng = cross(e1, e2);
            best = Hit{k, std::uint32_t(t), 1 - u - v, u, v,
                       std::abs(dot(ng, dir)) / std::sqrt(dot(ng, ng) * dot(dir, dir))};
        }
    }
    return best;
}

const float* pixel(const Image& img, int x, int y) { return &img.rgba[(std::size_t(y) * img.width + x) * 4]; }

// The 1e-3 relative tolerance of the shader tests (the issue's bar): the
// shaders run in float32, ~1e-6 relative for the interpolation, the
// normalisation and sums of up to 81 products; the pixel's surface point can
// differ from the CPU ray's by the rasteriser's fixed-point vertex snapping
// (1/256 pixel in llvmpipe), a change of ~1e-4 relative on these smooth
// meshes at worst. Measured: below 5e-7 (llvmpipe interpolates attributes
// from float plane equations at the exact pixel centre). A wrong basis sign,
// a missing 1/π, a transposed matrix or a wrong transfer stride are off by
// far more than 1e-3.
constexpr double kShaderTolerance = 1e-3;

constexpr int kW = 96, kH = 80;

// The largest relative error seen, in the XML report (--gtest_output=xml).
void recordWorst(double worst) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", worst);
    ::testing::Test::RecordProperty("worst_relative_error", buf);
}

TEST(Renderer, ContextIsLlvmpipeWithFourSamples) {
    Renderer r(RenderScene{sceneOf({}), {}, {}}, RenderSettings{16, 16});
    EXPECT_NE(r.rendererName().find("llvmpipe"), std::string::npos) << r.rendererName();
    EXPECT_NE(std::find(r.supportedSamples().begin(), r.supportedSamples().end(), 4), r.supportedSamples().end());
}

TEST(Renderer, MatrixShaderEqualsCpuIrradianceAtThePixelsSurfacePoint) {
    const Scene scene = sceneOf({sphere(24, 48)});
    RenderScene rs{scene, {}, {}};
    rs.scene.primitives[0].baseColorFactor = {0.8f, 0.6f, 0.4f, 1};
    Renderer r(rs, RenderSettings{kW, kH});
    const SHCoefficients sh = testLighting(2);
    r.setLighting(sh);
    const Camera cam = frameBounds(scene.boundsMin, scene.boundsMax, 30, 20, 40, 0, double(kW) / kH);
    const Image img = r.render(cam, identityMat3());
    const IrradianceMatrices m = irradianceMatrices(sh);
    int checked = 0;
    double worst = 0;
    for (int y = 4; y < kH; y += 6)
        for (int x = 3; x < kW; x += 5) {
            const auto hit = castPixel(scene, cam, kW, kH, x, y);
            if (!hit || hit->cosView < 0.3) continue;  // silhouettes: the pixel may see the background
            const ScenePrimitive& p = scene.primitives[hit->prim];
            V3 n{};
            for (int k = 0; k < 3; ++k) {
                const double b = k == 0 ? hit->b0 : k == 1 ? hit->b1 : hit->b2;
                const Float3& nv = p.normals[p.triangles[3 * hit->tri + k]];
                for (int c = 0; c < 3; ++c) n[c] += b * nv[c];
            }
            const double len = std::sqrt(dot(n, n));
            for (double& v : n) v /= len;
            const float* px = pixel(img, x, y);
            for (int c = 0; c < 3; ++c) {
                const double expected = rs.scene.primitives[0].baseColorFactor[c] * evalMatrix(m.rgb[c], n[0], n[1], n[2]) / kPi;
                EXPECT_NEAR(px[c], expected, kShaderTolerance * std::abs(expected)) << "pixel " << x << "," << y << " channel " << c;
                worst = std::max(worst, std::abs(px[c] - expected) / std::abs(expected));
            }
            EXPECT_EQ(px[3], 1.0f);
            ++checked;
        }
    EXPECT_GT(checked, 30);
    recordWorst(worst);
}

// B = ρ Σ L_i T_i with T interpolated at the hit point (linear in T).
void expectPrtMatchesCpu(const PrimitiveTransfer& transfer, int lightLmax, int samples) {
    Scene scene = sceneOf({sphere(20, 40)});
    scene.primitives[0].baseColorFactor = {0.9f, 0.7f, 0.5f, 1};
    RenderScene rs{scene, {transfer}, {}};
    Renderer r(rs, RenderSettings{kW, kH, samples});
    const SHCoefficients sh = testLighting(lightLmax);
    r.setLighting(sh);
    const Camera cam = frameBounds(scene.boundsMin, scene.boundsMax, -50, 35, 40, 0, double(kW) / kH);
    const Image img = r.render(cam, identityMat3());
    EXPECT_EQ(r.primitiveShading(0), Shading::Prt);
    const int n = shCount(transfer.lmax), used = std::min(n, shCount(lightLmax));
    int checked = 0;
    double worst = 0;
    for (int y = 4; y < kH; y += 6)
        for (int x = 3; x < kW; x += 5) {
            const auto hit = castPixel(scene, cam, kW, kH, x, y);
            if (!hit || hit->cosView < 0.3) continue;
            const ScenePrimitive& p = scene.primitives[0];
            const float* px = pixel(img, x, y);
            for (int c = 0; c < 3; ++c) {
                double b = 0;
                for (int k = 0; k < 3; ++k) {
                    const double w = k == 0 ? hit->b0 : k == 1 ? hit->b1 : hit->b2;
                    const std::size_t v = p.triangles[3 * hit->tri + k];
                    const int ch = transfer.channels == 1 ? 0 : c;
                    for (int i = 0; i < used; ++i) b += w * sh.rgb[i][c] * transfer.coeffs[(v * transfer.channels + ch) * n + i];
                }
                const double expected = p.baseColorFactor[c] * b;
                worst = std::max(worst, std::abs(px[c] - expected) / std::abs(expected));
                EXPECT_NEAR(px[c], expected, kShaderTolerance * std::abs(expected))
                    << "pixel " << x << "," << y << " channel " << c << " lmax " << transfer.lmax << " channels " << transfer.channels;
            }
            ++checked;
        }
    EXPECT_GT(checked, 30);
    recordWorst(worst);
}

TEST(Renderer, PrtShaderMonoLmax4EqualsCpuSum) { expectPrtMatchesCpu(unshadowed(sphere(20, 40), 4), 4, 1); }
TEST(Renderer, PrtShaderRgbLmax3EqualsCpuSum) { expectPrtMatchesCpu(smoothRgb(sphere(20, 40), 3), 3, 1); }
// Any lmax: 81 coefficients per channel, more than any fixed attribute layout holds.
TEST(Renderer, PrtShaderRgbLmax8EqualsCpuSum) { expectPrtMatchesCpu(smoothRgb(sphere(20, 40), 8), 8, 1); }
// Lighting with fewer bands than the transfer: the missing ones count as zero.
// Glossy transfer (render_glossy.h): a white rough metal sphere with
// M_p = I, so A_p = R_p; the renderer forms B(v) per vertex toward the eye
// and interpolates it. Expected: the same sum formed here from the library's
// pieces (localFrameRotation, brdfMatrix, lobeExitRadiance) at the three
// corners of the pixel's triangle, each toward the eye, interpolated with the
// hit's barycentrics, from two cameras (the expected values depend on the
// eye: a renderer ignoring the view fails at one of them), then under a
// second lighting from the second camera: the renderer keeps t_c = A_p L_c
// while only the eye moves and z_c while only the lighting does
// (render_glossy.h), so the three frames take both paths.
TEST(Renderer, GlossyTransferEqualsCpuExitRadianceTowardTheEye) {
    Scene scene = sceneOf({sphere(20, 40)});
    const int lmax = 4, n = shCount(lmax);
    const ScenePrimitive& p = scene.primitives[0];
    const BrdfSpec material = parseBrdf("material");
    std::vector<std::vector<double>> lobes;
    for (const BrdfLobe& lobe : brdfLobes(material, 0.5)) lobes.push_back(brdfMatrix(lobe, lmax));
    const std::vector<RGB> weights = brdfLobeWeights(material, {1, 1, 1}, 1.0);
    const auto g = makeGlossyPrimitive(lmax, p.positions, p.normals, {}, lobes, weights, "material");
    PrimitiveTransfer transfer;
    transfer.lmax = lmax, transfer.channels = 3, transfer.mode = "glossy unshadowed", transfer.glossy = g;
    RenderScene rs{scene, {transfer}, {}};
    Renderer r(rs, RenderSettings{kW, kH, 1});
    const SHCoefficients sh = testLighting(lmax);
    SHCoefficients sh2 = sh;
    for (std::size_t j = 0; j < sh2.rgb.size(); ++j)
        for (int c = 0; c < 3; ++c) sh2.rgb[j][c] *= 1 + 0.3 * std::sin(double(j + c));
    r.setLighting(sh);
    EXPECT_EQ(r.primitiveShading(0), Shading::Prt);
    // B(v) at vertex v toward `eye` under `sh`, per channel.
    auto vertexB = [&](std::size_t v, const V3& eye, const SHCoefficients& sh) {
        const std::vector<double> R = localFrameRotation(normalized(toVec3(p.normals[v])), lmax);
        const Vec3 nv = normalized(toVec3(p.normals[v]));
        std::array<double, 3> ft, fb;
        orthonormalBasis(nv, ft, fb);
        const std::array<Vec3, 3> f{Vec3{ft[0], ft[1], ft[2]}, Vec3{fb[0], fb[1], fb[2]}, nv};
        const V3 d = normalized(sub(eye, toV3(p.positions[v])));
        Vec3 vl{dot(f[0], d), dot(f[1], d), std::max(dot(f[2], d), 1e-3)};
        vl = normalized(vl);
        const std::vector<double> y = evalSH(lmax, vl[0], vl[1], vl[2]);
        std::array<double, 3> out{0, 0, 0};
        for (int c = 0; c < 3; ++c) {
            std::vector<double> tl(n, 0.0);
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) tl[i] += double(float(R[i * n + j])) * sh.rgb[j][c];
            for (std::size_t k = 0; k < lobes.size(); ++k) out[c] += weights[k][c] * lobeExitRadiance(lobes[k], tl, y);
        }
        return out;
    };
    for (const auto& [yaw, second] : {std::pair{-50.0, false}, {40.0, false}, {40.0, true}}) {
        if (second) r.setLighting(sh2);
        const Camera cam = frameBounds(scene.boundsMin, scene.boundsMax, yaw, 25, 40, 0, double(kW) / kH);
        V3 eye{};
        for (int k = 0; k < 3; ++k) eye[k] = -(cam.view[0][k] * cam.view[0][3] + cam.view[1][k] * cam.view[1][3] + cam.view[2][k] * cam.view[2][3]);
        const Image img = r.render(cam, identityMat3());
        int checked = 0;
        double worst = 0;
        for (int y = 4; y < kH; y += 6)
            for (int x = 3; x < kW; x += 5) {
                const auto hit = castPixel(scene, cam, kW, kH, x, y);
                if (!hit || hit->cosView < 0.3) continue;
                std::array<double, 3> expected{0, 0, 0};
                for (int k = 0; k < 3; ++k) {
                    const double w = k == 0 ? hit->b0 : k == 1 ? hit->b1 : hit->b2;
                    const auto b = vertexB(p.triangles[3 * hit->tri + k], eye, second ? sh2 : sh);
                    for (int c = 0; c < 3; ++c) expected[c] += w * b[c];
                }
                const float* px = pixel(img, x, y);
                for (int c = 0; c < 3; ++c) {
                    EXPECT_NEAR(px[c], expected[c], kShaderTolerance * std::abs(expected[c])) << "pixel " << x << "," << y << " yaw " << yaw;
                    worst = std::max(worst, std::abs(px[c] - expected[c]) / std::abs(expected[c]));
                }
                ++checked;
            }
        EXPECT_GT(checked, 30);
        recordWorst(worst);
    }
}

TEST(Renderer, PrtShaderUsesOnlyTheLightingsBands) { expectPrtMatchesCpu(unshadowed(sphere(20, 40), 4), 2, 1); }


// ---------------------------------------------------------------------------
// Pipelines, rotation, background

double maxAbsDiff(const Image& a, const Image& b) {
    double d = 0;
    for (std::size_t i = 0; i < a.rgba.size(); ++i) d = std::max(d, double(std::abs(a.rgba[i] - b.rgba[i])));
    return d;
}
double maxValue(const Image& a) {
    double m = 0;
    for (float v : a.rgba) m = std::max(m, double(std::abs(v)));
    return m;
}

// Two spheres, one with RGB transfer and one shaded by the matrices, in front
// of the SH lighting drawn as a background.
struct MixedScene {
    RenderScene rs;
    SHCoefficients sh = testLighting(4);
    MixedScene() {
        ScenePrimitive a = sphere(24, 48, 1.0, {-0.9, 0, 0}), b = sphere(16, 32, 0.8, {1.0, 0.2, -0.5});
        b.node = 1;
        a.baseColorFactor = {0.9f, 0.8f, 0.7f, 1};
        b.baseColorFactor = {0.5f, 0.7f, 0.9f, 1};
        const PrimitiveTransfer ta = smoothRgb(a, 4);
        rs.scene = sceneOf({a, b});
        rs.transfer = {ta, PrimitiveTransfer{}};
    }
    Camera camera(int w, int h, double yaw = 25) const {
        return frameBounds(rs.scene.boundsMin, rs.scene.boundsMax, yaw, 15, 40, 0, double(w) / h);
    }
};

// The visibility pipeline shades the same samples at the same points as the
// forward pass: differences are float round-off of two ways to interpolate
// (the rasteriser's plane equations, the resolve's homogeneous barycentrics)
// and of the per-vertex sum (float on the GPU, double on the CPU), ~1e-6 of
// the largest value. 1e-4 of it (0.03/255 of a white pixel) bounds that,
// while one pixel shaded from the wrong triangle or sample is off by ~1e-2.
TEST(Renderer, VisibilityPipelinesMatchForward) {
    MixedScene m;
    for (int samples : {1, 4}) {
        Renderer r(m.rs, RenderSettings{kW, kH, samples});
        r.setLighting(m.sh);
        r.setBackground(shBackground(m.sh, 64, 32));
        EXPECT_EQ(r.primitiveShading(0), Shading::Prt);
        EXPECT_EQ(r.primitiveShading(1), Shading::Matrix);
        const Camera cam = m.camera(kW, kH);
        for (double yaw : {0.0, 70.0}) {
            const Mat3 rot = rotationYawPitchRoll(yaw, 10, 0);
            const Image f = r.render(cam, rot, Pipeline::Forward);
            for (Pipeline p : {Pipeline::Visibility, Pipeline::VisibilityGl}) {
                const Image v = r.render(cam, rot, p);
                EXPECT_LE(maxAbsDiff(f, v), 1e-4 * maxValue(f))
                    << (p == Pipeline::Visibility ? "CPU" : "GL") << " resolve, " << samples << " samples, light yaw " << yaw
                    << ": max difference " << maxAbsDiff(f, v) << " of " << maxValue(f);
            }
        }
    }
}

TEST(Renderer, VisibilityBufferIsKeptWhileOnlyTheLightTurns) {
    MixedScene m;
    Renderer r(m.rs, RenderSettings{kW, kH, 1});
    r.setLighting(m.sh);
    const Camera cam = m.camera(kW, kH);
    FrameTiming first, second, moved, gl;
    r.render(cam, identityMat3(), Pipeline::Visibility, &first);
    const Image turned = r.render(cam, rotationY(40), Pipeline::Visibility, &second);
    r.render(cam, rotationY(50), Pipeline::VisibilityGl, &gl);  // the same buffer, resolved by OpenGL
    EXPECT_EQ(gl.raster, 0);
    r.render(m.camera(kW, kH, 60), rotationY(40), Pipeline::Visibility, &moved);
    EXPECT_GT(first.raster, 0);
    EXPECT_EQ(second.raster, 0);  // no rasterisation: the light changed, the view did not
    EXPECT_GT(moved.raster, 0);
    EXPECT_GT(second.resolve, 0);
    const Image forward = r.render(cam, rotationY(40), Pipeline::Forward);
    EXPECT_LE(maxAbsDiff(forward, turned), 1e-4 * maxValue(forward));
}

// The lighting turned by R is L(R⁻¹ω), so a surface of normal n receives
// E(R⁻¹n) of the unturned lighting: checked against irradianceAt, which knows
// nothing of rotations, so the direction of --light-rotate is pinned.
TEST(Renderer, LightRotationTurnsTheIrradianceWithTheLighting) {
    const Scene scene = sceneOf({sphere(24, 48)});
    Renderer r(RenderScene{scene, {}, {}}, RenderSettings{kW, kH});
    const SHCoefficients sh = testLighting(2);
    r.setLighting(sh);
    const Camera cam = frameBounds(scene.boundsMin, scene.boundsMax, 0, 0, 40, 0, double(kW) / kH);
    const Mat3 R = rotationYawPitchRoll(60, 25, 10);
    const Image img = r.render(cam, R);
    int checked = 0;
    for (int y = 4; y < kH; y += 6)
        for (int x = 3; x < kW; x += 5) {
            const auto hit = castPixel(scene, cam, kW, kH, x, y);
            if (!hit || hit->cosView < 0.3) continue;
            const ScenePrimitive& p = scene.primitives[0];
            V3 n{};
            for (int k = 0; k < 3; ++k) {
                const double b = k == 0 ? hit->b0 : k == 1 ? hit->b1 : hit->b2;
                for (int c = 0; c < 3; ++c) n[c] += b * p.normals[p.triangles[3 * hit->tri + k]][c];
            }
            V3 back{};  // R⁻¹ n = Rᵀ n
            for (int i = 0; i < 3; ++i)
                for (int k = 0; k < 3; ++k) back[i] += R[k][i] * n[k];
            const RGB e = irradianceAt(sh, back[0], back[1], back[2]);
            const double len = std::sqrt(dot(n, n));
            for (int c = 0; c < 3; ++c) {
                // irradianceAt normalises its argument; the shader uses the unit normal too.
                const double expected = e[c] / kPi;
                EXPECT_NEAR(pixel(img, x, y)[c], expected, kShaderTolerance * std::abs(expected))
                    << "pixel " << x << "," << y << " |n| " << len;
            }
            ++checked;
        }
    EXPECT_GT(checked, 30);
}

// A lat-long image whose texel holds 0.5 + 0.5 d (d its direction, SPEC §2),
// seen by a camera at the origin looking down −Z: each pixel shows the
// direction of its ray, turned back by the lighting rotation. Tolerance 0.02:
// bilinear filtering of a 512×256 image (0.7° texels) reproduces a linear
// function of d except for the curvature of d across one texel, ~(π/256)²/2.
TEST(Renderer, BackgroundShowsTheProbeAlongEachPixelsRay) {
    Background bg;
    bg.kind = Background::Kind::LatLong;
    bg.width = 512, bg.height = 256;
    for (int r = 0; r < bg.height; ++r)
        for (int c = 0; c < bg.width; ++c) {
            const double theta = kPi * (r + 0.5) / bg.height, phi = 2 * kPi * (c + 0.5) / bg.width;
            const V3 d{-std::sin(theta) * std::cos(phi), std::cos(theta), -std::sin(theta) * std::sin(phi)};
            for (int k = 0; k < 3; ++k) bg.rgb.push_back(float(0.5 + 0.5 * d[k]));
        }
    const int w = 64, h = 48;
    Renderer r(RenderScene{sceneOf({}), {}, {}}, RenderSettings{w, h});
    r.setBackground(bg);
    Camera cam;  // at the origin, looking down −Z, +Y up
    cam.view = {{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}};
    cam.yfov = 50 * kPi / 180;
    const Mat4 P = projectionMatrix(cam, double(w) / h);
    for (const Mat3& R : {identityMat3(), rotationYawPitchRoll(90, 0, 0), rotationYawPitchRoll(30, -40, 15)}) {
        const Image img = r.render(cam, R);
        for (int y = 1; y < h; y += 5)
            for (int x = 2; x < w; x += 7) {
                V3 d{((x + 0.5) / w * 2 - 1) / P[0][0], (1 - (y + 0.5) / h * 2) / P[1][1], -1};
                const double len = std::sqrt(dot(d, d));
                for (double& v : d) v /= len;
                for (int k = 0; k < 3; ++k) {
                    double back = 0;  // (R⁻¹ d)_k
                    for (int i = 0; i < 3; ++i) back += R[i][k] * d[i];
                    EXPECT_NEAR(pixel(img, x, y)[k], 0.5 + 0.5 * back, 0.02) << "pixel " << x << "," << y << " channel " << k;
                }
                EXPECT_EQ(pixel(img, x, y)[3], 1.0f);
            }
    }
}

// The CPU pipeline looks the probe up itself (its own atan2 and bilinear
// filter over the same mip chain). Against the shader, on a probe with detail
// (period 8 texels: neighbouring texels differ by up to 0.4 · 2π/8 ≈ 0.31),
// at mip level 0 and between levels. llvmpipe quantises filter weights to 8
// bits: up to 1/256 of a texel difference per axis, 2 · 0.31/256 ≈ 2.4e-3;
// the polynomial atan2 adds 1e-5 rad (4e-4 of a texel, ~1e-4). Measured:
// 1.8e-3 at level 0, 4e-4 between levels. 3e-3, while a texel off (a wrong
// convention, a flipped axis) is ~0.3.
TEST(Renderer, CpuBackgroundLookupMatchesTheShader) {
    Background bg;
    bg.kind = Background::Kind::LatLong;
    bg.width = 256, bg.height = 128;
    for (int r = 0; r < bg.height; ++r)
        for (int c = 0; c < bg.width; ++c)
            for (int k = 0; k < 3; ++k)
                bg.rgb.push_back(float(0.6 + 0.4 * std::sin(2 * kPi * c / 8 + k) * std::cos(2 * kPi * r / 8 - k)));
    const Scene scene = sceneOf({sphere(8, 16, 0.3)});
    for (int size : {64, 12}) {  // mip level 0, then about 1.7
        Renderer r(RenderScene{scene, {}, {}}, RenderSettings{size, size, 1});
        r.setLighting(testLighting(2));
        r.setBackground(bg);
        const Camera cam = frameBounds(scene.boundsMin, scene.boundsMax, 20, 10, 60, 3, 1);
        const Mat3 rot = rotationYawPitchRoll(35, -20, 5);
        const Image f = r.render(cam, rot, Pipeline::Forward), v = r.render(cam, rot, Pipeline::Visibility);
        EXPECT_LE(maxAbsDiff(f, v), 3e-3) << size << "x" << size;
    }
}

// A lighting turned about +Y alone (a turntable's) moves the background in u
// only: the CPU pipeline shifts each ray's (u, v), computed once per view in
// double, instead of turning the ray and taking fastAtan2 per frame. Against
// that general lookup (the same turn with a pitch of 1e-6°, 2e-8 rad, which
// takes the general path), on the detailed probe above: fastAtan2's ~1e-5
// rad is 4e-4 of a texel (0.025 rad in u and in v), times the ≤ 0.31 step
// between neighbouring texels, ≤ 1.3e-4 per axis; 3e-4 bounds both (measured:
// 1.8e-4 at level 0, 5e-5 between levels). The turn of the opposite sign (a
// wrong β) differs by ≥ 0.1 (0.2 to 0.7 measured). Against the shader: as
// above, 3e-3.
TEST(Renderer, TurntableBackgroundEqualsTheGeneralLookup) {
    Background bg;
    bg.kind = Background::Kind::LatLong;
    bg.width = 256, bg.height = 128;
    for (int r = 0; r < bg.height; ++r)
        for (int c = 0; c < bg.width; ++c)
            for (int k = 0; k < 3; ++k)
                bg.rgb.push_back(float(0.6 + 0.4 * std::sin(2 * kPi * c / 8 + k) * std::cos(2 * kPi * r / 8 - k)));
    const Scene scene = sceneOf({sphere(8, 16, 0.3)});
    for (int size : {64, 12}) {  // mip level 0, then about 1.7
        Renderer r(RenderScene{scene, {}, {}}, RenderSettings{size, size, 1});
        r.setLighting(testLighting(2));
        r.setBackground(bg);
        const Camera cam = frameBounds(scene.boundsMin, scene.boundsMax, 20, 10, 60, 3, 1);
        for (double yaw : {0.0, 37.0, 181.5, -90.0}) {
            const Image turned = r.render(cam, rotationY(yaw), Pipeline::Visibility);
            const Image general = r.render(cam, rotationYawPitchRoll(yaw, 1e-6, 0), Pipeline::Visibility);
            const Image shader = r.render(cam, rotationY(yaw), Pipeline::Forward);
            EXPECT_LE(maxAbsDiff(turned, general), 3e-4) << size << "x" << size << ", yaw " << yaw;
            EXPECT_LE(maxAbsDiff(turned, shader), 3e-3) << size << "x" << size << ", yaw " << yaw;
            if (yaw != 0) {
                const Image opposite = r.render(cam, rotationYawPitchRoll(-yaw, 1e-6, 0), Pipeline::Visibility);
                EXPECT_GE(maxAbsDiff(turned, opposite), 0.1) << size << "x" << size << ", yaw " << yaw;
            }
        }
    }
}

// The CPU pipeline's turntable background (each ray's texel column shifted
// per frame, render_background.h) against a reference in double written
// here from SPEC §2 alone: the pixel centre's ray from the camera's view
// and field of view, turned back by Ry(yaw)ᵀ, u = atan2(−z, −x)/2π, v =
// acos(y)/π, GL's bilinear filter on the probe (repeat in u, clamp in v),
// at every pixel the mesh leaves uncovered (alpha 0 on a transparent
// background), at mip level 0. A probe 250 texels wide (not a power of
// two) with detail (neighbouring texels differ by up to 0.31). Float
// rounding of the ray and of the texel column (~3e-5 of a texel) times that
// step, and of the filter's sums: ≤ 4.6e-6 measured; 2e-5, while a turn of
// the opposite sign differs by ≥ 0.5 (0.04 at 359.9°, 0.2° away).
TEST(Renderer, TurntableBackgroundEqualsADoubleReference) {
    Background bg;
    bg.kind = Background::Kind::LatLong;
    bg.width = 250, bg.height = 125;
    for (int r = 0; r < bg.height; ++r)
        for (int c = 0; c < bg.width; ++c)
            for (int k = 0; k < 3; ++k)
                bg.rgb.push_back(float(0.6 + 0.4 * std::sin(2 * kPi * c / 8 + k) * std::cos(2 * kPi * r / 8 - k)));
    auto probe = [&](double u, double v, int k) {  // GL_LINEAR, texel centres at (i + ½)/size
        const double fx = u * bg.width - 0.5, fy = v * bg.height - 0.5;
        const double x0 = std::floor(fx), y0 = std::floor(fy), wx = fx - x0, wy = fy - y0;
        auto at = [&](double x, double y) {
            const int xi = ((int(x) % bg.width) + bg.width) % bg.width, yi = std::clamp(int(y), 0, bg.height - 1);
            return double(bg.rgb[(std::size_t(yi) * bg.width + xi) * 3 + k]);
        };
        return (1 - wy) * ((1 - wx) * at(x0, y0) + wx * at(x0 + 1, y0)) + wy * ((1 - wx) * at(x0, y0 + 1) + wx * at(x0 + 1, y0 + 1));
    };
    const Scene scene = sceneOf({sphere(8, 16, 0.3)});
    const int size = 64;
    Renderer r(RenderScene{scene, {}, {}}, RenderSettings{size, size, 1});
    r.setLighting(testLighting(2));
    const Camera cam = frameBounds(scene.boundsMin, scene.boundsMax, 20, 10, 60, 3, 1);
    const Image mask = r.render(cam, identityMat3(), Pipeline::Visibility);  // transparent: alpha 0 where uncovered
    r.setBackground(bg);
    const double t = std::tan(cam.yfov / 2);
    for (double yaw : {0.0, 37.0, 181.5, -90.0, 359.9}) {
        const Image img = r.render(cam, rotationY(yaw), Pipeline::Visibility);
        const Mat3 back = transpose(rotationY(yaw));
        double worst = 0, opposite = 0;
        int uncovered = 0;
        for (int y = 0; y < size; ++y)
            for (int x = 0; x < size; ++x) {
                if (pixel(mask, x, y)[3] != 0) continue;
                ++uncovered;
                // Camera space: x right, y up, −z ahead; world = viewᵀ's rotation.
                const V3 c{((x + 0.5) / size * 2 - 1) * t, (1 - (y + 0.5) / size * 2) * t, -1};
                V3 d{};
                for (int i = 0; i < 3; ++i)
                    for (int j = 0; j < 3; ++j) d[i] += cam.view[j][i] * c[j];
                const Mat3 turns[2] = {back, rotationY(yaw)};  // R⁻¹ d, then the wrong sign
                for (int which = 0; which < 2; ++which) {
                    V3 e{};
                    for (int i = 0; i < 3; ++i)
                        for (int j = 0; j < 3; ++j) e[i] += turns[which][i][j] * d[j];
                    const double len = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
                    double u = std::atan2(-e[2], -e[0]) / (2 * kPi);
                    if (u < 0) u += 1;
                    const double v = std::acos(std::clamp(e[1] / len, -1.0, 1.0)) / kPi;
                    double& most = which == 0 ? worst : opposite;
                    for (int k = 0; k < 3; ++k) most = std::max(most, std::abs(pixel(img, x, y)[k] - probe(u, v, k)));
                }
                EXPECT_EQ(pixel(img, x, y)[3], 1.0f);
            }
        EXPECT_GT(uncovered, size * size / 2);
        EXPECT_LE(worst, 2e-5) << "yaw " << yaw;
        // At 359.9° the opposite turn is 0.2° away (0.14 of a texel).
        if (yaw != 0) {
            EXPECT_GE(opposite, yaw == 359.9 ? 0.02 : 0.1) << "yaw " << yaw;
        }
    }
}

// A probe in another layout becomes a lat-long background: a horizontal
// cross whose texels hold a smooth function of their direction (layout.h's
// geometry) gives back that function at every lat-long texel's direction.
// Tolerance 0.03: a lat-long texel (2.2° here) holds the mean of the cube
// texels (at most 1.8°) that land in it, or near the poles the nearest one of
// its row, within ~3° of its own direction, for a function that changes by
// 0.4 per radian: 0.02 (measured 0.0095).
TEST(Background, ResampledFromACubeCrossFollowsTheDirections) {
    const int face = 64, w = 4 * face, h = 3 * face;
    auto f = [](const Vec3& d) { return std::array<float, 3>{float(0.5 + 0.4 * d[0]), float(0.5 + 0.4 * d[1]), float(0.5 + 0.4 * d[2])}; };
    std::vector<float> px(std::size_t(w) * h * 3, 0.0f);
    for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) {
            const Texel t = texelGeometry(Layout::CrossHorizontal, c, r, w, h);
            if (t.solidAngle > 0) {
                const auto v = f(t.direction);
                for (int k = 0; k < 3; ++k) px[(std::size_t(r) * w + c) * 3 + k] = v[k];
            }
        }
    const std::string path = test::tempDir("render_cross") + "/cross.exr";
    shbake::fixtures::writeFloatImage(path, w, h, 3, px.data(), "");
    ProbeReader probe(path, ProbeOptions{});
    const Background bg = probeBackground(probe);
    ASSERT_EQ(bg.kind, Background::Kind::LatLong);
    ASSERT_EQ(bg.width, 2 * bg.height);
    for (int r = 0; r < bg.height; ++r)
        for (int c = 0; c < bg.width; ++c) {
            const auto v = f(latlongDirection((c + 0.5) / bg.width, (r + 0.5) / bg.height));
            for (int k = 0; k < 3; ++k)
                ASSERT_NEAR(bg.rgb[(std::size_t(r) * bg.width + c) * 3 + k], v[k], 0.03) << c << "," << r << " channel " << k;
        }
}

TEST(Renderer, TransparentBackgroundHasZeroAlphaAndMultisampledEdgesAreFractional) {
    const Scene scene = sceneOf({sphere(16, 32)});
    Renderer r(RenderScene{scene, {}, {}}, RenderSettings{48, 48, 4});
    r.setLighting(testLighting(2));
    const Image img = r.render(frameBounds(scene.boundsMin, scene.boundsMax, 0, 0, 40, 0, 1), identityMat3());
    int zero = 0, one = 0, partial = 0;
    for (std::size_t i = 3; i < img.rgba.size(); i += 4) {
        const float a = img.rgba[i];
        a == 0 ? ++zero : a == 1 ? ++one : ++partial;
        if (a == 0) {
            EXPECT_EQ(img.rgba[i - 1], 0.0f);  // premultiplied: no colour without coverage
        } else if (a < 1) {
            EXPECT_TRUE(a == 0.25f || a == 0.5f || a == 0.75f) << a;  // 4 samples
        }
    }
    EXPECT_GT(zero, 100);
    EXPECT_GT(one, 500);
    EXPECT_GT(partial, 20);
}

TEST(Renderer, RenderingTwiceGivesIdenticalPixels) {
    MixedScene m;
    const Camera cam = m.camera(kW, kH);
    Image images[3];
    for (int k = 0; k < 2; ++k) {
        Renderer r(m.rs, RenderSettings{kW, kH, 4});
        r.setLighting(m.sh);
        r.setBackground(shBackground(m.sh, 64, 32));
        images[k] = r.render(cam, rotationY(20));
        if (k == 0) images[2] = r.render(cam, rotationY(20));
    }
    EXPECT_EQ(images[0].rgba, images[1].rgba);  // a new context
    EXPECT_EQ(images[0].rgba, images[2].rgba);  // the same context again
}

// ---------------------------------------------------------------------------
// Cameras

TEST(Camera, FrameBoundsLooksAtTheCentreFromYawAndPitch) {
    const Float3 lo{-1, 0, -2}, hi{3, 2, 2};
    for (auto [yaw, pitch] : {std::pair{0.0, 0.0}, {90.0, 0.0}, {30.0, 45.0}}) {
        const Camera cam = frameBounds(lo, hi, yaw, pitch, 40, 0, 1.5);
        // The centre (1, 1, 0) is straight ahead: camera-space (0, 0, −d).
        const double c[4] = {1, 1, 0, 1};
        double v[4] = {0, 0, 0, 0};
        for (int i = 0; i < 4; ++i)
            for (int k = 0; k < 4; ++k) v[i] += cam.view[i][k] * c[k];
        EXPECT_NEAR(v[0], 0, 1e-12);
        EXPECT_NEAR(v[1], 0, 1e-12);
        EXPECT_LT(v[2], 0);
        // The eye: world = Rᵀ (0 − t), along (cos p sin y, sin p, cos p cos y) from the centre.
        double eye[3] = {0, 0, 0};
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k) eye[i] -= cam.view[k][i] * cam.view[k][3];
        const double y = yaw * kPi / 180, p = pitch * kPi / 180, d = -v[2];
        EXPECT_NEAR(eye[0], 1 + d * std::cos(p) * std::sin(y), 1e-9);
        EXPECT_NEAR(eye[1], 1 + d * std::sin(p), 1e-9);
        EXPECT_NEAR(eye[2], 0 + d * std::cos(p) * std::cos(y), 1e-9);
        // The bounding sphere (radius 3) fits the narrower (vertical) field of view.
        EXPECT_NEAR(d, 3 / std::sin(20 * kPi / 180), 1e-9);
        EXPECT_LT(cam.znear, d - 3);
        EXPECT_GT(cam.zfar, d + 3);
    }
}

TEST(Camera, OrbitTurnsTheEyeAboutTheVerticalAxisThroughTheCentre) {
    const Float3 lo{-1, -1, -1}, hi{1, 1, 1};
    const Camera a = frameBounds(lo, hi, 10, 20, 40, 5, 1);
    const Camera b = orbitCamera(a, {0, 0, 0}, 35);
    const Camera c = frameBounds(lo, hi, 45, 20, 40, 5, 1);
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) EXPECT_NEAR(b.view[i][j], c.view[i][j], 1e-12) << i << "," << j;
}

// ---------------------------------------------------------------------------
// Errors

TEST(Renderer, RefusesASampleCountTheDriverDoesNotOffer) {
    try {
        Renderer r(RenderScene{sceneOf({}), {}, {}}, RenderSettings{16, 16, 3});
        FAIL() << "3 samples accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("offered: 1, 4"), std::string::npos) << e.what();
    }
}

TEST(Renderer, PrtShadingOfAMeshWithoutTransferIsAnError) {
    RenderSettings s{16, 16};
    s.shading = Shading::Prt;
    EXPECT_THROW(Renderer(RenderScene{sceneOf({sphere(4, 8)}), {}, {}}, s), Error);
}

TEST(Renderer, TransferOfTheWrongSizeIsAnError) {
    const ScenePrimitive p = sphere(4, 8);
    PrimitiveTransfer t = unshadowed(p, 2);
    t.coeffs.pop_back();
    EXPECT_THROW(Renderer(RenderScene{sceneOf({p}), {t}, {}}, RenderSettings{16, 16}), Error);
}

TEST(Renderer, MissingNormalsAreAnError) {
    ScenePrimitive p = sphere(4, 8);
    p.normals.clear();
    EXPECT_THROW(Renderer(RenderScene{sceneOf({p}), {}, {}}, RenderSettings{16, 16}), Error);
}

// ---------------------------------------------------------------------------
// Reading transfer and cameras from glTF files written here

using shbake::fixtures::base64;

// One triangle with `attributes` _PRT_ attributes; component q of attribute a
// at vertex v holds 1000 a + 10 v + q. `extras` go on the primitive,
// `assetExtras` on the asset; `nodes` replaces the default node list.
std::string writeTriangle(const std::string& path, int attributes, const nlohmann::json& extras,
                          const nlohmann::json& assetExtras, const nlohmann::json& nodes = nullptr,
                          const nlohmann::json& cameras = nullptr) {
    using nlohmann::json;
    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    std::string bin(reinterpret_cast<const char*>(pos), sizeof pos);
    json j = {{"asset", {{"version", "2.0"}}}, {"bufferViews", json::array()}, {"accessors", json::array()}};
    j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 36}});
    j["accessors"].push_back({{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}, {"min", {0, 0, 0}}, {"max", {1, 1, 0}}});
    json attrs = {{"POSITION", 0}};
    for (int a = 0; a < attributes; ++a) {
        float v[12];
        for (int vert = 0; vert < 3; ++vert)
            for (int q = 0; q < 4; ++q) v[vert * 4 + q] = float(1000 * a + 10 * vert + q);
        j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", 48}});
        bin.append(reinterpret_cast<const char*>(v), sizeof v);
        j["accessors"].push_back({{"bufferView", j["bufferViews"].size() - 1}, {"componentType", 5126}, {"count", 3}, {"type", "VEC4"}});
        attrs["_PRT_" + std::to_string(a)] = j["accessors"].size() - 1;
    }
    json prim = {{"attributes", attrs}};
    if (!extras.is_null()) prim["extras"] = extras;
    if (!assetExtras.is_null()) j["asset"]["extras"] = assetExtras;
    j["meshes"] = {{{"primitives", {prim}}}};
    j["nodes"] = nodes.is_null() ? json{{{"mesh", 0}}} : nodes;
    j["scenes"] = {{{"nodes", {0}}}};
    if (!cameras.is_null()) j["cameras"] = cameras;
    j["buffers"] = {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}};
    std::ofstream(path) << j.dump();
    return path;
}

nlohmann::json prtConventions(int lmax, nlohmann::json channels) {
    return {{"schema", "shbake-prt/1"}, {"lmax", lmax}, {"channels", channels}, {"mode", "interreflected"}};
}

// transfer.h's packing: attribute c·k + j holds coefficients 4j..4j+3 of
// channel c, k = ⌈(lmax+1)²/4⌉, zero padding past the last coefficient.
TEST(GltfTransfer, UnpacksRgbAttributesByChannelAndCoefficient) {
    const std::string dir = test::tempDir("render_gltf_rgb");
    const std::string path = writeTriangle(dir + "/t.gltf", 9, {{"shbake", prtConventions(2, {"R", "G", "B"})}}, nullptr);
    const GltfDocument doc(path, {});
    const Scene scene = loadScene(doc);
    const std::vector<PrimitiveTransfer> t = gltfTransfer(doc, scene);
    ASSERT_EQ(t.size(), 1u);
    ASSERT_EQ(t[0].lmax, 2);
    ASSERT_EQ(t[0].channels, 3);
    EXPECT_EQ(t[0].mode, "interreflected");
    ASSERT_EQ(t[0].coeffs.size(), 3u * 3 * 9);
    for (int v = 0; v < 3; ++v)
        for (int c = 0; c < 3; ++c)
            for (int i = 0; i < 9; ++i)
                EXPECT_EQ(t[0].coeffs[(v * 3 + c) * 9 + i], float(1000 * (3 * c + i / 4) + 10 * v + i % 4)) << v << " " << c << " " << i;
}

TEST(GltfTransfer, MonoConventionsFromTheAssetAndErrors) {
    const std::string dir = test::tempDir("render_gltf_mono");
    {
        const std::string path = writeTriangle(dir + "/mono.gltf", 7, nullptr, {{"shbake", prtConventions(4, {"mono"})}});
        const GltfDocument doc(path, {});
        const std::vector<PrimitiveTransfer> t = gltfTransfer(doc, loadScene(doc));
        ASSERT_EQ(t[0].lmax, 4);
        ASSERT_EQ(t[0].channels, 1);
        EXPECT_EQ(t[0].coeffs[2 * 25 + 24], float(1000 * 6 + 20));  // vertex 2, coefficient 24 = 4·6 + 0
    }
    auto expectError = [&](const std::string& name, int attributes, const nlohmann::json& extras, const std::string& fragment) {
        const std::string path = writeTriangle(dir + "/" + name + ".gltf", attributes, extras, nullptr);
        const GltfDocument doc(path, {});
        try {
            gltfTransfer(doc, loadScene(doc));
            ADD_FAILURE() << name << ": no error";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
            EXPECT_EQ(e.file(), path);
        }
    };
    expectError("count", 8, {{"shbake", prtConventions(2, {"R", "G", "B"})}}, "needs 9");
    expectError("bare", 3, nullptr, "shbake-prt/1");
    expectError("lmax", 3, {{"shbake", prtConventions(-1, {"mono"})}}, "lmax");
    // No _PRT_ attributes: no transfer, no error.
    const std::string plain = writeTriangle(dir + "/plain.gltf", 0, nullptr, nullptr);
    const GltfDocument doc(plain, {});
    EXPECT_FALSE(gltfTransfer(doc, loadScene(doc))[0].present());
}

// A camera node under a translated parent, turned 90° about +Y: its world
// matrix puts it at (2, 0, 5) looking toward −X; the view matrix maps that
// eye to the origin and a point ahead of it to −Z.
TEST(GltfCameras, ViewIsTheInverseOfTheNodesWorldMatrix) {
    const std::string dir = test::tempDir("render_gltf_camera");
    const double s = std::sqrt(0.5);
    const nlohmann::json nodes = {{{"mesh", 0}, {"children", {1}}, {"translation", {0, 0, 5}}},
                                  {{"camera", 0}, {"name", "eye"}, {"translation", {2, 0, 0}}, {"rotation", {0, s, 0, s}}}};
    const nlohmann::json cameras = {{{"type", "perspective"}, {"perspective", {{"yfov", 0.5}, {"znear", 0.05}, {"zfar", 50}}}}};
    const std::string path = writeTriangle(dir + "/cam.gltf", 0, nullptr, nullptr, nodes, cameras);
    const GltfDocument doc(path, {});
    const std::vector<Camera> cams = gltfCameras(doc);
    ASSERT_EQ(cams.size(), 1u);
    EXPECT_EQ(cams[0].name, "eye");  // the camera has no name: its node's
    EXPECT_EQ(cams[0].gltfIndex, 0);
    EXPECT_DOUBLE_EQ(cams[0].yfov, 0.5);
    EXPECT_DOUBLE_EQ(cams[0].zfar, 50);
    auto apply = [&](const V3& p) {
        V3 r{};
        for (int i = 0; i < 3; ++i) r[i] = cams[0].view[i][0] * p[0] + cams[0].view[i][1] * p[1] + cams[0].view[i][2] * p[2] + cams[0].view[i][3];
        return r;
    };
    const V3 eye = apply({2, 0, 5}), ahead = apply({-1, 0, 5}), up = apply({2, 1, 5});
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(eye[i], 0, 1e-12);
    EXPECT_NEAR(ahead[0], 0, 1e-12);
    EXPECT_NEAR(ahead[2], -3, 1e-12);
    EXPECT_NEAR(up[1], 1, 1e-12);
}


// KHR_materials_anisotropy (issue 15, items 3 and 5): a white rough metal
// sphere (roughness 0.5: α_b = 0.25, anisotropyStrength 0.5: α_t = 0.4375)
// with TANGENT = ∂p/∂φ (horizontal, about +Y), under a band-limited light
// toward the eye (DC 0.3 plus a Hann-windowed lmax-4 delta toward the eye,
// positive everywhere the test looks: asserted). The renderer's pixels
// (per-vertex B(v) in the frame (t', n × t', n), interpolated) against the
// same interpolation of B(v) = ∫ L_4(ω) f(ω, v) max(0, n·ω) dω at the three
// corners, integrated over 2^14 Fibonacci directions (8,192 above each
// horizon, ~0.028 rad apart: ~9 across α_b) with the full anisotropic
// BRDF (the lobes' eval). What remains is the method's error (the view
// dependence band-limited to lmax 4): the bounds are the measured errors
// with ~30% margin. Negative control: the isotropic image against the same
// anisotropic reference fails the mean bound by far. Direction: through the
// highlight's peak, the anisotropic image is brighter than the isotropic
// one along the image's x (the anisotropy direction t' there) relative to
// its y: the highlight is elongated along t', the direction of the larger
// roughness (the microfacet normals spread along it).
constexpr double kY00Render = 0.282094791773878;  // REFERENCE-VALUES.md
// Measured: mean 0.54%, max 2.27% (343 pixels); ~30% margin.
constexpr double kAnisoMeanBound = 0.007, kAnisoMaxBound = 0.03;
// Measured 1.126 (anisotropic) over 1.000 (isotropic); a third of the effect as margin.
constexpr double kSpreadRatio = 1.08;
TEST(Renderer, AnisotropicGlossySphereMatchesNumericalIntegration) {
    const int rings = 20, segments = 40, lmax = 4, n = shCount(lmax);
    ScenePrimitive p = sphere(rings, segments);
    for (int i = 0; i <= rings; ++i)
        for (int j = 0; j <= segments; ++j) {
            const double phi = 2 * kPi * j / segments;
            p.tangents.push_back({float(-std::sin(phi)), 0.0f, float(std::cos(phi)), 1.0f});
        }
    const Scene scene = sceneOf({p});
    // White metal: base colour 1, metallic 1, so F0 = F90 = 1, the diffuse
    // lobe's weight is 0 and the two GGX lobes (1 − s) D V + s D V sum to
    // the one lobe D V (no Fresnel factor), fitted once.
    const double roughness = 0.5;
    const Anisotropy aniso{0.5, 0};
    const std::vector<BrdfLobe> isoLobes{BrdfLobe{LobeShape::Ggx, LobeFresnel::None, 0, roughness * roughness}};
    const std::vector<BrdfLobe> anisoLobes = anisotropicLobes(isoLobes, aniso);
    const std::vector<RGB> weights{RGB{1, 1, 1}};
    std::vector<std::vector<double>> isoB, anisoB;
    for (const BrdfLobe& l : isoLobes) isoB.push_back(brdfMatrix(l, lmax));
    for (const BrdfLobe& l : anisoLobes) anisoB.push_back(brdfMatrix(l, lmax));
    const std::vector<Vec3> dirs = anisotropyDirections(p, vertexTangents(p, TangentSource::Attribute), aniso.rotation);
    const Camera cam = frameBounds(scene.boundsMin, scene.boundsMax, 30, 0, 40, 0, double(kW) / kH);
    const std::array<double, 4> eye = cameraEye(cam);
    const Vec3 toEye = normalized(Vec3{eye[0], eye[1], eye[2]});
    SHCoefficients sh;
    sh.lmax = lmax;
    sh.rgb.assign(n, {0, 0, 0});
    const std::vector<double> ys = evalSH(lmax, toEye[0], toEye[1], toEye[2]);
    for (int l = 0; l <= lmax; ++l) {
        const double hann = 0.5 * (1 + std::cos(kPi * l / (lmax + 1)));
        for (int i = l * l; i < (l + 1) * (l + 1); ++i)
            for (int c = 0; c < 3; ++c) sh.rgb[i][c] = hann * ys[i] + (i == 0 ? 0.3 / kY00Render : 0.0);
    }
    auto render = [&](const std::vector<std::vector<double>>& B, const std::vector<Vec3>* d) {
        PrimitiveTransfer t;
        t.lmax = lmax, t.channels = 3, t.mode = "glossy unshadowed";
        t.glossy = makeGlossyPrimitive(lmax, p.positions, p.normals, {}, B, weights, "material", d);
        RenderScene rs{scene, {t}, {}};
        Renderer r(rs, RenderSettings{kW, kH, 1});
        r.setLighting(sh);
        return r.render(cam, identityMat3());
    };
    const Image anisoImg = render(anisoB, &dirs), isoImg = render(isoB, nullptr);
    // The reference at a vertex, toward the eye, in its anisotropic frame.
    const std::vector<Vec3> fib = fibonacciSphere(1 << 14);
    const double dw = 4 * kPi / double(fib.size());
    std::vector<double> radiance(fib.size());
    for (std::size_t k = 0; k < fib.size(); ++k) {
        const std::vector<double> y = evalSH(lmax, fib[k][0], fib[k][1], fib[k][2]);
        double r = 0;
        for (int i = 0; i < n; ++i) r += sh.rgb[i][0] * y[i];
        radiance[k] = r;
    }
    std::map<std::uint32_t, double> cache;
    auto reference = [&](std::uint32_t v) {
        if (auto it = cache.find(v); it != cache.end()) return it->second;
        const Vec3 nv = normalized(toVec3(p.normals[v])), t = dirs[v], b = shbake::cross(nv, t);
        const V3 d3 = normalized(sub(V3{eye[0], eye[1], eye[2]}, toV3(p.positions[v])));
        const Vec3 d{d3[0], d3[1], d3[2]};
        const Vec3 wo = normalized(Vec3{shbake::dot(t, d), shbake::dot(b, d), std::max(shbake::dot(nv, d), 1e-3)});
        double sum = 0;
        for (std::size_t k = 0; k < fib.size(); ++k) {
            const double cn = shbake::dot(nv, fib[k]);
            if (cn <= 0) continue;
            const Vec3 wi{shbake::dot(t, fib[k]), shbake::dot(b, fib[k]), cn};
            double f = 0;
            for (std::size_t q = 0; q < anisoLobes.size(); ++q) f += weights[q][0] * anisoLobes[q].eval(wi, wo);
            sum += radiance[k] * f * cn * dw;
        }
        return cache[v] = sum;
    };
    double sum = 0, worst = 0, isoSum = 0;
    int checked = 0;
    for (int y = 1; y < kH; y += 2)
        for (int x = 1; x < kW; x += 2) {
            const auto hit = castPixel(scene, cam, kW, kH, x, y);
            if (!hit || hit->cosView < 0.3) continue;
            double ref = 0;
            for (int k = 0; k < 3; ++k)
                ref += (k == 0 ? hit->b0 : k == 1 ? hit->b1 : hit->b2) * reference(p.triangles[3 * hit->tri + k]);
            ASSERT_GT(ref, 0) << "the band-limited lighting must be positive for relative errors";
            const double e = std::abs(pixel(anisoImg, x, y)[0] - ref) / ref;
            sum += e, worst = std::max(worst, e), ++checked;
            isoSum += std::abs(pixel(isoImg, x, y)[0] - ref) / ref;
        }
    const double mean = sum / checked, isoMean = isoSum / checked;
    std::printf("anisotropic white metal sphere (roughness 0.5, strength 0.5, lmax 4): rendered vs numerical integration, "
                "mean relative error %.2f%%, max %.2f%% (%d pixels); isotropic image vs the same reference: mean %.2f%%\n",
                100 * mean, 100 * worst, checked, 100 * isoMean);
    EXPECT_GT(checked, 200);
    EXPECT_LE(mean, kAnisoMeanBound);
    EXPECT_LE(worst, kAnisoMaxBound);
    EXPECT_GT(isoMean, 3 * kAnisoMeanBound);
    // The highlight's shape about the isotropic image's brightest pixel.
    int cx = 0, cy = 0;
    for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x)
            if (pixel(isoImg, x, y)[0] > pixel(isoImg, cx, cy)[0]) cx = x, cy = y;
    const int dpx = 8;
    auto spread = [&](const Image& img) {
        const double along = pixel(img, cx - dpx, cy)[0] + pixel(img, cx + dpx, cy)[0];
        const double across = pixel(img, cx, cy - dpx)[0] + pixel(img, cx, cy + dpx)[0];
        return along / across;
    };
    const double sa = spread(anisoImg), si = spread(isoImg);
    std::printf("highlight at (%d, %d): (I(x +- %d) / I(y +- %d)) anisotropic %.3f, isotropic %.3f\n", cx, cy, dpx, dpx, sa, si);
    EXPECT_GT(sa, kSpreadRatio * si);
}

}  // namespace
}  // namespace shbake
