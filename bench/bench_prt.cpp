// bench_prt: the speed of `shbake prt`'s ray tracing, not pass/fail.
//  1. Plain Embree: the bake's rays (same vertices, the bake's cosine
//     directions, generated beforehand) from each vertex pushed off along its
//     normal by an epsilon, in a scene of default flags and build quality:
//     rtcOccluded1, rtcOccluded16 and rtcOccluded1M, medians of 3. Rates
//     are rays per CPU second of the process (or of the shbake child):
//     steady when other work shares the cores, unlike wall time. The
//     reference rate of the goal. Also the tracer's own scene (robust,
//     high-quality BVH): build times and rtcOccluded1 rates.
//  2. The shadowed bake, the library's own computeTransfer (lmax 4, 256
//     rays) on the tracer built above: trace-only rays per CPU second and
//     its ratio to plain rtcOccluded1 (goal >= 0.8x); the same for the
//     shadowed glossy bake (computeGlossyTransfer, issue 15), also against
//     plain rtcOccluded1 on the glossy bake's own rays (uniform over the
//     hemisphere, glossyRayDirections).
//  3. The whole process: `shbake prt --transfer shadowed --lmax 4 --rays 256`
//     on the scene written as a .glb (load, BVH, trace, write), rays per CPU
//     second of the child and its ratio to plain rtcOccluded1, medians of 3;
//     with a second shbake binary (a baseline build), both alternately in
//     the same run; and its peak memory (the child's ru_maxrss). The same
//     for the shadowed glossy bake, `--brdf phong=32` (a 25 x 25 matrix a
//     vertex written). A summary line puts 1-3 side by side.
//  4. Interreflection: the time per bounce (the bounce time over their number)
//     relative to the shadowed pass (goal <= 1x).
//  5. bench_prt --texel [S]: a per-texel bake (texel.h) of the plane on an
//     S × S atlas (default 1024²) with the bumpy sphere blocking: texel
//     sampling time, computeTransfer's rays per CPU second against plain
//     rtcOccluded1 on the same rays in the same run (goal >= 0.8x), the
//     output's quantisation and PNG encoding time, and the peak memory.
// Usage: bench_prt [vertices-scale [baseline-shbake]]   (default 1: ~45K vertices)
//        bench_prt glossy [vertices-scale [baseline-shbake]]
//                          (plain rtcOccluded1 and the glossy rows of 2-3 alone)
//        bench_prt bounces [vertices-scale]              (part 4 alone)
//        bench_prt --texel [S]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <numbers>
#include <string>

#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <nlohmann/json.hpp>

#include "shbake/core/sh.h"
#include "shbake/transfer/transfer.h"
#include "shbake/transfer/glossy_transfer.h"
#include "shbake/transfer/texel.h"
#include "bench_common.h"

using namespace shbake;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
// CPU seconds of this process (all threads): the rates below are rays per
// CPU second, steady on a shared machine where wall time is not (the shbake
// runs': bench::runChild()).
double cpuNow() {
    timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

ScenePrimitive sphere(double cy, double r, int stacks, int slices) {
    ScenePrimitive p;
    p.nodeName = "sphere";
    const double pi = std::numbers::pi;
    for (int i = 0; i <= stacks; ++i)
        for (int j = 0; j <= slices; ++j) {
            const double th = pi * i / stacks, ph = 2 * pi * j / slices;
            // A bumpy sphere, so it shadows itself.
            const double bump = 1 + 0.08 * std::sin(7 * th) * std::sin(5 * ph);
            const double n[3] = {std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)};
            p.positions.push_back({float(r * bump * n[0]), float(cy + r * bump * n[1]), float(r * bump * n[2])});
        }
    for (int i = 0; i < stacks; ++i)
        for (int j = 0; j < slices; ++j) {
            const std::uint32_t a = i * (slices + 1) + j, b = a + 1, c = a + slices + 1, d = c + 1;
            p.triangles.insert(p.triangles.end(), {a, b, c, b, d, c});
        }
    // Angle-weighted normals are the library's job; a bench only needs unit
    // normals roughly outward.
    p.normals.resize(p.positions.size());
    for (std::size_t v = 0; v < p.positions.size(); ++v) {
        const double x = p.positions[v][0], y = p.positions[v][1] - cy, z = p.positions[v][2];
        const double l = std::sqrt(x * x + y * y + z * z);
        p.normals[v] = {float(x / l), float(y / l), float(z / l)};
    }
    return p;
}

