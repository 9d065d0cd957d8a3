#include "shbake/lighting/irradiance.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <tbb/parallel_for.h>

#include "shbake/core/sh.h"

namespace shbake {

ProbeTexels gatherTexels(ProbeReader& probe, int n) {
    const ProbeHeader& h = probe.header();
    n = std::max(1, n);
    const int bw = (h.width + n - 1) / n, bh = (h.height + n - 1) / n;
    const bool latlong = h.layout == Layout::LatLong;
    // A lat-long texel (c, r) is texel (0, r) turned by α_c = 2πc/W about +Y,
    // (x, y, z) → (x cos α − z sin α, y, z cos α + x sin α): one sincos per
    // column instead of texelGeometry's trigonometry per texel.
    std::vector<double> cosA, sinA;
    if (latlong)
        for (int c = 0; c < h.width; ++c) {
            const double a = 2 * std::numbers::pi * c / h.width;
            cosA.push_back(std::cos(a)), sinA.push_back(std::sin(a));
        }
    ProbeTexels t;
    for (auto* v : {&t.x, &t.y, &t.z, &t.r, &t.g, &t.b}) v->reserve(std::size_t(bw) * bh);
    std::vector<float> rgb;
    // Bands of block rows (~64K pixels: their pixels and sums stay in cache
    // and are reused, rather than tens of MB touched once), read in order,
    // their blocks summed in parallel: each block by one thread, in a fixed
    // order.
    const int bandBlocks = std::max(1, int((std::size_t(1) << 16) / (std::size_t(h.width) * n)));
    std::vector<std::array<double, 7>> acc;  // Σ D (3), Σ LΔω (3), Σ Δω
    for (int b0 = 0; b0 < bh; b0 += bandBlocks) {
        const int b1 = std::min(bh, b0 + bandBlocks), y0 = b0 * n, rows = std::min(h.height, b1 * n) - y0;
        probe.readRows(y0, rows, rgb);
        acc.assign(std::size_t(b1 - b0) * bw, {});
        tbb::parallel_for(b0, b1, [&](int b) {
            std::array<double, 7>* row = &acc[std::size_t(b - b0) * bw];
            for (int y = b * n; y < std::min(h.height, (b + 1) * n); ++y) {
                const Texel first = latlong ? texelGeometry(h.layout, 0, y, h.width, h.height) : Texel{};
                for (int c = 0; c < h.width; ++c) {
                    Texel tx = first;
                    if (latlong) {
                        const Vec3& v = first.vector;
                        tx.vector = {v[0] * cosA[c] - v[2] * sinA[c], v[1], v[2] * cosA[c] + v[0] * sinA[c]};
                    } else {
                        tx = texelGeometry(h.layout, c, y, h.width, h.height);
                    }
                    if (tx.solidAngle == 0) continue;
                    auto& a = row[c / n];
                    const float* px = &rgb[(std::size_t(y - y0) * h.width + c) * 3];
                    for (int k = 0; k < 3; ++k) {
                        a[k] += tx.vector[k];
                        a[3 + k] += px[k] * tx.solidAngle;
                    }
                    a[6] += tx.solidAngle;
                }
            }
        });
        for (const auto& a : acc) {
            if (a[6] == 0) continue;
            t.x.push_back(a[0]), t.y.push_back(a[1]), t.z.push_back(a[2]);
            t.r.push_back(a[3] / a[6]), t.g.push_back(a[4] / a[6]), t.b.push_back(a[5] / a[6]);
        }
    }
    if (latlong && t.size() == std::size_t(bw) * bh)
        t.rows = bh, t.columns = bw, t.uniform = h.width / n, t.step = 2 * std::numbers::pi * n / h.width;
    return t;
}

namespace {

constexpr double kPi = std::numbers::pi;

// n/|n|, or 0 for a zero normal.
Vec3 unitNormal(const Vec3& n) {
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(len > 0)) return {0, 0, 0};
    return {n[0] / len, n[1] / len, n[2] / len};
}

// n·D of one texel. The brute force and the lat-long runs both decide with
// this one expression whether a texel faces n (> 0), so they keep the same texels.
inline double facing(double nx, double ny, double nz, double x, double y, double z) { return nx * x + ny * y + nz * z; }

// Σ_k max(0, n·D_k) L_k over one block of texels. Built twice (AVX2 and
// baseline x86-64, chosen at run time by the CPU): the vectorised reduction
// runs in an order fixed by the build and the CPU, so a machine gives the
// same bits on every run and for every thread count. Clang cannot combine
// the clones with no_sanitize, which its sanitized build needs: UBSan's
// null check on the pointers keeps the loop from vectorising.
#ifdef __clang__
#define SHBAKE_BLOCK_KERNEL __attribute__((no_sanitize("null")))
#else
#define SHBAKE_BLOCK_KERNEL __attribute__((target_clones("avx2", "default")))
#endif
SHBAKE_BLOCK_KERNEL RGB blockIrradiance(const double* x, const double* y,
                                                                       const double* z, const double* lr,
                                                                       const double* lg, const double* lb,
                                                                       std::size_t count, double nx, double ny,
                                                                       double nz) {
    double r = 0, g = 0, b = 0;
    // The reduction may be vectorised (explicitly allowed here, not by -ffast-math).
#pragma omp simd reduction(+ : r, g, b)
    for (std::size_t k = 0; k < count; ++k) {
        const double d = facing(nx, ny, nz, x[k], y[k], z[k]);
        const double c = d > 0 ? d : 0.0;
        r += c * lr[k];
        g += c * lg[k];
        b += c * lb[k];
    }
    return {r, g, b};
}

// ---------------------------------------------------------------------------
// Lat-long probes: one run of columns per row.
//
// A uniform block c of a row spans the longitudes [c·Δ, (c+1)·Δ) and the
// colatitudes [θ0, θ1], so (layout.cpp's ∫ω dω) D_c = (−K cos φ_c, Y, −K sin φ_c)
// with φ_c = (c+½)Δ, K = 2a sin(Δ/2) > 0 and Y the same for the whole row. For
// a unit normal n = (ρ cos ψ, n_y, ρ sin ψ), n·D_c = −Kρ cos(φ_c − ψ) + n_y Y,
// which is > 0 exactly when cos(φ_c − ψ) < t = n_y Y/(Kρ): the columns whose
// centres lie in the arc (ψ + acos t, ψ + 2π − acos t), one run around the
// circle. The prediction places the run; its ends are then moved texel by
// texel until n·D (facing(), on the stored D) is > 0 at both ends and ≤ 0
// just outside them, so only texels that rounding puts on the wrong side
// of the horizon inside the run (|n·D| ~ 1e-16 |D|) can differ from the
// brute force's set.

// acos to 2e-8 rad (Abramowitz & Stegun 4.4.46) at a third of std::acos's
// cost: it only says where to look for a run's ends, which are then checked.
double roughAcos(double t) {
    const double a = std::abs(t);
    const double p =
        ((((((-0.0012624911 * a + 0.0066700901) * a - 0.0170881256) * a + 0.0308918810) * a - 0.0501743046) * a +
          0.0889789874) * a - 0.2145988016) * a + 1.5707963050;
    const double r = std::sqrt(1 - a) * p;
    return t < 0 ? kPi - r : r;
}

// Entry c (0 ≤ c ≤ U) of a row: the prefix sum P_c = Σ_{k<c} D_k ⊗ L_k (x·rgb,
// y·rgb, z·rgb) and the texels either side of it, D_{c−1} and D_c (cyclic
// over the U uniform blocks), in two cache lines: a run's end is one look-up.
// The sums are compensated (TwoSum, Knuth): P_c is the exact prefix sum
// rounded about once, so a difference of two next to a sun keeps ~1e-16 of
// the sun's term rather than ~1e-16 of the whole row's.
struct alignas(64) RunEntry {
    double p[9];
    double before[3], at[3];
};

void buildRow(const ProbeTexels& t, std::size_t first, int uniform, RunEntry* e) {
    double sum[9] = {}, comp[9] = {};
    for (int c = 0; c <= uniform; ++c) {
        const std::size_t k = first + (c < uniform ? c : 0), prev = first + (c > 0 ? c - 1 : uniform - 1);
        const double at[3] = {t.x[k], t.y[k], t.z[k]}, before[3] = {t.x[prev], t.y[prev], t.z[prev]};
        for (int a = 0; a < 3; ++a) e[c].at[a] = at[a], e[c].before[a] = before[a];
        for (int j = 0; j < 9; ++j) e[c].p[j] = sum[j] + comp[j];
        if (c == uniform) break;
        const double term[9] = {at[0] * t.r[k], at[0] * t.g[k], at[0] * t.b[k], at[1] * t.r[k], at[1] * t.g[k],
                                at[1] * t.b[k], at[2] * t.r[k], at[2] * t.g[k], at[2] * t.b[k]};
        for (int j = 0; j < 9; ++j) {
            const double next = sum[j] + term[j], back = next - sum[j];
            comp[j] += (sum[j] - (next - back)) + (term[j] - back);
            sum[j] = next;
        }
    }
}

// A unit normal as the runs use it.
struct RunNormal {
    double nx = 0, ny = 0, nz = 0;
    double psi = 0;  // atan2(n_z, n_x) in [0, 2π)
    double m = 0;    // n_y/ρ, ρ = |(n_x, n_z)| (±∞ at the poles)
    bool zero = true;
};

// ⌊v⌋ and ⌈v⌉ for |v| < 2³¹ without a libm call (x86-64's baseline has no roundsd).
inline int floorInt(double v) {
    const int i = int(v);
    return i - (v < i);
}
inline int ceilInt(double v) { return -floorInt(-v); }

// Σ max(0, n·D_k) L_k over one row's uniform blocks: the run of blocks
// [s, s+n) (mod U), summed from its prefix sums.
RGB rowIrradiance(const RunNormal& f, const RunEntry* e, int U, double invStep, double q) {
    auto faces = [&](const double* d) { return facing(f.nx, f.ny, f.nz, d[0], d[1], d[2]) > 0; };
    // The block whose centre is nearest longitude `angle` ∈ [0, 4π).
    auto nearest = [&](double angle) {
        if (angle >= 2 * kPi) angle -= 2 * kPi;
        return std::clamp(floorInt(angle * invStep), 0, U - 1);
    };
    int s = 0, n = 0;
    const double t = f.m * q;
    if (t > -1 && t < 1) {
        const double h = roughAcos(t);
        double lo = f.psi + h;
        if (lo >= 2 * kPi) lo -= 2 * kPi;
        const double hi = lo + 2 * (kPi - h);  // the arc (lo, hi), hi < 4π
        // Blocks with centres in (lo, min(hi, 2π)), then (wrapping) in [0, hi − 2π).
        const int c0 = floorInt(lo * invStep - 0.5) + 1;
        const int a1 = std::min(U, ceilInt(std::min(hi, 2 * kPi) * invStep - 0.5));
        const int nA = std::max(0, a1 - c0);
        int nB = hi > 2 * kPi ? std::clamp(ceilInt((hi - 2 * kPi) * invStep - 0.5), 0, U) : 0;
        if (nA > 0) nB = std::min(nB, c0);
        s = nA > 0 ? c0 : 0, n = std::min(U, nA + nB);
    } else if (t >= 1) {
        n = U;
    }
    // A row predicted empty or full is checked at the sinusoid's extreme.
    if (n == 0) {
        const int c = nearest(f.psi + kPi);
        if (faces(e[c].at)) s = c, n = 1;
    } else if (n == U) {
        const int c = nearest(f.psi);
        if (!faces(e[c].at)) s = c + 1 == U ? 0 : c + 1, n = U - 1;
    }
    // The run's end as an entry: D_{s+n−1} is e[end].before, D_{s+n} e[end].at.
    int end = s + n > U ? s + n - U : s + n;
    if (n > 0 && n < U) {
        // The start: back while the block before it faces n, or on while it does not.
        if (faces(e[s].at)) {
            while (n < U && faces(e[s].before)) s = s == 0 ? U - 1 : s - 1, ++n;
        } else {
            while (n > 0 && !faces(e[s].at)) s = s + 1 == U ? 0 : s + 1, --n;
        }
        // The end, likewise (entry U's `at` is block 0, entry 1's `before` too).
        if (n > 0 && n < U) {
            if (faces(e[end].before)) {
                while (n < U && faces(e[end].at)) end = end == U ? 1 : end + 1, ++n;
            } else {
                while (n > 0 && !faces(e[end].before)) end = end == 1 ? U : end - 1, --n;
            }
        }
    }
    if (n == 0) return {0, 0, 0};
    double sum[9];
    if (n < U && end > s)
        for (int j = 0; j < 9; ++j) sum[j] = e[end].p[j] - e[s].p[j];
    else if (n < U)
        for (int j = 0; j < 9; ++j) sum[j] = (e[U].p[j] - e[s].p[j]) + e[end].p[j];
    else
        for (int j = 0; j < 9; ++j) sum[j] = e[U].p[j];
    return {f.nx * sum[0] + f.ny * sum[3] + f.nz * sum[6], f.nx * sum[1] + f.ny * sum[4] + f.nz * sum[7],
            f.nx * sum[2] + f.ny * sum[5] + f.nz * sum[8]};
}

std::vector<RGB> latlongIrradiance(const ProbeTexels& t, const std::vector<Vec3>& normals) {
    const int U = t.uniform;
    std::vector<RunNormal> run(normals.size());
    tbb::parallel_for(std::size_t(0), normals.size(), [&](std::size_t i) {
        const Vec3 u = unitNormal(normals[i]);
        if (u == Vec3{0, 0, 0}) return;
        RunNormal& f = run[i];
        f.nx = u[0], f.ny = u[1], f.nz = u[2], f.zero = false;
        f.psi = std::atan2(u[2], u[0]);
        if (f.psi < 0) f.psi += 2 * kPi;
        f.m = u[1] / std::hypot(u[0], u[2]);
    });
    std::vector<RGB> out(normals.size(), RGB{0, 0, 0});
    // Bands of rows whose tables (512 KiB, a core's L2) stay in cache while every normal
    // reads them; each normal adds its rows in order, band after band.
    const std::size_t rowEntries = std::size_t(U) + 1;
    const int band = int(std::max<std::size_t>(1, (std::size_t(1) << 19) / (rowEntries * sizeof(RunEntry))));
    std::vector<RunEntry> table(rowEntries * std::min(band, t.rows));
    std::vector<double> q(std::min(band, t.rows));
    constexpr std::size_t kNormals = 64;
    for (int r0 = 0; r0 < t.rows; r0 += band) {
        const int r1 = std::min(t.rows, r0 + band);
        if (U > 0)
            tbb::parallel_for(r0, r1, [&](int r) {
                const std::size_t first = std::size_t(r) * t.columns;
                buildRow(t, first, U, &table[(r - r0) * rowEntries]);
                q[r - r0] = t.y[first] / std::hypot(t.x[first], t.z[first]);  // Y/K
            });
        tbb::parallel_for(std::size_t(0), (normals.size() + kNormals - 1) / kNormals, [&](std::size_t chunk) {
            const std::size_t n0 = chunk * kNormals, n1 = std::min(normals.size(), n0 + kNormals);
            for (int r = r0; r < r1; ++r) {
                const RunEntry* e = &table[(r - r0) * rowEntries];
                for (std::size_t i = n0; i < n1; ++i) {
                    const RunNormal& f = run[i];
                    if (f.zero) continue;
                    RGB sum = U > 0 ? rowIrradiance(f, e, U, 1 / t.step, q[r - r0]) : RGB{0, 0, 0};
                    // The narrower last block (downsample not dividing W), texel by texel.
                    for (std::size_t k = std::size_t(r) * t.columns + U; k < std::size_t(r + 1) * t.columns; ++k) {
                        const double d = facing(f.nx, f.ny, f.nz, t.x[k], t.y[k], t.z[k]);
                        if (d > 0) sum[0] += d * t.r[k], sum[1] += d * t.g[k], sum[2] += d * t.b[k];
                    }
                    for (int c = 0; c < 3; ++c) out[i][c] += sum[c];
                }
            }
        });
    }
    return out;
}

}  // namespace

