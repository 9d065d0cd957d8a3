// Visibility and closest hits against a set of triangle meshes, through
// Embree 3 (robust traversal, watertight along shared edges; BVH built once, queried from
// any number of threads).
//
// Geometry g of the tracer is meshes[g]; its triangle t has the global id
// triangleOffset(g) + t. A query may exclude a list of global triangle ids:
// hits on them are ignored (the triangles around a ray's origin, so rays
// from a vertex never hit the faces that meet there, at any scene scale).
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "shbake/core/math.h"

namespace shbake {

struct TriangleMeshView {
    std::span<const Float3> positions;
    std::span<const std::uint32_t> triangles;  // 3 indices each, into positions
};

struct RayHit {
    bool hit = false;
    std::uint32_t geometry = 0, triangle = 0;  // the mesh and its triangle
    float u = 0, v = 0;                        // barycentrics: point = (1-u-v) v0 + u v1 + v v2
    float t = 0;                               // distance along the (unit) direction
};

// Up to 16 rays from one origin, with unit directions (traced one by one:
// the packet only groups them).
struct RayPacket {
    static constexpr int kSize = 16;
    float origin[3] = {0, 0, 0};
    float dir[kSize][3] = {};
    int count = 0;
};

class RayTracer {
public:
    // Builds the BVH (Embree's medium-quality builder, robust traversal). Throws Error("", ...)
    // when Embree cannot start.
    explicit RayTracer(std::span<const TriangleMeshView> meshes);
    ~RayTracer();
    RayTracer(const RayTracer&) = delete;
    RayTracer& operator=(const RayTracer&) = delete;

    std::uint32_t triangleOffset(std::uint32_t geometry) const { return offsets_[geometry]; }
    std::uint32_t triangleCount() const { return offsets_.back(); }

    // Whether each ray from `origin` along the unit dirs[i] hits a triangle
    // not in `excluded` (sorted ascending; may be empty) at a distance beyond
    // tnear (0: any hit in front of the origin), into out[i]. Streams of
    // single rays (rtcOccluded1M, incoherent): bench_prt measures 16-wide
    // packets slower for hemisphere rays.
    void occluded(const float origin[3], std::span<const std::array<float, 3>> dirs,
                  std::span<const std::uint32_t> excluded, bool* out, float tnear = 0) const;
    // The closest such hit of each ray (rtcIntersect1 per ray).
    void intersect(const float origin[3], std::span<const std::array<float, 3>> dirs,
                   std::span<const std::uint32_t> excluded, RayHit* out, float tnear = 0) const;
    // The same for a packet's rays.
    void occluded(const RayPacket& rays, std::span<const std::uint32_t> excluded, bool out[RayPacket::kSize]) const;
    void intersect(const RayPacket& rays, std::span<const std::uint32_t> excluded, RayHit out[RayPacket::kSize]) const;
    // The closest such hit of one ray with its own origin (the bounces of
    // interreflection, whose rays share no origin).
    RayHit intersect1(const float origin[3], const float dir[3], std::span<const std::uint32_t> excluded) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    std::vector<std::uint32_t> offsets_;  // geometry → first global triangle id; back() = total
};

}  // namespace shbake
