// bench_prt: the speed of `shbake prt`'s ray tracing, not pass/fail.
//  1. Shadowed bake (lmax 4, 256 rays) of a ~50K-vertex scene: time and
//     rays/s.
//  2. The same rays (same origins and directions, generated beforehand)
//     traced by plain Embree calls, rtcOccluded1 and rtcOccluded16, in the
//     same run and the same TBB loop shape: shbake's rays/s as a ratio to
//     them (goal ≥ 0.8×). The plain calls skip shbake's exclusion filter and
//     SH accumulation, which is what the ratio measures.
//  3. Interreflection: the hit pass and the time each bounce adds, relative
//     to the shadowed pass (goal ≤ 1× per bounce): interreflectionCost().
// Usage: bench_prt [vertices-scale]   (default 1: ~51K vertices)
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "shbake/transfer.h"

using namespace shbake;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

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

int main(int argc, char** argv) {
    const double scale = argc > 1 ? std::atof(argv[1]) : 1.0;
    const int stacks = int(150 * std::sqrt(scale)), slices = 2 * stacks;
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
    std::printf("scene: %zu vertices, %zu triangles; BVH build %.3f s\n", vertices, triangles, build);

    TransferSettings s;
    s.mode = TransferMode::Shadowed;
    s.lmax = 4;
    s.rays = 256;
    t0 = now();
    const TransferResult shadowed = computeTransfer(tracer, samples, nullptr, s);
    const double tShadowed = now() - t0;
    const double shbakeRate = shadowed.rays / tShadowed;
    std::printf("shadowed bake, lmax 4, 256 rays: %.3f s, %.2f Mrays/s (%.1f%% of rays hit)\n", tShadowed, shbakeRate / 1e6,
                100.0 * shadowed.hits / shadowed.rays);

    // The same rays for plain Embree: origins and directions generated first.
    const std::size_t S = samples.size(), N = std::size_t(s.rays);
    std::vector<float> dirs(S * N * 3);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S, 64), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
            const std::uint64_t seed = hashSeed(s.seed, i);
            const std::array<double, 3> n{samples.normals[i][0], samples.normals[i][1], samples.normals[i][2]};
            std::array<double, 3> t, b;
            orthonormalBasis(n, t, b);
            for (std::size_t j = 0; j < N; ++j) {
                const auto u = samplePoint2D(s.sequence, seed, std::uint32_t(j));
                const auto l = squareToCosineHemisphere(u[0], u[1]);
                for (int c = 0; c < 3; ++c) dirs[(i * N + j) * 3 + c] = float(t[c] * l[0] + b[c] * l[1] + n[c] * l[2]);
            }
        }
    });
    RTCScene rtc = static_cast<RTCScene>(tracer.nativeScene());
    auto plain = [&](bool packets) {
        std::atomic<std::uint64_t> hits{0};
        const double start = now();
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S, 8), [&](const tbb::blocked_range<std::size_t>& r) {
            RTCIntersectContext ctx;
            rtcInitIntersectContext(&ctx);
            std::uint64_t h = 0;
            for (std::size_t i = r.begin(); i < r.end(); ++i) {
                const Float3& o = samples.origins[i];
                if (!packets) {
                    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
                    for (std::size_t j = 0; j < N; ++j) {
                        RTCRay ray{};
                        ray.org_x = o[0], ray.org_y = o[1], ray.org_z = o[2];
                        const float* d = &dirs[(i * N + j) * 3];
                        ray.dir_x = d[0], ray.dir_y = d[1], ray.dir_z = d[2];
                        ray.tnear = 0, ray.tfar = INFINITY, ray.mask = 0xFFFFFFFFu;
                        rtcOccluded1(rtc, &ctx, &ray);
                        h += ray.tfar < 0;
                    }
                    continue;
                }
                ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
                for (std::size_t j0 = 0; j0 < N; j0 += 16) {
                    alignas(64) RTCRay16 ray;
                    alignas(64) int valid[16];
                    for (int k = 0; k < 16; ++k) {
                        const std::size_t j = std::min(j0 + k, N - 1);
                        valid[k] = j0 + k < N ? -1 : 0;
                        const float* d = &dirs[(i * N + j) * 3];
                        ray.org_x[k] = o[0], ray.org_y[k] = o[1], ray.org_z[k] = o[2];
                        ray.dir_x[k] = d[0], ray.dir_y[k] = d[1], ray.dir_z[k] = d[2];
                        ray.tnear[k] = 0, ray.tfar[k] = INFINITY, ray.mask[k] = 0xFFFFFFFFu;
                        ray.time[k] = 0, ray.id[k] = 0, ray.flags[k] = 0;
                    }
                    rtcOccluded16(valid, rtc, &ctx, &ray);
                    for (int k = 0; k < 16; ++k) h += valid[k] && ray.tfar[k] < 0;
                }
            }
            hits += h;
        });
        return std::pair<double, std::uint64_t>(now() - start, hits.load());
    };
    const auto [t1, h1] = plain(false);
    const auto [t16, h16] = plain(true);
    const double rays = double(S * N);
    std::printf("plain rtcOccluded1:  %.3f s, %.2f Mrays/s (%.1f%% hit, no exclusion)\n", t1, rays / t1 / 1e6, 100.0 * h1 / rays);
    std::printf("plain rtcOccluded16: %.3f s, %.2f Mrays/s (%.1f%% hit, no exclusion)\n", t16, rays / t16 / 1e6, 100.0 * h16 / rays);
    std::printf("shbake shadowed rays/s vs rtcOccluded1: %.2fx, vs rtcOccluded16: %.2fx (goal >= 0.8x)\n",
                shbakeRate / (rays / t1), shbakeRate / (rays / t16));

    interreflectionCost(scene, tracer, samples, s);
    return 0;
}
