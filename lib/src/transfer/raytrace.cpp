#include "shbake/transfer/raytrace.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>

#include <embree3/rtcore.h>

#include "shbake/core/error.h"

namespace shbake {

namespace {

// Embree's intersection context extended with the query's exclusion list;
// the context filter (RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION) rejects hits
// on excluded triangles.
struct FilterContext {
    RTCIntersectContext rtc;
    const std::uint32_t* excluded;
    std::size_t count;
    const std::uint32_t* offsets;
};

void excludeFilter(const RTCFilterFunctionNArguments* args) {
    const auto* ctx = reinterpret_cast<const FilterContext*>(args->context);
    for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] != -1) continue;
        const std::uint32_t id = ctx->offsets[RTCHitN_geomID(args->hit, args->N, i)] + RTCHitN_primID(args->hit, args->N, i);
        if (std::binary_search(ctx->excluded, ctx->excluded + ctx->count, id)) args->valid[i] = 0;
    }
}

void initContext(FilterContext& ctx, std::span<const std::uint32_t> excluded, const std::uint32_t* offsets) {
    rtcInitIntersectContext(&ctx.rtc);
    ctx.rtc.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;  // hemisphere rays: incoherent
    ctx.rtc.filter = excluded.empty() ? nullptr : &excludeFilter;
    ctx.excluded = excluded.data();
    ctx.count = excluded.size();
    ctx.offsets = offsets;
}

void fillRay(const float origin[3], const std::array<float, 3>& dir, float tnear, RTCRay& r) {
    r.org_x = origin[0], r.org_y = origin[1], r.org_z = origin[2];
    r.dir_x = dir[0], r.dir_y = dir[1], r.dir_z = dir[2];
    r.tnear = tnear;
    r.tfar = std::numeric_limits<float>::infinity();
    r.time = 0.0f;
    r.mask = 0xFFFFFFFFu;
    r.id = 0;
    r.flags = 0;
}

std::array<std::array<float, 3>, RayPacket::kSize> packetDirections(const RayPacket& p) {
    std::array<std::array<float, 3>, RayPacket::kSize> d;
    for (int i = 0; i < p.count; ++i) d[i] = {p.dir[i][0], p.dir[i][1], p.dir[i][2]};
    return d;
}

}  // namespace

struct RayTracer::Impl {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    ~Impl() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }
};

RayTracer::RayTracer(std::span<const TriangleMeshView> meshes) : impl_(std::make_unique<Impl>()) {
    offsets_.push_back(0);
    for (const TriangleMeshView& m : meshes) {
        const std::uint64_t total = std::uint64_t(offsets_.back()) + m.triangles.size() / 3;
        if (total > std::numeric_limits<std::uint32_t>::max() / 2) throw Error("", "more than 2^31 triangles");
        offsets_.push_back(std::uint32_t(total));
    }
    impl_->device = rtcNewDevice(nullptr);
    if (!impl_->device) throw Error("", "cannot start Embree (error " + std::to_string(int(rtcGetDeviceError(nullptr))) + ")");
    impl_->scene = rtcNewScene(impl_->device);
    rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
    // Robust traversal: without it rays through shared edges leak (the
    // watertightness test: 17,975 of 280,400). Medium build quality: the
    // high-quality BVH took 4x the build time for no faster tracing
    // (bench_prt).
    rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_MEDIUM);
    for (std::size_t g = 0; g < meshes.size(); ++g) {
        const TriangleMeshView& m = meshes[g];
        if (m.triangles.empty()) continue;
        RTCGeometry geom = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
        // Embree's own buffers: aligned, and padded so the last vertex can be
        // read as 16 bytes.
        auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                              3 * sizeof(float), m.positions.size()));
        auto* t = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                      3 * sizeof(std::uint32_t), m.triangles.size() / 3));
        if (!v || !t) {
            rtcReleaseGeometry(geom);
            throw Error("", "Embree cannot allocate the geometry (error " +
                                std::to_string(int(rtcGetDeviceError(impl_->device))) + ")");
        }
        std::memcpy(v, m.positions.data(), m.positions.size() * sizeof(Float3));
        std::memcpy(t, m.triangles.data(), m.triangles.size() * sizeof(std::uint32_t));
        rtcCommitGeometry(geom);
        rtcAttachGeometryByID(impl_->scene, geom, unsigned(g));
        rtcReleaseGeometry(geom);
    }
    rtcCommitScene(impl_->scene);
    if (const RTCError e = rtcGetDeviceError(impl_->device); e != RTC_ERROR_NONE)
        throw Error("", "Embree cannot build the scene (error " + std::to_string(int(e)) + ")");
}