ScenePrimitive plane(int n, double half) {
    ScenePrimitive p;
    p.nodeName = "plane";
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
            p.positions.push_back({float(-half + 2 * half * j / n), 0, float(-half + 2 * half * i / n)});
            p.normals.push_back({0, 1, 0});
        }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const std::uint32_t a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
            p.triangles.insert(p.triangles.end(), {a, c, b, b, c, d});
        }
    for (auto& c : p.baseColorFactor) c = 0.7f;
    return p;
}


double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}
double medianOf3(const std::function<double()>& f) { return median({f(), f(), f()}); }

// The scene as a .glb of its own (positions, normals, triangles, base
// colours), for `shbake prt` to load.
void writeGlb(const Scene& scene, const std::string& path) {
    std::string bin;
    auto put = [&](const void* data, std::size_t bytes) {
        const std::size_t at = bin.size();
        bin.append(static_cast<const char*>(data), bytes);
        bin.resize((bin.size() + 3) / 4 * 4, '\0');
        return at;
    };
    nlohmann::json j, views = nlohmann::json::array(), accessors = nlohmann::json::array();
    nlohmann::json meshes = nlohmann::json::array(), nodes = nlohmann::json::array(), materials = nlohmann::json::array();
    for (const ScenePrimitive& p : scene.primitives) {
        float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
        for (const Float3& v : p.positions)
            for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], v[c]), hi[c] = std::max(hi[c], v[c]);
        const std::size_t a = accessors.size();
        auto view = [&](const void* data, std::size_t bytes, int target) {
            views.push_back({{"buffer", 0}, {"byteOffset", put(data, bytes)}, {"byteLength", bytes}, {"target", target}});
            return views.size() - 1;
        };
        accessors.push_back({{"bufferView", view(p.positions.data(), p.positions.size() * 12, 34962)}, {"componentType", 5126},
                             {"count", p.positions.size()}, {"type", "VEC3"}, {"min", lo}, {"max", hi}});
        accessors.push_back({{"bufferView", view(p.normals.data(), p.normals.size() * 12, 34962)}, {"componentType", 5126},
                             {"count", p.normals.size()}, {"type", "VEC3"}});
        accessors.push_back({{"bufferView", view(p.triangles.data(), p.triangles.size() * 4, 34963)}, {"componentType", 5125},
                             {"count", p.triangles.size()}, {"type", "SCALAR"}});
        materials.push_back({{"pbrMetallicRoughness", {{"baseColorFactor", p.baseColorFactor}, {"metallicFactor", 0}}}});
        meshes.push_back({{"primitives", {{{"attributes", {{"POSITION", a}, {"NORMAL", a + 1}}}, {"indices", a + 2},
                                            {"material", materials.size() - 1}}}}});
        nodes.push_back({{"name", p.nodeName}, {"mesh", meshes.size() - 1}});
    }
    nlohmann::json roots = nlohmann::json::array();
    for (std::size_t n = 0; n < nodes.size(); ++n) roots.push_back(n);
    j["asset"] = {{"version", "2.0"}};
    j["scene"] = 0;
    j["scenes"] = {{{"nodes", roots}}};
    j["nodes"] = nodes, j["meshes"] = meshes, j["materials"] = materials;
    j["accessors"] = accessors, j["bufferViews"] = views;
    j["buffers"] = {{{"byteLength", bin.size()}}};
    std::string js = j.dump();
    js.resize((js.size() + 3) / 4 * 4, ' ');
    std::ofstream f(path, std::ios::binary);
    auto u32 = [&](std::uint32_t v) { f.write(reinterpret_cast<const char*>(&v), 4); };
    u32(0x46546C67), u32(2), u32(std::uint32_t(12 + 8 + js.size() + 8 + bin.size()));
    u32(std::uint32_t(js.size())), u32(0x4E4F534A), f.write(js.data(), std::streamsize(js.size()));
    u32(std::uint32_t(bin.size())), u32(0x004E4942), f.write(bin.data(), std::streamsize(bin.size()));
}

