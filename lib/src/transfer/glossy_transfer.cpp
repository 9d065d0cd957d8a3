#include "shbake/transfer/glossy_transfer.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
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

// The outer-product sums of a sample, the bake's hot loop:
//     acc[i np + k] += Σ_r a_r[i] b_r[k],  r = 0 .. m−1 in this order,
// a_r, b_r rows of n doubles (readable up to np: the values past n are
// never used), np = n rounded up to kTile; with `upper` only the tiles
// that meet k ≥ i (the rest of acc is left as it was). Each entry is a
// sequential sum of the same double products, whatever the tiling or the
// vector width: the old rank-1 update's value, bit for bit. Tiles of 4
// rows × 2 vectors stay in registers over all r.
constexpr int kTile = 4;

template <int W>
struct Doubles;  // W doubles in a vector (GCC/Clang vector extension)
template <>
struct Doubles<2> {
    using V = double __attribute__((vector_size(16)));
};
template <>
struct Doubles<4> {
    using V = double __attribute__((vector_size(32)));
};

// Loads and stores through memcpy (no alignment assumed); by reference, so
// no vector crosses a call of the default target's ABI.
template <class V>
__attribute__((always_inline)) inline void load(V& v, const double* p) {
    std::memcpy(&v, p, sizeof v);
}
template <class V>
__attribute__((always_inline)) inline void store(double* p, const V& v) {
    std::memcpy(p, &v, sizeof v);
}

template <int W>
__attribute__((always_inline)) inline void outerSums(const double* const* a, const double* const* b, int m, int np, bool upper,
                                                     double* acc) {
    using V = typename Doubles<W>::V;
    static_assert(kTile % W == 0 && sizeof(V) == 8 * W);
    for (int i0 = 0; i0 < np; i0 += kTile) {
        int k0 = upper ? i0 : 0;
        for (; k0 + 2 * W <= np; k0 += 2 * W) {
            V s[kTile][2];
            for (int r = 0; r < kTile; ++r) load(s[r][0], &acc[(i0 + r) * np + k0]), load(s[r][1], &acc[(i0 + r) * np + k0 + W]);
            for (int j = 0; j < m; ++j) {
                V b0, b1;
                load(b0, b[j] + k0), load(b1, b[j] + k0 + W);
                for (int r = 0; r < kTile; ++r) {
                    const double x = a[j][i0 + r];
                    s[r][0] += x * b0;
                    s[r][1] += x * b1;
                }
            }
            for (int r = 0; r < kTile; ++r) store(&acc[(i0 + r) * np + k0], s[r][0]), store(&acc[(i0 + r) * np + k0 + W], s[r][1]);
        }
        for (; k0 < np; k0 += W) {  // a last column block of one vector
            V s[kTile];
            for (int r = 0; r < kTile; ++r) load(s[r], &acc[(i0 + r) * np + k0]);
            for (int j = 0; j < m; ++j) {
                V b0;
                load(b0, b[j] + k0);
                for (int r = 0; r < kTile; ++r) s[r] += a[j][i0 + r] * b0;
            }
            for (int r = 0; r < kTile; ++r) store(&acc[(i0 + r) * np + k0], s[r]);
        }
    }
}

// SSE2 (the build's baseline) and, where the processor has it, AVX: the
// same multiplies and adds (no FMA), so the same bits on either path.
void outerSumsSse2(const double* const* a, const double* const* b, int m, int np, bool upper, double* acc) {
    outerSums<2>(a, b, m, np, upper, acc);
}
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
__attribute__((target("avx"))) void outerSumsAvx(const double* const* a, const double* const* b, int m, int np, bool upper,
                                                 double* acc) {
    outerSums<4>(a, b, m, np, upper, acc);
}
#endif
using OuterSums = void (*)(const double* const*, const double* const*, int, int, bool, double*);
OuterSums outerSumsKernel() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    if (__builtin_cpu_supports("avx")) return outerSumsAvx;
#endif
    return outerSumsSse2;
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

