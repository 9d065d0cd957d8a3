// The Embree wrapper: hits and misses, barycentrics, global triangle ids,
// exclusion lists, and packets of fewer than 16 rays.
#include "shbake/transfer/raytrace.h"

#include <array>
#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

using namespace shbake;

namespace {
// Two unit right triangles in the plane z = 1 (geometry 0) and one in z = 2
// (geometry 1), all over the origin.
struct TwoLayers {
    std::vector<Float3> p0{{-1, -1, 1}, {1, -1, 1}, {-1, 1, 1}, {1, 1, 1}};
    std::vector<std::uint32_t> t0{0, 1, 2, 1, 3, 2};
    std::vector<Float3> p1{{-1, -1, 2}, {3, -1, 2}, {-1, 3, 2}};
    std::vector<std::uint32_t> t1{0, 1, 2};
    std::vector<TriangleMeshView> views{{p0, t0}, {p1, t1}};
};
}  // namespace

TEST(RayTrace, HitsMissesAndBarycentrics) {
    TwoLayers s;
    RayTracer tracer(s.views);
    EXPECT_EQ(tracer.triangleCount(), 3u);
    EXPECT_EQ(tracer.triangleOffset(1), 2u);
    RayPacket packet;
    packet.count = 3;
    const float up[3] = {0, 0, 1}, down[3] = {0, 0, -1}, slant[3] = {0.6f, 0, 0.8f};
    for (int c = 0; c < 3; ++c) packet.dir[0][c] = up[c], packet.dir[1][c] = down[c], packet.dir[2][c] = slant[c];
    packet.origin[0] = -0.5f, packet.origin[1] = -0.5f, packet.origin[2] = 0;
    RayHit hit[RayPacket::kSize];
    tracer.intersect(packet, {}, hit);
    ASSERT_TRUE(hit[0].hit);
    EXPECT_EQ(hit[0].geometry, 0u);
    EXPECT_EQ(hit[0].triangle, 0u);
    EXPECT_NEAR(hit[0].t, 1.0, 1e-6);
    // (-0.5, -0.5) = (1-u-v)(-1,-1) + u(1,-1) + v(-1,1): u = v = 0.25.
    EXPECT_NEAR(hit[0].u, 0.25, 1e-6);
    EXPECT_NEAR(hit[0].v, 0.25, 1e-6);
    EXPECT_FALSE(hit[1].hit);
    ASSERT_TRUE(hit[2].hit);
    EXPECT_NEAR(hit[2].t, 1.25, 1e-6);
    bool blocked[RayPacket::kSize];
    tracer.occluded(packet, {}, blocked);
    EXPECT_TRUE(blocked[0]);
    EXPECT_FALSE(blocked[1]);
    EXPECT_TRUE(blocked[2]);
}

// Excluded triangles (global ids, sorted) are invisible to that query only:
// excluding the lower layer's triangle 0 reveals the upper layer.
TEST(RayTrace, ExcludedTrianglesAreIgnored) {
    TwoLayers s;
    RayTracer tracer(s.views);
    RayPacket packet;
    packet.count = 1;
    packet.dir[0][2] = 1;
    packet.origin[0] = -0.5f, packet.origin[1] = -0.5f;
    RayHit hit[RayPacket::kSize];
    const std::vector<std::uint32_t> lower{0};
    tracer.intersect(packet, lower, hit);
    ASSERT_TRUE(hit[0].hit);
    EXPECT_EQ(hit[0].geometry, 1u);
    EXPECT_NEAR(hit[0].t, 2.0, 1e-6);
    const std::vector<std::uint32_t> both{0, 2};
    tracer.intersect(packet, both, hit);
    EXPECT_FALSE(hit[0].hit);
    bool blocked[RayPacket::kSize];
    tracer.occluded(packet, both, blocked);
    EXPECT_FALSE(blocked[0]);
    tracer.occluded(packet, {}, blocked);
    EXPECT_TRUE(blocked[0]);
}

// Empty meshes keep their geometry id (nothing to hit); an empty scene
// hits nothing.
TEST(RayTrace, EmptyMeshes) {
    TwoLayers s;
    std::vector<TriangleMeshView> views{{}, s.views[1]};
    RayTracer tracer(views);
    EXPECT_EQ(tracer.triangleOffset(1), 0u);
    RayPacket packet;
    packet.count = 1;
    packet.dir[0][2] = 1;
    RayHit hit[RayPacket::kSize];
    tracer.intersect(packet, {}, hit);
    ASSERT_TRUE(hit[0].hit);
    EXPECT_EQ(hit[0].geometry, 1u);
    RayTracer none(std::span<const TriangleMeshView>{});
    none.intersect(packet, {}, hit);
    EXPECT_FALSE(hit[0].hit);
}