// A scene of Embree's own, as a plain user would build it.
struct PlainScene {
    RTCDevice device;
    RTCScene scene;
    double buildSeconds;
    PlainScene(std::span<const TriangleMeshView> views, RTCSceneFlags flags, RTCBuildQuality quality) {
        device = rtcNewDevice(nullptr);
        const double t0 = now();
        scene = rtcNewScene(device);
        rtcSetSceneFlags(scene, flags);
        rtcSetSceneBuildQuality(scene, quality);
        for (const TriangleMeshView& m : views) {
            RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
            void* v = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, m.positions.size());
            void* t = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, m.triangles.size() / 3);
            std::memcpy(v, m.positions.data(), m.positions.size() * 12);
            std::memcpy(t, m.triangles.data(), m.triangles.size() * 4);
            rtcCommitGeometry(g);
            rtcAttachGeometry(scene, g);
            rtcReleaseGeometry(g);
        }
        rtcCommitScene(scene);
        buildSeconds = now() - t0;
    }
    ~PlainScene() {
        rtcReleaseScene(scene);
        rtcReleaseDevice(device);
    }
};

// The bake's rays, generated beforehand: origins (vertex + eps * normal)
// and the bake's unit directions (rayFrame and its direction set, as
// computeTransfer traces them).
struct PlainRays {
    std::vector<Float3> origins;
    std::vector<std::array<float, 3>> dirs;  // S * N
    std::size_t S = 0, N = 0;
};
PlainRays plainRays(const SampleSet& samples, const TransferSettings& s, double eps) {
    PlainRays r;
    r.S = samples.size(), r.N = std::size_t(s.rays);
    r.origins.resize(r.S);
    r.dirs.resize(r.S * r.N);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, r.S, 64), [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<double> x(r.N), y(r.N), z(r.N);
        for (std::size_t i = range.begin(); i < range.end(); ++i) {
            for (int c = 0; c < 3; ++c) r.origins[i][c] = float(samples.positions[i][c] + eps * samples.normals[i][c]);
            const RayFrame f = rayFrame(s.seed, r.S, i, samples.normals[i]);
            const Mat3 m = f.frame.matrix();
            cosineHemisphereSamples(s.sequence, directionSetSeed(s.seed, f.set), 0, std::uint32_t(r.N), x.data(), y.data(),
                                    z.data());
            for (std::size_t j = 0; j < r.N; ++j)
                for (int c = 0; c < 3; ++c) r.dirs[i * r.N + j][c] = float(m[c][0] * x[j] + m[c][1] * y[j] + m[c][2] * z[j]);
        }
    });
    return r;
}

// The glossy bake's rays (glossyRayDirections: uniform over the
// hemisphere, a sequence per vertex) from the same origins.
PlainRays glossyPlainRays(const SampleSet& samples, const TransferSettings& s, double eps) {
    PlainRays r = plainRays(samples, s, eps);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, r.S, 64), [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<double> x(r.N), y(r.N), z(r.N);
        for (std::size_t i = range.begin(); i < range.end(); ++i) {
            glossyRayDirections(s, r.S, i, samples.normals[i], x.data(), y.data(), z.data());
            for (std::size_t j = 0; j < r.N; ++j) r.dirs[i * r.N + j] = {float(x[j]), float(y[j]), float(z[j])};
        }
    });
    return r;
}