std::vector<RGB> bruteForceIrradiance(const ProbeTexels& t, const std::vector<Vec3>& normals) {
    std::vector<RGB> out(normals.size(), RGB{0, 0, 0});
    const double *x = t.x.data(), *y = t.y.data(), *z = t.z.data(), *lr = t.r.data(), *lg = t.g.data(), *lb = t.b.data();
    const std::size_t count = t.size();
    // Cache tiling: a chunk of normals walks the texels a block at a time, so
    // each block (6 arrays × 2048 doubles = 96 KiB) is read from cache by
    // every normal of the chunk instead of from memory.
    constexpr std::size_t kNormals = 32, kTexels = 2048;
    tbb::parallel_for(std::size_t(0), (normals.size() + kNormals - 1) / kNormals, [&](std::size_t chunk) {
        const std::size_t n0 = chunk * kNormals, n1 = std::min(normals.size(), n0 + kNormals);
        std::array<Vec3, kNormals> unit{};
        for (std::size_t i = n0; i < n1; ++i) unit[i - n0] = unitNormal(normals[i]);
        for (std::size_t k0 = 0; k0 < count; k0 += kTexels) {
            const std::size_t k1 = std::min(count, k0 + kTexels);
            for (std::size_t i = n0; i < n1; ++i) {
                const double nx = unit[i - n0][0], ny = unit[i - n0][1], nz = unit[i - n0][2];
                const RGB e = blockIrradiance(x + k0, y + k0, z + k0, lr + k0, lg + k0, lb + k0, k1 - k0, nx, ny, nz);
                for (int c = 0; c < 3; ++c) out[i][c] += e[c];
            }
        }
    });
    return out;
}

