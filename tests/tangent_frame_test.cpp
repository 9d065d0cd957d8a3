// Tangent frames (tangent_frame.h): TANGENT made perpendicular to the normal
// with its sign kept, tangents generated from TEXCOORD_0 against the
// analytic ∂p/∂u of a UV sphere, the anisotropy direction's rotation, and
// the one-line error for a primitive with neither.
#include "shbake/mesh/tangent_frame.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "shbake/core/error.h"
#include "test_util.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;

// A unit UV sphere (test::seamSphere, poles on ±y) with TEXCOORD_0 =
// (φ/2π, θ/π): ∂p/∂u is 2π sinθ (−sin φ, 0, cos φ), ∂p/∂v = π ∂p/∂θ
// points toward −y.
ScenePrimitive uvSphere(int rings, int segments) {
    ScenePrimitive p = test::seamSphere(rings, segments);
    p.mesh = 3, p.primitive = 1;
    return p;
}

}  // namespace

// From UVs: away from the poles (rings 2..14) and the UV seam (columns 0
// and 32, whose triangles lie on one side: their chords tilt ∂p/∂u by up
// to Δφ/2 = 0.098 rad, not asserted) the summed ∂p/∂u of a vertex's
// triangles is the analytic direction up to the diagonals' asymmetry
// (measured 0.014 rad at 16 × 32; bound 0.05), and b = w n × t points up the
// image (−∂p/∂v, toward +y here). Negative control: the analytic tangent
// turned by 0.2 rad about n fails the same bound.
TEST(TangentFrame, FromTexcoordsIsTheSurfacesUDerivative) {
    const int rings = 16, segments = 32;
    const ScenePrimitive p = uvSphere(rings, segments);
    ASSERT_EQ(tangentSourceOf(p, "f.gltf", "x"), TangentSource::Texcoord);
    const std::vector<std::array<double, 4>> t = vertexTangents(p, TangentSource::Texcoord);
    double worst = 0;
    for (int i = 2; i < rings - 1; ++i)
        for (int j = 1; j < segments; ++j) {
            const std::size_t v = std::size_t(i) * (segments + 1) + j;
            const double phi = 2 * kPi * j / segments;
            const Vec3 expect{-std::sin(phi), 0, std::cos(phi)}, got{t[v][0], t[v][1], t[v][2]};
            const Vec3 n = toVec3(p.normals[v]);
            EXPECT_NEAR(length(got), 1, 1e-12);
            EXPECT_NEAR(dot(got, n), 0, 1e-6);  // 1e-6: the float normal
            const double angle = std::acos(std::min(1.0, dot(got, expect)));
            worst = std::max(worst, angle);
            EXPECT_LT(angle, 0.05) << "vertex " << v;
            const Vec3 b = scale(cross(n, got), t[v][3]);
            EXPECT_GT(b[1], 0) << "vertex " << v << ": the bitangent must point up the image (toward +y)";
            const Vec3 turned = normalized(add(scale(expect, std::cos(0.2)), scale(cross(n, expect), std::sin(0.2))));
            EXPECT_GT(std::acos(std::min(1.0, dot(got, turned))), 0.05);
        }
    std::printf("tangents from TEXCOORD_0 on a 16 x 32 UV sphere: worst angle to dp/du %.2e rad\n", worst);
}

// TANGENT: xyz made perpendicular to n and unit, w kept; a zero TANGENT
// takes orthonormalBasis(n)'s t (sampling.h). The anisotropy direction at
// rotation π/2 is b = w n × t (1e-12: round-off).
TEST(TangentFrame, FromTheAttributeAndTurnedByTheRotation) {
    ScenePrimitive p;
    p.positions = {{0, 0, 0}, {1, 0, 0}};
    p.normals = {{0, 0, 1}, {0, 0, 1}};
    p.tangents = {{{0.6f, 0, 0.8f, -1}}, {{0, 0, 0, 1}}};
    ASSERT_EQ(tangentSourceOf(p, "f.gltf", "x"), TangentSource::Attribute);
    const std::vector<std::array<double, 4>> t = vertexTangents(p, TangentSource::Attribute);
    EXPECT_NEAR(t[0][0], 1, 1e-12);
    EXPECT_NEAR(t[0][1], 0, 1e-12);
    EXPECT_NEAR(t[0][2], 0, 1e-12);
    EXPECT_EQ(t[0][3], -1);
    EXPECT_NEAR(length(Vec3{t[1][0], t[1][1], t[1][2]}), 1, 1e-12);
    const std::vector<Vec3> d = anisotropyDirections(p, t, kPi / 2);
    // b = −(n × t) = −(0, 1, 0).
    EXPECT_NEAR(d[0][0], 0, 1e-12);
    EXPECT_NEAR(d[0][1], -1, 1e-12);
    EXPECT_NEAR(d[0][2], 0, 1e-12);
}

TEST(TangentFrame, NeitherTangentNorTexcoordIsAnErrorNamingThePrimitive) {
    ScenePrimitive p = uvSphere(4, 8);
    p.uv0.clear();
    try {
        tangentSourceOf(p, "mesh.gltf", "meshes[3].primitives[1]");
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.file(), "mesh.gltf");
        EXPECT_NE(e.cause().find("meshes[3].primitives[1]"), std::string::npos) << e.cause();
        EXPECT_NE(e.cause().find("neither TANGENT nor TEXCOORD_0"), std::string::npos) << e.cause();
    }
}