enum class PlainCall { One, Sixteen, OneM };
// Seconds to trace all rays with plain calls, and the hit count.
std::pair<double, std::uint64_t> tracePlain(RTCScene rtc, const PlainRays& r, PlainCall call) {
    std::atomic<std::uint64_t> hits{0};
    const double start = cpuNow();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, r.S, 8), [&](const tbb::blocked_range<std::size_t>& range) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        ctx.flags = call == PlainCall::Sixteen ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
        std::uint64_t h = 0;
        std::vector<RTCRay> stream(call == PlainCall::OneM ? r.N : 0);
        for (std::size_t i = range.begin(); i < range.end(); ++i) {
            const Float3& o = r.origins[i];
            auto fill = [&](RTCRay& ray, std::size_t j) {
                const auto& d = r.dirs[i * r.N + j];
                ray.org_x = o[0], ray.org_y = o[1], ray.org_z = o[2];
                ray.dir_x = d[0], ray.dir_y = d[1], ray.dir_z = d[2];
                ray.tnear = 0, ray.tfar = INFINITY, ray.mask = 0xFFFFFFFFu, ray.time = 0, ray.id = 0, ray.flags = 0;
            };
            if (call == PlainCall::One) {
                for (std::size_t j = 0; j < r.N; ++j) {
                    RTCRay ray;
                    fill(ray, j);
                    rtcOccluded1(rtc, &ctx, &ray);
                    h += ray.tfar < 0;
                }
            } else if (call == PlainCall::OneM) {
                for (std::size_t j = 0; j < r.N; ++j) fill(stream[j], j);
                rtcOccluded1M(rtc, &ctx, stream.data(), unsigned(r.N), sizeof(RTCRay));
                for (const RTCRay& ray : stream) h += ray.tfar < 0;
            } else {
                for (std::size_t j0 = 0; j0 < r.N; j0 += 16) {
                    alignas(64) RTCRay16 ray;
                    alignas(64) int valid[16];
                    for (int k = 0; k < 16; ++k) {
                        const std::size_t j = std::min(j0 + k, r.N - 1);
                        valid[k] = j0 + k < r.N ? -1 : 0;
                        RTCRay one;
                        fill(one, j);
                        ray.org_x[k] = one.org_x, ray.org_y[k] = one.org_y, ray.org_z[k] = one.org_z;
                        ray.dir_x[k] = one.dir_x, ray.dir_y[k] = one.dir_y, ray.dir_z[k] = one.dir_z;
                        ray.tnear[k] = 0, ray.tfar[k] = INFINITY, ray.mask[k] = 0xFFFFFFFFu;
                        ray.time[k] = 0, ray.id[k] = 0, ray.flags[k] = 0;
                    }
                    rtcOccluded16(valid, rtc, &ctx, &ray);
                    for (int k = 0; k < 16; ++k) h += valid[k] && ray.tfar[k] < 0;
                }
            }
        }
        hits += h;
    });
    return {cpuNow() - start, hits.load()};
}

// Seconds for the same rays through RayTracer::occluded, one list per
// vertex with the vertex's exclusion list.
double traceTracerLists(const RayTracer& tracer, const PlainRays& r, const SampleSet& samples) {
    const double start = cpuNow();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, r.S, 8), [&](const tbb::blocked_range<std::size_t>& range) {
        std::unique_ptr<bool[]> blocked(new bool[r.N]);
        for (std::size_t i = range.begin(); i < range.end(); ++i)
            tracer.occluded(r.origins[i].data(), std::span(&r.dirs[i * r.N], r.N), samples.excludedOf(i), blocked.get());
    });
    return cpuNow() - start;
}

// Plain rtcOccluded1 on a scene of default flags and build quality: rays
// per CPU second, median of 3; the hit fraction into *hitFraction.
double plainOneRate(std::span<const TriangleMeshView> views, const PlainRays& rays, double* hitFraction) {
    PlainScene plain(views, RTC_SCENE_FLAG_NONE, RTC_BUILD_QUALITY_MEDIUM);
    const double n = double(rays.S * rays.N);
    std::uint64_t hits = 0;
    const double rate = medianOf3([&] {
        const auto [t, h] = tracePlain(plain.scene, rays, PlainCall::One);
        hits = h;
        return n / t;
    });
    *hitFraction = double(hits) / n;
    return rate;
}

