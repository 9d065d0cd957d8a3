#include "shbake/transfer/glossy_transfer.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "shbake/core/error.h"
#include "shbake/core/rotation.h"
#include "shbake/core/sampling.h"
#include "shbake/core/sh.h"

namespace shbake {

namespace {

// The concentric disk lifted to the +z hemisphere, area-preserving: a
// uniform direction (pdf 1/(2π)) with the sequence's stratification kept.
std::array<double, 3> squareToUniformHemisphere(double u, double v) {
    const auto d = squareToConcentricDisk(u, v);
    const double r2 = d[0] * d[0] + d[1] * d[1], s = std::sqrt(std::max(0.0, 2 - r2));
    return {d[0] * s, d[1] * s, 1 - r2};
}

}  // namespace

std::uint64_t glossyMatrixBytes(std::uint64_t samples, int lmax, int bytesPerValue) {
    const std::uint64_t n = std::uint64_t(shCount(lmax));
    return samples * n * n * std::uint64_t(bytesPerValue);
}

std::uint64_t physicalMemoryBytes() {
    const long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGE_SIZE);
    return pages > 0 && size > 0 ? std::uint64_t(pages) * std::uint64_t(size) : UINT64_MAX;
}

void checkGlossyMemory(const std::string& path, std::uint64_t samples, int lmax, int bytesPerValue,
                       std::uint64_t available) {
    const std::uint64_t need = glossyMatrixBytes(samples, lmax, bytesPerValue);
    if (need > available)
        throw Error(path, "glossy transfer at lmax " + std::to_string(lmax) + " needs " + std::to_string(need) + " bytes (" +
                              std::to_string(samples) + " samples x " + std::to_string(shCount(lmax)) + "^2 x " +
                              std::to_string(bytesPerValue) + "), more than the " + std::to_string(available) +
                              " bytes of memory; lower --lmax");
}