void glossyRayDirections(const TransferSettings& settings, const Float3& normal, std::size_t s, double* x, double* y,
                         double* z) {
    const std::uint32_t N = std::uint32_t(settings.rays);
    const std::array<double, 3> nrm{normal[0], normal[1], normal[2]};
    std::array<double, 3> t, b;
    orthonormalBasis(nrm, t, b);
    samplePoints2D(settings.sequence, hashSeed(settings.seed, s), 0, N, x, y);
    for (std::uint32_t j = 0; j < N; ++j) {
        const auto l = squareToUniformHemisphere(x[j], y[j]);
        double d[3], len2 = 0;
        for (int c = 0; c < 3; ++c) d[c] = t[c] * l[0] + b[c] * l[1] + nrm[c] * l[2], len2 += d[c] * d[c];
        const double inv = 1 / std::sqrt(len2);
        x[j] = d[0] * inv, y[j] = d[1] * inv, z[j] = d[2] * inv;
    }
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
    const int np = (n + kTile - 1) / kTile * kTile;  // outerSums' padded width
    const std::size_t nn = std::size_t(n) * n, npp = std::size_t(np) * np;
    checkGlossyMemory("", S * C, lmax, int(sizeof(float)), physicalMemoryBytes());
    r.channels = C;
    r.maxAlbedo = bounces ? shading->maxAlbedo() : 0.0;
    r.bounceLimit = bounces ? interreflectionBounceLimit(settings, r.maxAlbedo) : 0;
    r.matrices.assign(S * C * nn, 0.0f);
    std::vector<std::uint32_t> hits(S, 0);
    std::vector<std::uint64_t> bounceRays(S, 0);
    const OuterSums sums = outerSumsKernel();
    const auto start = std::chrono::steady_clock::now();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S, 4), [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<std::array<float, 3>> dirs(N);
        // Y: the blocked rays' basis values, a row of n a ray (read up to np:
        // the padding), bounced: their escapes' β_c Y(d) (interreflected).
        std::vector<double> dx(N), dy(N), dz(N), Y(std::size_t(N) * n + np), acc(npp),
            bounced(bounces ? 3 * std::size_t(N) * n + np : 0), accB(bounces ? 3 * npp : 0);
        std::vector<const double*> rows(N), bRows(bounces ? 3 * std::size_t(N) : 0), yRows(bounces ? 3 * std::size_t(N) : 0);
        std::unique_ptr<bool[]> blocked(new bool[N]);
        std::vector<RayHit> rayHits(bounces ? N : 0);
        std::optional<BounceWalker> walker;
        if (bounces) walker.emplace(tracer, *shading, settings, r.bounceLimit);
        for (std::size_t s = range.begin(); s < range.end(); ++s) {
            const std::uint64_t seed = hashSeed(settings.seed, s);
            glossyRayDirections(settings, samples.normals[s], s, dx.data(), dy.data(), dz.data());
            for (int j = 0; j < N; ++j) dirs[j] = {float(dx[j]), float(dy[j]), float(dz[j])};
            const float origin[3] = {samples.origins[s][0], samples.origins[s][1], samples.origins[s][2]};
            if (bounces) {
                tracer.intersect(origin, dirs, samples.excludedOf(s), rayHits.data());
                for (int j = 0; j < N; ++j) blocked[j] = rayHits[j].hit;
            } else {
                tracer.occluded(origin, dirs, samples.excludedOf(s), blocked.get());
            }
            // The blocked rays' directions, normalised as evalSH normalises
            // (by the largest component, then the length), so evalSHUnit
            // gives evalSH's values bit for bit.
            int m = 0;
            for (int j = 0; j < N; ++j) {
                if (!blocked[j]) continue;
                double x = dx[j], y = dy[j], z = dz[j];
                const double big = std::max({std::abs(x), std::abs(y), std::abs(z)});
                x /= big, y /= big, z /= big;
                const double len = std::sqrt(x * x + y * y + z * z);
                dx[m] = x / len, dy[m] = y / len, dz[m] = z / len;
                ++m;
            }
            hits[s] = std::uint32_t(m);
            evalSHUnit(lmax, std::size_t(m), dx.data(), dy.data(), dz.data(), Y.data());
            for (int q = 0; q < m; ++q) rows[q] = &Y[std::size_t(q) * n];
            std::fill(acc.begin(), acc.end(), 0.0);
            sums(rows.data(), rows.data(), m, np, true, acc.data());
            if (bounces) {
                // Each blocked ray's walk, in the order j; an escape's β_c Y(d)
                // joins channel c's rows, paired with the ray's own Y.
                std::fill(accB.begin(), accB.end(), 0.0);
                const std::uint64_t walked = walker->bounceRays();
                int count[3] = {0, 0, 0}, q = 0;
                for (int j = 0; j < N; ++j) {
                    if (!blocked[j]) continue;
                    double* out = &bounced[std::size_t(q) * 3 * n];
                    walker->walk(rayHits[j], dirs[j].data(), std::uint32_t(j), seed, std::span(out, 3 * std::size_t(n)));
                    for (int c = 0; c < 3; ++c) {
                        if (out[std::size_t(c) * n] == 0) continue;  // the path did not escape (an escape's Y_00 is never 0)
                        yRows[std::size_t(c) * N + count[c]] = rows[q];
                        bRows[std::size_t(c) * N + count[c]++] = out + std::size_t(c) * n;
                    }
                    ++q;
                }
                for (int c = 0; c < 3; ++c)
                    sums(&yRows[std::size_t(c) * N], &bRows[std::size_t(c) * N], count[c], np, false, &accB[c * npp]);
                bounceRays[s] = walker->bounceRays() - walked;
            }
            const double w = 2 * std::numbers::pi / N;
            for (int c = 0; c < C; ++c) {
                float* mat = &r.matrices[(s * C + c) * nn];
                const double* b = bounces ? &accB[c * npp] : nullptr;
                for (int i = 0; i < n; ++i)
                    for (int k = i; k < n; ++k) {
                        const double v = (i == k ? 1.0 : 0.0) - w * acc[i * np + k];
                        mat[i * n + k] = float(v + (b ? w * b[i * np + k] : 0.0));
                        mat[k * n + i] = float(v + (b ? w * b[k * np + i] : 0.0));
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
    return frameRotation({{{t[0], t[1], t[2]}, {b[0], b[1], b[2]}, {normal[0], normal[1], normal[2]}}}, lmax);
}

std::vector<double> frameRotation(const Mat3& toLocal, int lmax) {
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