// Section 1; returns plain rtcOccluded1's median rays/s.
double benchPlain(std::span<const TriangleMeshView> views, const RayTracer& tracer, const SampleSet& samples,
                  const TransferSettings& s) {
    const PlainRays rays = plainRays(samples, s, 1e-4);  // eps: 1e-4 of the unit sphere, ~0.5% of an edge
    const double n = double(rays.S * rays.N);
    PlainScene plain(views, RTC_SCENE_FLAG_NONE, RTC_BUILD_QUALITY_MEDIUM);
    PlainScene high(views, RTC_SCENE_FLAG_NONE, RTC_BUILD_QUALITY_HIGH);
    PlainScene robust(views, RTC_SCENE_FLAG_ROBUST, RTC_BUILD_QUALITY_MEDIUM);
    // The tracer's own flags and quality (raytrace.cpp), built here: the
    // tracer does not hand out its Embree scene.
    PlainScene tracerLike(views, RTCSceneFlags(RTC_SCENE_FLAG_ROBUST | RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION),
                          RTC_BUILD_QUALITY_MEDIUM);
    std::printf("BVH build: default flags, medium quality %.3f s; high quality %.3f s; robust, medium %.3f s\n",
                plain.buildSeconds, high.buildSeconds, robust.buildSeconds);
    std::uint64_t hits = 0;
    auto rate = [&](RTCScene rtc, PlainCall call) {
        return medianOf3([&] {
            const auto [t, h] = tracePlain(rtc, rays, call);
            hits = h;
            return n / t;
        });
    };
    const double one = rate(plain.scene, PlainCall::One), sixteen = rate(plain.scene, PlainCall::Sixteen);
    const double oneM = rate(plain.scene, PlainCall::OneM);
    std::printf("plain, default scene, epsilon offset (%.1f%% hit): rtcOccluded1 %.2f, rtcOccluded16 %.2f, rtcOccluded1M "
                "%.2f Mrays/CPU-s\n", 100.0 * double(hits) / n, one / 1e6, sixteen / 1e6, oneM / 1e6);
    const double highOne = rate(high.scene, PlainCall::One), robustOne = rate(robust.scene, PlainCall::One);
    const double tracerOne = rate(tracerLike.scene, PlainCall::One);
    const double robustOneM = rate(robust.scene, PlainCall::OneM);
    const double lists = medianOf3([&] { return n / traceTracerLists(tracer, rays, samples); });
    std::printf("rtcOccluded1 on a high-quality BVH %.2f, a robust one %.2f (rtcOccluded1M %.2f), the tracer's (robust, "
                "context filter flag) %.2f; RayTracer::occluded ray lists with exclusion %.2f Mrays/CPU-s\n",
                highOne / 1e6, robustOne / 1e6, robustOneM / 1e6, tracerOne / 1e6, lists / 1e6);
    return one;
}

