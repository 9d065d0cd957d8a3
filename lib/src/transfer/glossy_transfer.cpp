#include "shbake/transfer/glossy_transfer.h"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <numbers>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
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

// Asks for transparent huge pages (where the system gives them on
// request) over a large block about to be written: ~55 page faults instead
// of ~27,500 for a 45K-vertex lmax-4 bake's 113 MB, which the kernel
// otherwise fills 4 KiB at a time.
void adviseHugePages(void* data, std::size_t bytes) {
#ifdef MADV_HUGEPAGE
    const std::uintptr_t page = std::uintptr_t(sysconf(_SC_PAGE_SIZE)), at = std::uintptr_t(data);
    const std::uintptr_t from = (at + page - 1) / page * page, to = (at + bytes) / page * page;
    if (to > from) madvise(reinterpret_cast<void*>(from), to - from, MADV_HUGEPAGE);  // advice only: failure is harmless
#else
    (void)data, (void)bytes;
#endif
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

namespace {

// The glossy bake's direction tables (glossy_transfer.h, Shadowed): P sets
// of N directions in the local frame (+z the normal), uniform over the
// hemisphere, with their basis values and, per set, Σ_j Y(l_j) Y(l_j)ᵀ over
// all N (the open sample's sums: a sample with most rays blocked sums its
// open rays and subtracts them from it).
constexpr std::size_t kTableBytes = std::size_t(64) << 20;

std::size_t setCount(std::size_t samples, const TransferSettings& settings) {
    const std::size_t perSet = std::size_t(settings.rays) * std::size_t(shCount(settings.lmax)) * sizeof(double);
    return std::max<std::size_t>(1, std::min(directionSetCount(samples), kTableBytes / std::max<std::size_t>(perSet, 1)));
}

// Set p's local directions (x, y, z: settings.rays values).
void localDirections(const TransferSettings& settings, std::size_t p, double* x, double* y, double* z) {
    const std::uint32_t N = std::uint32_t(settings.rays);
    samplePoints2D(settings.sequence, directionSetSeed(settings.seed, p), 0, N, x, y);
    for (std::uint32_t j = 0; j < N; ++j) {
        const auto l = squareToUniformHemisphere(x[j], y[j]);
        x[j] = l[0], y[j] = l[1], z[j] = l[2];
    }
}

struct DirectionTables {
    std::size_t P = 0;
    int N = 0, n = 0, np = 0;
    std::vector<double> lx, ly, lz;  // P N directions
    std::vector<double> Y;           // their basis values, n a direction (and np of padding: the kernel's reads)
    std::vector<double> full;        // per set: Σ_j Y Yᵀ (upper tiles of np × np)

    DirectionTables(const TransferSettings& settings, std::size_t sets, int np, OuterSums sums)
        : P(sets), N(settings.rays), n(shCount(settings.lmax)), np(np), lx(P * N), ly(P * N), lz(P * N),
          Y(P * N * std::size_t(n) + np, 0.0), full(P * std::size_t(np) * np, 0.0) {
        tbb::parallel_for(std::size_t(0), P, [&](std::size_t p) {
            const std::size_t at = p * N;
            localDirections(settings, p, &lx[at], &ly[at], &lz[at]);
            // Normalised as evalSH normalises (by the largest component,
            // then the length), so evalSHUnit gives evalSH's values.
            std::vector<double> ux(N), uy(N), uz(N);
            for (int j = 0; j < N; ++j) {
                double x = lx[at + j], y = ly[at + j], z = lz[at + j];
                const double big = std::max({std::abs(x), std::abs(y), std::abs(z)});
                x /= big, y /= big, z /= big;
                const double len = std::sqrt(x * x + y * y + z * z);
                ux[j] = x / len, uy[j] = y / len, uz[j] = z / len;
            }
            evalSHUnit(settings.lmax, std::size_t(N), ux.data(), uy.data(), uz.data(), &Y[at * n]);
            std::vector<const double*> rows(N);
            for (int j = 0; j < N; ++j) rows[j] = row(p, j);
            sums(rows.data(), rows.data(), N, np, true, &full[p * std::size_t(np) * np]);
        });
    }
    const double* row(std::size_t p, int j) const { return &Y[(p * N + std::size_t(j)) * n]; }
};

// A sample's scratch, reused by each thread.
struct Scratch {
    std::vector<std::array<float, 3>> dirs;
    std::unique_ptr<bool[]> blocked;
    std::vector<RayHit> rayHits;
    std::vector<const double*> rows, bRows, yRows;
    std::vector<double> acc, accB, bounced, D, A, U, V, T;
    std::unique_ptr<BounceWalker> walker;
};

// The rotations to the world frame, D block diagonal by band
// (SHEulerRotation::matrix's blocks), matrices n × np row-major (np = n
// rounded up to kTile, the padding columns zero or ignored), as sums of
// rows scaled by D's entries (Σ_l (2l+1)² row updates of np values each):
//  - rotateSymmetric: W = D A Dᵀ, A symmetric, as U = D A, V = Uᵀ,
//    W = D V; the upper triangle mirrored (W symmetric to the bit);
//    U and V are scratch (V's padding columns must be zero);
//  - rotateRows: W = D B.
__attribute__((always_inline)) inline void rowSums(int lmax, int np, const double* D, const double* B, double* W) {
    const double* Dl = D;
    for (int l = 0; l <= lmax; ++l) {
        const int w = 2 * l + 1, base = l * l;
        for (int a = 0; a < w; ++a) {
            double* out = &W[std::size_t(base + a) * np];
            for (int k = 0; k < np; ++k) out[k] = 0;
            for (int r = 0; r < w; ++r) {
                const double d = Dl[a * w + r];
                const double* in = &B[std::size_t(base + r) * np];
                for (int k = 0; k < np; ++k) out[k] += d * in[k];
            }
        }
        Dl += w * w;
    }
}
__attribute__((always_inline)) inline void rotateSymmetricImpl(int lmax, int np, const double* D, const double* A, double* U,
                                                               double* V, double* W) {
    const int n = shCount(lmax);
    rowSums(lmax, np, D, A, U);
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k) V[std::size_t(k) * np + i] = U[std::size_t(i) * np + k];
    rowSums(lmax, np, D, V, W);
    for (int i = 0; i < n; ++i)
        for (int k = i + 1; k < n; ++k) W[std::size_t(k) * np + i] = W[std::size_t(i) * np + k];
}
void rotateSymmetricSse2(int lmax, int np, const double* D, const double* A, double* U, double* V, double* W) {
    rotateSymmetricImpl(lmax, np, D, A, U, V, W);
}
void rotateRowsSse2(int lmax, int np, const double* D, const double* B, double* W) { rowSums(lmax, np, D, B, W); }
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
__attribute__((target("avx"))) void rotateSymmetricAvx(int lmax, int np, const double* D, const double* A, double* U, double* V,
                                                        double* W) {
    rotateSymmetricImpl(lmax, np, D, A, U, V, W);
}
__attribute__((target("avx"))) void rotateRowsAvx(int lmax, int np, const double* D, const double* B, double* W) {
    rowSums(lmax, np, D, B, W);
}
#endif

// The bake's kernels for this processor (the same arithmetic on each path).
struct Kernels {
    OuterSums sums = outerSumsSse2;
    void (*rotateSymmetric)(int, int, const double*, const double*, double*, double*, double*) = rotateSymmetricSse2;
    void (*rotateRows)(int, int, const double*, const double*, double*) = rotateRowsSse2;
};
Kernels kernels() {
    Kernels k;
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    if (__builtin_cpu_supports("avx")) k.sums = outerSumsAvx, k.rotateSymmetric = rotateSymmetricAvx, k.rotateRows = rotateRowsAvx;
#endif
    return k;
}

}  // namespace