// Rays given as a list: the same hits as packets, exclusion lists, and tnear
// (hits nearer than tnear are skipped: the lower layer at t = 1 is passed
// with tnear 1.5, not with tnear 0.5).
TEST(RayTrace, RayListsExclusionAndTnear) {
    TwoLayers s;
    RayTracer tracer(s.views);
    const float origin[3] = {-0.5f, -0.5f, 0};
    const std::vector<std::array<float, 3>> dirs{{0, 0, 1}, {0, 0, -1}, {0.6f, 0, 0.8f}};
    RayHit hit[3];
    bool blocked[3];
    tracer.intersect(origin, dirs, {}, hit);
    tracer.occluded(origin, dirs, {}, blocked);
    EXPECT_TRUE(hit[0].hit && blocked[0]);
    EXPECT_EQ(hit[0].geometry, 0u);
    EXPECT_NEAR(hit[0].t, 1.0, 1e-6);
    EXPECT_FALSE(hit[1].hit || blocked[1]);
    EXPECT_TRUE(hit[2].hit && blocked[2]);
    EXPECT_NEAR(hit[2].t, 1.25, 1e-6);

    const std::vector<std::uint32_t> lower{0};
    tracer.intersect(origin, std::span(dirs).first(1), lower, hit);
    ASSERT_TRUE(hit[0].hit);
    EXPECT_EQ(hit[0].geometry, 1u);
    EXPECT_NEAR(hit[0].t, 2.0, 1e-6);

    tracer.intersect(origin, std::span(dirs).first(1), {}, hit, 1.5f);
    ASSERT_TRUE(hit[0].hit);
    EXPECT_EQ(hit[0].geometry, 1u);
    EXPECT_NEAR(hit[0].t, 2.0, 1e-6);
    tracer.intersect(origin, std::span(dirs).first(1), {}, hit, 0.5f);
    ASSERT_TRUE(hit[0].hit);
    EXPECT_EQ(hit[0].geometry, 0u);
    tracer.occluded(origin, std::span(dirs).first(1), {}, blocked, 2.5f);
    EXPECT_FALSE(blocked[0]);
    tracer.occluded(origin, std::span(dirs).first(1), {}, blocked, 1.5f);
    EXPECT_TRUE(blocked[0]);
    const std::vector<std::uint32_t> both{0, 2};
    tracer.occluded(origin, std::span(dirs).first(1), both, blocked);
    EXPECT_FALSE(blocked[0]);
}

// Watertightness: rays from inside a closed mesh aimed exactly at points on
// its edges (where neighbouring triangles meet) never escape. A UV sphere of
// 40 x 80 quads, rays from 5 interior points at 3 points of every edge. Fails
// without RTC_SCENE_FLAG_ROBUST: 17,975 of the 280,400 rays escaped.
// (Rays aimed exactly at a vertex are left out: even robust Embree lets
// 56 of 16,010 through, its known limitation, embree/embree#387.)
TEST(RayTrace, RaysAtTheEdgesOfAClosedMeshNeverEscape) {
    const int stacks = 40, slices = 80;
    std::vector<Float3> p;
    std::vector<std::uint32_t> t;
    p.push_back({0, 1, 0});
    for (int i = 1; i < stacks; ++i)
        for (int j = 0; j < slices; ++j) {
            const double th = std::numbers::pi * i / stacks, ph = 2 * std::numbers::pi * j / slices;
            p.push_back({float(std::sin(th) * std::cos(ph)), float(std::cos(th)), float(std::sin(th) * std::sin(ph))});
        }
    p.push_back({0, -1, 0});
    auto ring = [&](int i, int j) { return std::uint32_t(1 + (i - 1) * slices + (j % slices)); };
    const std::uint32_t south = std::uint32_t(p.size() - 1);
    for (int j = 0; j < slices; ++j) {
        t.insert(t.end(), {0, ring(1, j + 1), ring(1, j)});
        t.insert(t.end(), {south, ring(stacks - 1, j), ring(stacks - 1, j + 1)});
        for (int i = 1; i < stacks - 1; ++i)
            t.insert(t.end(), {ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)});
    }
    const std::vector<TriangleMeshView> views{{p, t}};
    RayTracer tracer(views);
    const float origins[5][3] = {{0, 0, 0}, {0.3f, 0.1f, -0.2f}, {-0.5f, 0.4f, 0.1f}, {0.01f, -0.7f, 0.02f}, {0.2f, 0.2f, 0.6f}};
    std::size_t escaped = 0, rays = 0;
    for (const auto& o : origins) {
        std::vector<std::array<float, 3>> dirs;
        auto aim = [&](const Float3& q) {
            const double d[3] = {q[0] - o[0], q[1] - o[1], q[2] - o[2]};
            const double l = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            dirs.push_back({float(d[0] / l), float(d[1] / l), float(d[2] / l)});
        };
        for (std::size_t k = 0; k < t.size(); k += 3)
            for (int e = 0; e < 3; ++e) {
                const Float3 &a = p[t[k + e]], &b = p[t[k + (e + 1) % 3]];
                for (float w : {0.5f, 0.25f, 0.125f}) aim({a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2])});
            }
        std::unique_ptr<bool[]> blocked(new bool[dirs.size()]);
        tracer.occluded(o, dirs, {}, blocked.get());
        for (std::size_t k = 0; k < dirs.size(); ++k) escaped += !blocked[k];
        rays += dirs.size();
    }
    EXPECT_EQ(escaped, 0u) << "of " << rays << " rays";
}