std::vector<RGB> exactIrradiance(const ProbeTexels& t, const std::vector<Vec3>& normals) {
    return t.rows > 0 ? latlongIrradiance(t, normals) : bruteForceIrradiance(t, normals);
}

std::vector<RGB> shIrradiance(const SHCoefficients& sh, const std::vector<Vec3>& normals) {
    std::vector<RGB> out(normals.size(), RGB{0, 0, 0});
    tbb::parallel_for(std::size_t(0), normals.size(), [&](std::size_t i) {
        const Vec3& n = normals[i];
        if (n[0] == 0 && n[1] == 0 && n[2] == 0) return;
        out[i] = irradianceAt(sh, n[0], n[1], n[2]);
    });
    return out;
}

std::vector<Vec3> layoutDirections(Layout layout, int w, int h) {
    std::vector<Vec3> d(std::size_t(w) * h, Vec3{0, 0, 0});
    tbb::parallel_for(0, h, [&](int r) {
        for (int c = 0; c < w; ++c) {
            const Texel t = texelGeometry(layout, c, r, w, h);
            if (t.solidAngle > 0) d[std::size_t(r) * w + c] = t.direction;
        }
    });
    return d;
}

IrradianceError relativeError(const std::vector<RGB>& approx, const std::vector<RGB>& exact) {
    IrradianceError e;
    double sum = 0, sumSq = 0, diff = 0, diffSq = 0;
    for (std::size_t i = 0; i < exact.size(); ++i) {
        const double ref = luminance(exact[i]), d = std::abs(luminance(approx[i]) - ref);
        sum += std::abs(ref), sumSq += ref * ref, diff += d, diffSq += d * d;
        if (ref > 0) e.max = std::max(e.max, d / ref);
    }
    if (sum > 0) e.mean = diff / sum, e.rms = std::sqrt(diffSq / sumSq);
    return e;
}

}  // namespace shbake