void glossyRayDirections(const TransferSettings& settings, std::size_t sampleCount, std::size_t s, const Float3& normal,
                         double* x, double* y, double* z) {
    const std::size_t P = setCount(sampleCount, settings);
    const RayFrame rf = rayFrame(settings.seed, P, s, normal);
    const Mat3 R = rf.frame.matrix();
    localDirections(settings, rf.set, x, y, z);
    for (int j = 0; j < settings.rays; ++j) {
        const double l[3] = {x[j], y[j], z[j]};
        x[j] = R[0][0] * l[0] + R[0][1] * l[1] + R[0][2] * l[2];
        y[j] = R[1][0] * l[0] + R[1][1] * l[1] + R[1][2] * l[2];
        z[j] = R[2][0] * l[0] + R[2][1] * l[1] + R[2][2] * l[2];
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
    r.matrices.reserve(S * C * nn);
    adviseHugePages(r.matrices.data(), S * C * nn * sizeof(float));
    r.matrices.resize(S * C * nn, 0.0f);
    std::vector<std::uint32_t> hits(S, 0);
    std::vector<std::uint64_t> bounceRays(S, 0);
    const Kernels kernel = kernels();
    const OuterSums sums = kernel.sums;
    const auto start = std::chrono::steady_clock::now();
    const std::size_t P = setCount(S, settings);
    const DirectionTables tables(settings, P, np, sums);
    const SHEulerRotation rotation(lmax);
    const double w = 2 * std::numbers::pi / N;
    tbb::enumerable_thread_specific<Scratch> scratch([&] {
        Scratch t;
        t.dirs.resize(N);
        t.blocked.reset(new bool[N]);
        t.rows.resize(N);
        t.acc.resize(npp);
        t.D.resize(rotation.blockCount());
        // n × np, the padding columns zero
        t.A.assign(std::size_t(n) * np, 0.0), t.U.assign(t.A.size(), 0.0), t.V.assign(t.A.size(), 0.0), t.T.assign(t.A.size(), 0.0);
        if (bounces) {
            t.rayHits.resize(N);
            t.bRows.resize(3 * std::size_t(N)), t.yRows.resize(3 * std::size_t(N));
            // the escapes' β_c Y(d), a row of n a blocked ray and channel (read up to np: the padding)
            t.bounced.resize(3 * std::size_t(N) * n + np);
            t.accB.resize(3 * npp);
            t.walker = std::make_unique<BounceWalker>(tracer, *shading, settings, r.bounceLimit);
        }
        return t;
    });
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S, 4), [&](const tbb::blocked_range<std::size_t>& range) {
        Scratch& t = scratch.local();
        for (std::size_t s = range.begin(); s < range.end(); ++s) {
            const RayFrame rf = rayFrame(settings.seed, P, s, samples.normals[s]);
            const Mat3 R = rf.frame.matrix();
            const std::size_t at = rf.set * N;
            for (int j = 0; j < N; ++j) {
                const double l[3] = {tables.lx[at + j], tables.ly[at + j], tables.lz[at + j]};
                for (int c = 0; c < 3; ++c) t.dirs[j][c] = float(R[c][0] * l[0] + R[c][1] * l[1] + R[c][2] * l[2]);
            }
            const float* origin = samples.origins[s].data();
            bool* blocked = t.blocked.get();
            if (bounces) {
                tracer.intersect(origin, t.dirs, samples.excludedOf(s), t.rayHits.data());
                for (int j = 0; j < N; ++j) blocked[j] = t.rayHits[j].hit;
            } else {
                tracer.occluded(origin, t.dirs, samples.excludedOf(s), blocked);
            }
            int m = 0;
            for (int j = 0; j < N; ++j) m += blocked[j];
            hits[s] = std::uint32_t(m);
            float* mat = &r.matrices[s * C * nn];
            if (m == 0) {  // nothing blocked: M = I exactly
                for (int c = 0; c < C; ++c)
                    for (int i = 0; i < n; ++i) mat[c * nn + i * n + i] = 1.0f;
                continue;
            }
            // A = Σ_blocked Y(l_j) Y(l_j)ᵀ in the local frame, over the
            // blocked rows, or over the open ones subtracted from the set's
            // full sum when fewer rays are open than blocked.
            const bool complement = 2 * m > N;
            int q = 0;
            for (int j = 0; j < N; ++j)
                if (blocked[j] != complement) t.rows[q++] = tables.row(rf.set, j);
            std::fill(t.acc.begin(), t.acc.end(), 0.0);
            sums(t.rows.data(), t.rows.data(), q, np, true, t.acc.data());
            const double* full = &tables.full[rf.set * npp];
            for (int i = 0; i < n; ++i)
                for (int k = i; k < n; ++k) {
                    const double a = complement ? full[i * np + k] - t.acc[i * np + k] : t.acc[i * np + k];
                    t.A[i * np + k] = t.A[k * np + i] = a;
                }
            // To the world frame: Y(R l) = D(R) Y(l), so Σ Y(ω) Y(ω)ᵀ = D A Dᵀ.
            rotation.matrix(rf.frame, t.D.data());
            double* W = t.acc.data();  // D A Dᵀ, n × np (acc is free again)
            kernel.rotateSymmetric(lmax, np, t.D.data(), t.A.data(), t.U.data(), t.V.data(), W);
            if (!bounces) {
                for (int i = 0; i < n; ++i)
                    for (int k = 0; k < n; ++k) mat[i * n + k] = float((i == k ? 1.0 : 0.0) - w * W[i * np + k]);
                continue;
            }
            // Each blocked ray's walk, in the order j; an escape's β_c Y(d)
            // (world) joins channel c's rows, paired with the ray's own Y(l_j)
            // (local), and D takes the sums' rows to the world frame.
            std::fill(t.accB.begin(), t.accB.end(), 0.0);
            const std::uint64_t seed = hashSeed(settings.seed, s), walked = t.walker->bounceRays();
            int count[3] = {0, 0, 0};
            q = 0;
            for (int j = 0; j < N; ++j) {
                if (!blocked[j]) continue;
                double* out = &t.bounced[std::size_t(q++) * 3 * n];
                t.walker->walk(t.rayHits[j], t.dirs[j].data(), std::uint32_t(j), seed, std::span(out, 3 * std::size_t(n)));
                for (int c = 0; c < 3; ++c) {
                    if (out[std::size_t(c) * n] == 0) continue;  // the path did not escape (an escape's Y_00 is never 0)
                    t.yRows[std::size_t(c) * N + count[c]] = tables.row(rf.set, j);
                    t.bRows[std::size_t(c) * N + count[c]++] = out + std::size_t(c) * n;
                }
            }
            for (int c = 0; c < 3; ++c)
                sums(&t.yRows[std::size_t(c) * N], &t.bRows[std::size_t(c) * N], count[c], np, false, &t.accB[c * npp]);
            bounceRays[s] = t.walker->bounceRays() - walked;
            for (int c = 0; c < 3; ++c) {
                kernel.rotateRows(lmax, np, t.D.data(), &t.accB[c * npp], t.T.data());
                for (int i = 0; i < n; ++i)
                    for (int k = 0; k < n; ++k)
                        mat[c * nn + i * n + k] = float((i == k ? 1.0 : 0.0) - w * W[i * np + k] + w * t.T[i * np + k]);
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