// Section 3: `shbake prt ARGS --lmax 4 --rays 256`, medians of 3
// (alternating binaries); returns shbake's rays per CPU second.
double benchWholeProcess(const Scene& scene, std::size_t vertices, double plainOne, const char* baseline, const std::string& args,
                         const char* what) {
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("bench_prt-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    const std::string in = (dir / "scene.glb").string(), out = (dir / "out.glb").string();
    writeGlb(scene, in);
    std::vector<std::pair<std::string, std::string>> bins{{"shbake", SHBAKE_BIN}};
    if (baseline) bins.push_back({"baseline", baseline});
    std::vector<std::vector<double>> times(bins.size()), cpu(bins.size()), peak(bins.size());
    for (int rep = 0; rep < 3; ++rep)
        for (std::size_t b = 0; b < bins.size(); ++b) {
            const bench::ChildRun run = bench::runChild("'" + bins[b].second + "' prt " + args + " --lmax 4 --rays 256 -o '" + out + "' '" + in +
                                          "' > /dev/null 2> '" + (dir / "stderr").string() + "'");
            if (run.status != 0) {
                std::fprintf(stderr, "bench_prt: %s prt %s failed (see %s)\n", bins[b].second.c_str(), args.c_str(),
                             (dir / "stderr").string().c_str());
                std::exit(1);
            }
            times[b].push_back(run.wall);
            cpu[b].push_back(run.cpu);
            peak[b].push_back(run.peakMB);
        }
    const double rays = double(vertices) * 256;
    for (std::size_t b = 0; b < bins.size(); ++b)
        std::printf("whole process, %s (%s prt %s --lmax 4 --rays 256): %.3f s wall, %.3f CPU s: %.2f Mrays/CPU-s, %.2fx plain "
                    "rtcOccluded1 (goal >= 0.8x); peak memory %.0f MB\n",
                    what, bins[b].first.c_str(), args.c_str(), median(times[b]), median(cpu[b]), rays / median(cpu[b]) / 1e6,
                    rays / median(cpu[b]) / plainOne, median(peak[b]));
    std::filesystem::remove_all(dir);
    return rays / median(cpu[0]);
}

// The glossy rows of sections 2 and 3 (issue 15): computeGlossyTransfer
// against plain rtcOccluded1 on the diffuse bake's rays (`plainOne`) and on
// its own, and `shbake prt --brdf phong=32 --transfer shadowed`; returns
// the whole process's rays per CPU second.
double benchGlossy(const Scene& scene, std::span<const TriangleMeshView> views, const RayTracer& tracer, const SampleSet& samples,
                   const TransferSettings& s, double plainOne, std::size_t vertices, const char* baseline) {
    double hitFraction = 0;
    const double plainGlossyOne = plainOneRate(views, glossyPlainRays(samples, s, 1e-4), &hitFraction);  // eps as benchPlain's
    GlossyTransferResult glossy;
    const double tGlossy = medianOf3([&] {
        const double start = cpuNow();
        glossy = computeGlossyTransfer(tracer, samples, s);
        return cpuNow() - start;
    });
    const double glossyRate = double(glossy.rays) / tGlossy;
    std::printf("shadowed glossy bake (computeGlossyTransfer), lmax 4, 256 rays: %.3f CPU s, %.2f Mrays/CPU-s (%.1f%% of rays "
                "hit), %.2fx plain rtcOccluded1 (goal >= 0.8x); plain rtcOccluded1 on the glossy bake's own rays (uniform "
                "hemisphere, %.1f%% hit) %.2f Mrays/CPU-s: %.2fx\n",
                tGlossy, glossyRate / 1e6, 100.0 * double(glossy.hits) / double(glossy.rays), glossyRate / plainOne,
                100.0 * hitFraction, plainGlossyOne / 1e6, glossyRate / plainGlossyOne);
    const double whole =
        benchWholeProcess(scene, vertices, plainOne, baseline, "--brdf phong=32 --transfer shadowed", "shadowed glossy");
    std::printf("glossy summary, Mrays/CPU-s: plain rtcOccluded1 %.2f (on the glossy rays %.2f); trace-only "
                "(computeGlossyTransfer) %.2f = %.2fx (%.2fx); whole process (shbake prt --brdf phong=32) %.2f = %.2fx "
                "(%.2fx) (goal >= 0.8x)\n",
                plainOne / 1e6, plainGlossyOne / 1e6, glossyRate / 1e6, glossyRate / plainOne, glossyRate / plainGlossyOne,
                whole / 1e6, whole / plainOne, whole / plainGlossyOne);
    return whole;
}

// Interreflection against the shadowed pass of the same run (issue 14 item
// 3: each bounce at most the shadowed pass's time). Bakes with a bounce
// limit of 0, 1, 2, 4 and 8: limit 0 is the hit pass (closest hits instead
// of occlusion, no bounce), and the time a bounce adds is the difference of
// successive limits over the bounces between them. Times are the process's
// CPU seconds (all threads), medians of 3, the shadowed bake measured in the
// same rounds: on a shared machine wall time mostly measures the others.
void interreflectionCost(const Scene& scene, const RayTracer& tracer, const SampleSet& samples, TransferSettings s) {
    const SceneHitShading shading(scene);
    const std::vector<int> limits{-1, 0, 1, 2, 4, 8};  // -1: the shadowed bake
    std::vector<std::vector<double>> cpu(limits.size());
    std::vector<TransferResult> last(limits.size());
    for (int round = 0; round < 3; ++round)
        for (std::size_t k = 0; k < limits.size(); ++k) {
            TransferSettings t = s;
            t.mode = limits[k] < 0 ? TransferMode::Shadowed : TransferMode::Interreflected;
            t.bounces = std::max(limits[k], 0);
            t.tolerance = 0;  // the limit alone stops the walk
            const std::clock_t c0 = std::clock();
            last[k] = computeTransfer(tracer, samples, limits[k] < 0 ? nullptr : &shading, t);
            cpu[k].push_back(double(std::clock() - c0) / CLOCKS_PER_SEC);
        }
    auto median = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        return v[v.size() / 2];
    };
    const double shadowed = median(cpu[0]);
    std::printf("interreflected (max albedo %.2f) against the shadowed bake, CPU seconds, medians of 3: shadowed %.3f s\n",
                shading.maxAlbedo(), shadowed);
    double previous = 0;
    for (std::size_t k = 1; k < limits.size(); ++k) {
        const double t = median(cpu[k]);
        const TransferResult& r = last[k];
        std::printf("  limit %d: %.3f s (%.2fx the shadowed bake), %.3f bounce rays per sample ray", limits[k], t,
                    t / shadowed, double(r.bounceRays) / double(r.rays));
        if (k > 1) {
            const double each = (t - previous) / (limits[k] - limits[k - 1]);
            std::printf("; each bounce %d..%d: %.3f s = %.3fx the shadowed bake (goal <= 1x)", limits[k - 1] + 1, limits[k],
                        each, each / shadowed);
        }
        std::printf("\n");
        previous = t;
    }
    std::printf("  energy added per bounce (limit 8):");
    for (double e : last.back().bounceEnergy) std::printf(" %.3g", e);
    std::printf("\n");
}

}  // namespace