RayTracer::~RayTracer() = default;


void RayTracer::occluded(const float origin[3], std::span<const std::array<float, 3>> dirs,
                         std::span<const std::uint32_t> excluded, bool* out, float tnear) const {
    FilterContext ctx;
    initContext(ctx, excluded, offsets_.data());
    constexpr std::size_t kStream = 64;
    RTCRay r[kStream];
    for (std::size_t i0 = 0; i0 < dirs.size(); i0 += kStream) {
        const std::size_t count = std::min(kStream, dirs.size() - i0);
        for (std::size_t i = 0; i < count; ++i) fillRay(origin, dirs[i0 + i], tnear, r[i]);
        rtcOccluded1M(impl_->scene, &ctx.rtc, r, unsigned(count), sizeof(RTCRay));
        for (std::size_t i = 0; i < count; ++i) out[i0 + i] = r[i].tfar < 0;  // an occluded ray has tfar = -inf
    }
}

void RayTracer::intersect(const float origin[3], std::span<const std::array<float, 3>> dirs,
                          std::span<const std::uint32_t> excluded, RayHit* out, float tnear) const {
    FilterContext ctx;
    initContext(ctx, excluded, offsets_.data());
    for (std::size_t i = 0; i < dirs.size(); ++i) {
        RTCRayHit rh;
        fillRay(origin, dirs[i], tnear, rh.ray);
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(impl_->scene, &ctx.rtc, &rh);
        RayHit& h = out[i];
        h.hit = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
        h.geometry = h.hit ? rh.hit.geomID : 0;
        h.triangle = h.hit ? rh.hit.primID : 0;
        h.u = rh.hit.u, h.v = rh.hit.v;
        h.t = rh.ray.tfar;
    }
}

void RayTracer::occluded(const RayPacket& rays, std::span<const std::uint32_t> excluded, bool out[RayPacket::kSize]) const {
    const auto dirs = packetDirections(rays);
    occluded(rays.origin, std::span(dirs.data(), std::size_t(rays.count)), excluded, out);
}

void RayTracer::intersect(const RayPacket& rays, std::span<const std::uint32_t> excluded, RayHit out[RayPacket::kSize]) const {
    const auto dirs = packetDirections(rays);
    intersect(rays.origin, std::span(dirs.data(), std::size_t(rays.count)), excluded, out);
}

RayHit RayTracer::intersect1(const float origin[3], const float dir[3], std::span<const std::uint32_t> excluded) const {
    FilterContext ctx;
    initContext(ctx, excluded, offsets_.data());
    ctx.rtc.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    RTCRayHit rh;
    rh.ray.org_x = origin[0], rh.ray.org_y = origin[1], rh.ray.org_z = origin[2];
    rh.ray.dir_x = dir[0], rh.ray.dir_y = dir[1], rh.ray.dir_z = dir[2];
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene, &ctx.rtc, &rh);
    RayHit h;
    h.hit = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    h.geometry = h.hit ? rh.hit.geomID : 0;
    h.triangle = h.hit ? rh.hit.primID : 0;
    h.u = rh.hit.u, h.v = rh.hit.v;
    h.t = rh.ray.tfar;
    return h;
}

}  // namespace shbake