GlossyTransferResult computeGlossyTransfer(const RayTracer& tracer, const SampleSet& samples,
                                           const TransferSettings& settings, const HitShading* shading) {
    const int lmax = settings.lmax;
    if (lmax < 0 || lmax > kMaxGlossyLmax)
        throw Error("", "lmax " + std::to_string(lmax) + " is outside 0.." + std::to_string(kMaxGlossyLmax));
    if (settings.rays < 1) throw Error("", "the number of rays must be at least 1");
    if (settings.mode == TransferMode::Auto)
        throw Error("", "glossy transfer is unshadowed, shadowed or interreflected, not auto");
    const bool bounces = settings.mode == TransferMode::Interreflected;
    if (bounces && !shading) throw Error("", "interreflection needs a hit shading");
    if (bounces && settings.bounces < 0) throw Error("", "the number of bounces must not be negative");
    GlossyTransferResult r;
    r.mode = settings.mode;
    r.lmax = lmax;
    if (settings.mode == TransferMode::Unshadowed) return r;

    const std::size_t S = samples.size();
    const int n = shCount(lmax), N = settings.rays, C = bounces ? 3 : 1;
    const std::size_t nn = std::size_t(n) * n;
    checkGlossyMemory("", S * C, lmax, int(sizeof(float)), physicalMemoryBytes());
    r.channels = C;
    r.maxAlbedo = bounces ? shading->maxAlbedo() : 0.0;
    r.bounceLimit = bounces ? interreflectionBounceLimit(settings, r.maxAlbedo) : 0;
    r.matrices.assign(S * C * nn, 0.0f);
    std::vector<std::uint32_t> hits(S, 0);
    std::vector<std::uint64_t> bounceRays(S, 0);
    const auto start = std::chrono::steady_clock::now();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S, 4), [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<std::array<float, 3>> dirs(N);
        std::vector<double> dx(N), dy(N), dz(N), y(n), acc(nn), bounced(3 * std::size_t(n)), accB(bounces ? 3 * nn : 0);
        std::unique_ptr<bool[]> blocked(new bool[N]);
        std::vector<RayHit> rayHits(bounces ? N : 0);
        std::optional<BounceWalker> walker;
        if (bounces) walker.emplace(tracer, *shading, settings, r.bounceLimit);
        for (std::size_t s = range.begin(); s < range.end(); ++s) {
            const std::uint64_t seed = hashSeed(settings.seed, s);
            const std::array<double, 3> nrm{samples.normals[s][0], samples.normals[s][1], samples.normals[s][2]};
            std::array<double, 3> t, b;
            orthonormalBasis(nrm, t, b);
            for (int j = 0; j < N; ++j) {
                const auto u = samplePoint2D(settings.sequence, seed, std::uint32_t(j));
                const auto l = squareToUniformHemisphere(u[0], u[1]);
                double d[3], len2 = 0;
                for (int c = 0; c < 3; ++c) d[c] = t[c] * l[0] + b[c] * l[1] + nrm[c] * l[2], len2 += d[c] * d[c];
                const double inv = 1 / std::sqrt(len2);
                dx[j] = d[0] * inv, dy[j] = d[1] * inv, dz[j] = d[2] * inv;
                dirs[j] = {float(dx[j]), float(dy[j]), float(dz[j])};
            }
            const float origin[3] = {samples.origins[s][0], samples.origins[s][1], samples.origins[s][2]};
            if (bounces) {
                tracer.intersect(origin, dirs, samples.excludedOf(s), rayHits.data());
                for (int j = 0; j < N; ++j) blocked[j] = rayHits[j].hit;
            } else {
                tracer.occluded(origin, dirs, samples.excludedOf(s), blocked.get());
            }
            std::fill(acc.begin(), acc.end(), 0.0);
            std::fill(accB.begin(), accB.end(), 0.0);
            const std::uint64_t walked = bounces ? walker->bounceRays() : 0;
            for (int j = 0; j < N; ++j) {
                if (!blocked[j]) continue;
                ++hits[s];
                evalSH(lmax, dx[j], dy[j], dz[j], y);
                for (int i = 0; i < n; ++i)
                    for (int k = i; k < n; ++k) acc[i * n + k] += y[i] * y[k];
                if (!bounces) continue;
                walker->walk(rayHits[j], dirs[j].data(), std::uint32_t(j), seed, bounced);
                for (int c = 0; c < 3; ++c) {
                    const double* bc = &bounced[std::size_t(c) * n];
                    if (bc[0] == 0) continue;  // the path did not escape (an escape's Y_00 is never 0)
                    double* a = &accB[std::size_t(c) * nn];
                    for (int i = 0; i < n; ++i)
                        for (int k = 0; k < n; ++k) a[i * n + k] += y[i] * bc[k];
                }
            }
            if (bounces) bounceRays[s] = walker->bounceRays() - walked;
            const double w = 2 * std::numbers::pi / N;
            for (int c = 0; c < C; ++c) {
                float* m = &r.matrices[(s * C + c) * nn];
                for (int i = 0; i < n; ++i)
                    for (int k = i; k < n; ++k) {
                        const double v = (i == k ? 1.0 : 0.0) - w * acc[i * n + k];
                        m[i * n + k] = float(v + (bounces ? w * accB[c * nn + i * n + k] : 0.0));
                        m[k * n + i] = float(v + (bounces ? w * accB[c * nn + k * n + i] : 0.0));
                    }
            }
        }
    });
    r.traceSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    r.rays = std::uint64_t(S) * N;
    for (std::uint32_t h : hits) r.hits += h;
    for (std::uint64_t b : bounceRays) r.bounceRays += b;
    return r;
}

std::vector<double> localFrameRotation(const Vec3& normal, int lmax) {
    std::array<double, 3> t, b;
    orthonormalBasis(normal, t, b);
    const Mat3 toLocal{{{t[0], t[1], t[2]}, {b[0], b[1], b[2]}, {normal[0], normal[1], normal[2]}}};
    const SHRotation rot(toLocal, lmax);
    const int n = shCount(lmax);
    std::vector<double> R(std::size_t(n) * n, 0.0);
    for (int l = 0; l <= lmax; ++l) {
        const int w = 2 * l + 1, base = l * l;
        const std::vector<double>& d = rot.band(l);
        for (int a = 0; a < w; ++a)
            for (int c = 0; c < w; ++c) R[(base + a) * n + base + c] = d[a * w + c];
    }
    return R;
}

}  // namespace shbake