// Section 5 (header comment).
int benchTexels(int size) {
    Scene scene;
    scene.primitives.push_back(sphere(1.2, 1, 143, 286));
    scene.primitives.push_back(plane(60, 4));
    ScenePrimitive& ground = scene.primitives.back();
    ground.mesh = 1, ground.primitive = 0, ground.node = 1;
    ground.uvSets.resize(1);
    for (const Float3& v : ground.positions) ground.uvSets[0].push_back({(v[0] + 4) / 8, (v[2] + 4) / 8});
    std::vector<TriangleMeshView> views;
    for (const ScenePrimitive& p : scene.primitives) views.push_back({p.positions, p.triangles});
    RayTracer tracer(views);
    TransferSettings s;
    s.mode = TransferMode::Shadowed;
    s.lmax = 4;
    s.rays = 256;  // as the vertex bake above
    TexelSettings ts;
    ts.size = size;
    const std::vector<char> receivers{0, 1};
    TexelSamples texels;
    const double tSample = medianOf3([&] {
        const double start = cpuNow();
        texels = texelSamples(scene, receivers, ts, s.lmax, 1);
        return cpuNow() - start;
    });
    std::printf("per-texel: %dx%d atlas of the plane, %zu texel samples, sampled in %.3f CPU s (median of 3)\n", size, size,
                texels.samples.size(), tSample);
    TransferResult t;
    const double tBake = medianOf3([&] {
        const double start = cpuNow();
        t = computeTransfer(tracer, texels.samples, nullptr, s);
        return cpuNow() - start;
    });
    const double rate = double(t.rays) / tBake;
    TexelOutput out;
    const double tOut = medianOf3([&] {
        const double start = cpuNow();
        out = texelOutput(scene, texels.atlases[0], t, transferConventions(t, s), 16, kTexelDilation, "bench_");
        return cpuNow() - start;
    });
    // The bake's peak, before the plain rays below (S N directions held at once) add theirs.
    rusage u;
    getrusage(RUSAGE_SELF, &u);
    const PlainRays rays = plainRays(texels.samples, s, 1e-4);
    const double n = double(rays.S * rays.N);
    PlainScene plain(views, RTC_SCENE_FLAG_NONE, RTC_BUILD_QUALITY_MEDIUM);
    const double plainOne = medianOf3([&] { return n / tracePlain(plain.scene, rays, PlainCall::One).first; });
    std::printf("per-texel shadowed bake, lmax 4, %d rays: %.2f Mrays/CPU-s against plain rtcOccluded1 %.2f on the same rays: "
                "%.2fx (goal >= 0.8x); output (dilation, 16-bit quantisation, %zu PNGs, %.1f MB) %.3f CPU s, max "
                "quantisation error %.2e; peak memory of the bake %.0f MB\n",
                s.rays, rate / 1e6, plainOne / 1e6, rate / plainOne, out.instance.images.size(), double(out.pngBytes) / 1e6, tOut,
                out.maxError, double(u.ru_maxrss) / 1024);
    return 0;
}

int main(int argc, char** argv) {
    std::setvbuf(stdout, nullptr, _IOLBF, 0);
    // `bench_prt bounces [vertices-scale]`: part 4 alone; `bench_prt glossy ...`: the glossy rows.
    const bool bouncesOnly = argc > 1 && std::strcmp(argv[1], "bounces") == 0;
    const bool glossyOnly = argc > 1 && std::strcmp(argv[1], "glossy") == 0;
    if (bouncesOnly || glossyOnly) --argc, ++argv;
    if (argc > 1 && std::strcmp(argv[1], "--texel") == 0) return benchTexels(argc > 2 ? std::atoi(argv[2]) : 1024);
    const double scale = argc > 1 ? std::atof(argv[1]) : 1.0;
    const char* baseline = argc > 2 ? argv[2] : nullptr;
    const int stacks = int(143 * std::sqrt(scale)), slices = 2 * stacks;
    Scene scene;
    scene.primitives.push_back(sphere(1.2, 1, stacks, slices));
    scene.primitives.back().baseColorFactor = {0.8f, 0.6f, 0.4f, 1};
    scene.primitives.push_back(plane(60, 4));
    std::vector<TriangleMeshView> views;
    std::size_t vertices = 0, triangles = 0;
    for (const ScenePrimitive& p : scene.primitives) {
        views.push_back({p.positions, p.triangles});
        vertices += p.positions.size();
        triangles += p.triangles.size() / 3;
    }
    double t0 = now();
    RayTracer tracer(views);
    const double build = now() - t0;
    std::vector<std::int64_t> offset;
    const std::vector<char> all(scene.primitives.size(), 1);
    const SampleSet samples = vertexSamples(scene, all, offset);
    std::printf("scene: %zu vertices, %zu triangles; the tracer's BVH build %.3f s\n", vertices, triangles, build);

    TransferSettings s;
    s.mode = TransferMode::Shadowed;
    s.lmax = 4;
    s.rays = 256;
    if (bouncesOnly) {
        interreflectionCost(scene, tracer, samples, s);
        return 0;
    }
    if (glossyOnly) {
        double hitFraction = 0;
        const double plainOne = plainOneRate(views, plainRays(samples, s, 1e-4), &hitFraction);  // eps as benchPlain's
        std::printf("plain, default scene, epsilon offset (%.1f%% hit): rtcOccluded1 %.2f Mrays/CPU-s\n", 100 * hitFraction,
                    plainOne / 1e6);
        benchGlossy(scene, views, tracer, samples, s, plainOne, vertices, baseline);
        return 0;
    }
    const double plainOne = benchPlain(views, tracer, samples, s);

    TransferResult shadowed;
    const double tShadowed = medianOf3([&] {
        const double start = cpuNow();
        shadowed = computeTransfer(tracer, samples, nullptr, s);
        return cpuNow() - start;
    });
    const double shbakeRate = double(shadowed.rays) / tShadowed;
    std::printf("shadowed bake (computeTransfer), lmax 4, 256 rays: %.3f CPU s, %.2f Mrays/CPU-s (%.1f%% of rays hit), %.2fx plain "
                "rtcOccluded1 (goal >= 0.8x)\n",
                tShadowed, shbakeRate / 1e6, 100.0 * double(shadowed.hits) / double(shadowed.rays), shbakeRate / plainOne);
    const double wholeRate =
        benchWholeProcess(scene, vertices, plainOne, baseline, "--transfer shadowed", "shadowed diffuse");
    std::printf("summary, Mrays/CPU-s: plain rtcOccluded1 %.2f; shbake trace-only (computeTransfer) %.2f = %.2fx; whole "
                "process (shbake prt) %.2f = %.2fx (goal >= 0.8x)\n",
                plainOne / 1e6, shbakeRate / 1e6, shbakeRate / plainOne, wholeRate / 1e6, wholeRate / plainOne);
    benchGlossy(scene, views, tracer, samples, s, plainOne, vertices, baseline);

    interreflectionCost(scene, tracer, samples, s);
    return 0;
}
