#include "shbake/lighting/irradiance.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <emmintrin.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"

namespace shbake {

namespace {

// Reads a probe a band of block rows at a time (~16K pixels: their pixels and
// sums stay in cache and are reused, rather than tens of MB touched once), in
// order, each band's blocks summed in parallel: each block by one thread, in
// a fixed order.
class TexelBands {
public:
    TexelBands(ProbeReader& probe, int n) : probe_(probe), h_(probe.header()), n_(std::max(1, n)) {
        bw_ = (h_.width + n_ - 1) / n_, bh_ = (h_.height + n_ - 1) / n_;
        latlong_ = h_.layout == Layout::LatLong;
        // A lat-long texel (c, r) is texel (0, r) turned by α_c = 2πc/W about +Y,
        // (x, y, z) → (x cos α − z sin α, y, z cos α + x sin α): one sincos per
        // column instead of texelGeometry's trigonometry per texel.
        if (latlong_)
            for (int c = 0; c < h_.width; ++c) {
                const double a = 2 * std::numbers::pi * c / h_.width;
                cosA_.push_back(std::cos(a)), sinA_.push_back(std::sin(a));
            }
        bandBlocks_ = std::max(1, int((std::size_t(1) << 14) / (std::size_t(h_.width) * n_)));
    }
    std::size_t blocks() const { return std::size_t(bw_) * bh_; }

    // Appends the next band's texels to t; false when every band has been read.
    // A lat-long band of complete rows is described in t's row fields.
    bool next(ProbeTexels& t) {
        if (b0_ >= bh_) return false;
        const int b0 = b0_, b1 = std::min(bh_, b0 + bandBlocks_), y0 = b0 * n_, rows = std::min(h_.height, b1 * n_) - y0;
        b0_ = b1;
        probe_.readRows(y0, rows, rgb_);
        if (latlong_ && n_ == 1) return nextTexels(t, y0, rows);
        acc_.assign(std::size_t(b1 - b0) * bw_, {});
        tbb::parallel_for(b0, b1, [&](int b) {
            std::array<double, 7>* row = &acc_[std::size_t(b - b0) * bw_];
            for (int y = b * n_; y < std::min(h_.height, (b + 1) * n_); ++y) {
                const Texel first = latlong_ ? texelGeometry(h_.layout, 0, y, h_.width, h_.height) : Texel{};
                for (int c = 0; c < h_.width; ++c) {
                    Texel tx = first;
                    if (latlong_) {
                        const Vec3& v = first.vector;
                        tx.vector = {v[0] * cosA_[c] - v[2] * sinA_[c], v[1], v[2] * cosA_[c] + v[0] * sinA_[c]};
                    } else {
                        tx = texelGeometry(h_.layout, c, y, h_.width, h_.height);
                    }
                    if (tx.solidAngle == 0) continue;
                    auto& a = row[c / n_];
                    const float* px = &rgb_[(std::size_t(y - y0) * h_.width + c) * 3];
                    for (int k = 0; k < 3; ++k) {
                        a[k] += tx.vector[k];
                        a[3 + k] += px[k] * tx.solidAngle;
                    }
                    a[6] += tx.solidAngle;
                }
            }
        });
        const std::size_t before = t.size();
        for (const auto& a : acc_) {
            if (a[6] == 0) continue;
            t.x.push_back(a[0]), t.y.push_back(a[1]), t.z.push_back(a[2]);
            t.r.push_back(a[3] / a[6]), t.g.push_back(a[4] / a[6]), t.b.push_back(a[5] / a[6]);
        }
        if (latlong_ && t.size() - before == std::size_t(b1 - b0) * bw_ && (before == 0 || t.rows > 0))
            t.rows += b1 - b0, t.columns = bw_, t.uniform = h_.width / n_, t.step = 2 * std::numbers::pi * n_ / h_.width;
        else
            t.rows = 0;
        return true;
    }

    // A lat-long probe without downsampling, as pixels: reads the next
    // `count` rows (fewer at the end), rows y0 … y0 + rows − 1, into rgb;
    // false when every row has been read.
    bool nextPixelRows(int count, int& y0, int& rows, std::vector<float>& rgb) {
        if (b0_ >= h_.height) return false;
        y0 = b0_, rows = std::min(count, h_.height - y0);
        b0_ += rows;
        probe_.readRows(y0, rows, rgb);
        return true;
    }
    // Row y0 + r of such a read into rgb: its first texel's vector, the
    // columns' turns and its pixels (RowTexels).
    template <class Row>
    void pixelRow(int y0, int r, const std::vector<float>& rgb, Row& row) const {
        row.v = texelGeometry(h_.layout, 0, y0 + r, h_.width, h_.height).vector;
        row.cosA = cosA_.data(), row.sinA = sinA_.data(), row.px = &rgb[std::size_t(r) * h_.width * 3];
    }

private:
    // A lat-long band without downsampling: each block is one texel, so D
    // is the texel's turned vector and L its pixel (no sums, no division).
    bool nextTexels(ProbeTexels& t, int y0, int rows) {
        const std::size_t w = h_.width, before = t.size(), count = std::size_t(rows) * w;
        for (auto* v : {&t.x, &t.y, &t.z, &t.r, &t.g, &t.b}) v->resize(before + count);
        tbb::parallel_for(0, rows, [&](int r) {
            // Every lat-long texel has a solid angle > 0 (layout.cpp), so every one is kept.
            const Vec3 v = texelGeometry(h_.layout, 0, y0 + r, h_.width, h_.height).vector;
            const std::size_t at = before + std::size_t(r) * w;
            double *x = &t.x[at], *y = &t.y[at], *z = &t.z[at], *lr = &t.r[at], *lg = &t.g[at], *lb = &t.b[at];
            const float* px = &rgb_[std::size_t(r) * w * 3];
            for (std::size_t c = 0; c < w; ++c) {
                x[c] = v[0] * cosA_[c] - v[2] * sinA_[c], y[c] = v[1], z[c] = v[2] * cosA_[c] + v[0] * sinA_[c];
                lr[c] = px[3 * c], lg[c] = px[3 * c + 1], lb[c] = px[3 * c + 2];
            }
        });
        if (before == 0 || t.rows > 0) t.rows += rows, t.columns = int(w), t.uniform = int(w), t.step = 2 * std::numbers::pi / w;
        return true;
    }

    ProbeReader& probe_;
    const ProbeHeader& h_;
    int n_, bw_, bh_, bandBlocks_, b0_ = 0;
    bool latlong_;
    std::vector<double> cosA_, sinA_;
    std::vector<float> rgb_;
    std::vector<std::array<double, 7>> acc_;  // Σ D (3), Σ LΔω (3), Σ Δω
};

}  // namespace

ProbeTexels gatherTexels(ProbeReader& probe, int n) {
    TexelBands bands(probe, n);
    ProbeTexels t;
    for (auto* v : {&t.x, &t.y, &t.z, &t.r, &t.g, &t.b}) v->reserve(bands.blocks());
    while (bands.next(t)) {
    }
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
#undef SHBAKE_BLOCK_KERNEL

// ---------------------------------------------------------------------------
// Lat-long probes: one run of columns per row.
//
// A uniform block c of a row spans the longitudes [c·Δ, (c+1)·Δ) and the
// colatitudes [θ0, θ1], so (layout.cpp's ∫ω dω) D_c = (−K cos φ_c, Y, −K sin φ_c)
// with φ_c = (c+½)Δ, K = 2a sin(Δ/2) > 0 and Y the same for the whole row. For
// a unit normal n = (ρ cos ψ, n_y, ρ sin ψ), n·D_c = −Kρ cos(φ_c − ψ) + n_y Y,
// which is > 0 exactly when cos(φ_c − ψ) < t = n_y Y/(Kρ): the columns whose
// centres lie in the arc (ψ + h, ψ + 2π − h), h = acos t, one run around the
// circle.
//
// Where that arc's ends are at least kMargin (radians) from every column
// centre and the horizon is not nearly tangent to the row (|t| ≤ 1 − kTangent),
// the prediction decides every texel as facing() on the stored D does, and
// the run is taken as predicted: the prediction's angle errs by at most
// ~2.1e-8 rad (roughAcos 2e-8; t's rounding, at most ~1e-15, amplified by
// 1/sin h ≤ 1/√(2·kTangent) ≈ 700; ψ and the scaling to columns ~1e-15), so
// the nearest centre is ≥ 7.9e-8 rad from the true end, where
// |n·D| ≥ Kρ (sin h · 7.9e-8 − (7.9e-8)²/2) ≥ 1e-10 Kρ, while facing()'s
// rounding and the stored D's (turned by rounded sines, summed over blocks)
// are below ~1e-14 Kρ (|n_y Y| < Kρ when |t| < 1). Otherwise (about one row
// in 4000) the run's ends are moved texel by texel until n·D (facing(), on
// the stored D) is > 0 at both ends and ≤ 0 just outside them. Either way
// only texels that rounding puts on the wrong side of the horizon
// (|n·D| ~ 1e-16 |D|) can differ from the brute force's set.
constexpr double kMargin = 1e-7, kTangent = 1e-6;

// Entry c (0 ≤ c ≤ U) of a row's table: the prefix sum P_c = Σ_{k<c} D_k ⊗ L_k
// (x·rgb, y·rgb, z·rgb), 9 doubles. The sums are compensated (TwoSum, Knuth):
// P_c is the exact prefix sum rounded about once, so a difference of two
// next to a sun keeps ~1e-16 of the sun's term rather than ~1e-16 of the
// whole row's.
constexpr int kEntry = 9;

// Normals per task of the runs' kernel: all read each row's table in turn.
constexpr std::size_t kRunNormals = 64;

// Four doubles (GCC/Clang vector extension): one AVX register where the
// CPU has AVX2, two SSE2 ones otherwise. Every operation is elementwise
// IEEE arithmetic (no contraction: ISO C++, -ffp-contract=off), so each lane
// gets the same bits as the scalar expression, in either build.
typedef double V4 __attribute__((vector_size(32)));
// store4 takes a V4 by value and is always inlined, so GCC's note that AVX
// changes the calling convention of such functions does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

inline __attribute__((always_inline)) void store4(double* p, V4 v) { __builtin_memcpy(p, &v, sizeof v); }

// The table builder, built twice (AVX2 and baseline x86-64, chosen at run
// time by the CPU; the same bits either way, see V4). Clang cannot combine
// the clones with its sanitizers (blockIrradiance).
#ifdef __clang__
#define SHBAKE_TABLE_KERNEL
#else
#define SHBAKE_TABLE_KERNEL __attribute__((target_clones("avx2", "default")))
#endif

// One row's texels (blocks) c < U as the runs read them: D_c and L_c from
// ProbeTexels' arrays, or (x == nullptr) from a lat-long row's pixels, D_c
// being the row's first texel's vector v turned by column c's angle in
// TexelBands' expression (so the same bits as gatherTexels' arrays) and
// L_c the pixel's floats.
struct RowTexels {
    const double *x = nullptr, *y = nullptr, *z = nullptr, *r = nullptr, *g = nullptr, *b = nullptr;
    Vec3 v{};
    const double *cosA = nullptr, *sinA = nullptr;
    const float* px = nullptr;

    template <bool Pixels = false>
    inline __attribute__((always_inline)) Vec3 d(int c) const {
        if (Pixels || !x) return {v[0] * cosA[c] - v[2] * sinA[c], v[1], v[2] * cosA[c] + v[0] * sinA[c]};
        return {x[c], y[c], z[c]};
    }
    template <bool Pixels = false>
    inline __attribute__((always_inline)) Vec3 l(int c) const {
        if (Pixels || !x) return {px[3 * c], px[3 * c + 1], px[3 * c + 2]};
        return {r[c], g[c], b[c]};
    }
};

// Channels 0-3 and 4-7 four at a time, channel 8 alone: each lane does the
// scalar TwoSum's operations in its order.
template <bool Pixels>
inline __attribute__((always_inline)) void buildRowFrom(const RowTexels& in, int uniform, double* p) {
    V4 sum[2] = {}, comp[2] = {};
    double sum8 = 0, comp8 = 0;
    for (int c = 0;; ++c) {
        double* e = p + std::size_t(c) * kEntry;
        store4(e, sum[0] + comp[0]);
        store4(e + 4, sum[1] + comp[1]);
        e[8] = sum8 + comp8;
        if (c == uniform) break;
        const Vec3 dc = in.d<Pixels>(c), lc = in.l<Pixels>(c);
        const double x = dc[0], y = dc[1], z = dc[2], r = lc[0], g = lc[1], b = lc[2];
        const V4 term[2] = {V4{x, x, x, y} * V4{r, g, b, r}, V4{y, y, z, z} * V4{g, b, r, g}};
        for (int j = 0; j < 2; ++j) {
            const V4 next = sum[j] + term[j], back = next - sum[j];
            comp[j] += (sum[j] - (next - back)) + (term[j] - back);
            sum[j] = next;
        }
        const double term8 = z * b, next = sum8 + term8, back = next - sum8;
        comp8 += (sum8 - (next - back)) + (term8 - back);
        sum8 = next;
    }
}
SHBAKE_TABLE_KERNEL void buildRow(const RowTexels& in, int uniform, double* p) {
    if (in.x) buildRowFrom<false>(in, uniform, p);
    else buildRowFrom<true>(in, uniform, p);
}
#undef SHBAKE_TABLE_KERNEL

// A unit normal as the runs use it.
struct RunNormal {
    double nx = 0, ny = 0, nz = 0;
    double psi = 0;  // atan2(n_z, n_x) in [0, 2π)
    double m = 0;    // n_y/ρ, ρ = |(n_x, n_z)| (±∞ at the poles)
    bool zero = true;
};

// ⌊v⌋ for |v| < 2³¹ without a libm call (x86-64's baseline has no roundsd).
inline int floorInt(double v) {
    const int i = int(v);
    return i - (v < i);
}

// One row as the runs read it: its table, its texels (D for the checks),
// the texels of a narrower last block, and Y/K.
struct RunRow {
    const double* p = nullptr;      // (U + 1) entries
    RowTexels in;                   // the row's uniform blocks
    int U = 0;
    double invStep = 0, q = 0;
    std::size_t last0 = 0, last1 = 0;  // the narrower last block's texels in ProbeTexels (none when equal)
};

// Moves the run [s, s+n) (mod U) until it holds exactly the blocks that
// face n by facing(): the path of the rows that the prediction cannot decide.
void checkRun(const RunNormal& f, const RunRow& w, int& s, int& n) {
    const int U = w.U;
    auto faces = [&](int c) {
        c = c < 0 ? c + U : c >= U ? c - U : c;
        const Vec3 d = w.in.d(c);
        return facing(f.nx, f.ny, f.nz, d[0], d[1], d[2]) > 0;
    };
    // The block whose centre is nearest longitude `angle` ∈ [0, 4π).
    auto nearest = [&](double angle) {
        if (angle >= 2 * kPi) angle -= 2 * kPi;
        return std::clamp(floorInt(angle * w.invStep), 0, U - 1);
    };
    // A row predicted empty or full is checked at the sinusoid's extreme.
    if (n == 0) {
        const int c = nearest(f.psi + kPi);
        if (faces(c)) s = c, n = 1;
    } else if (n == U) {
        const int c = nearest(f.psi);
        if (!faces(c)) s = c + 1 == U ? 0 : c + 1, n = U - 1;
    }
    if (n == 0 || n == U) return;
    // The start: back while the block before it faces n, or on while it does not.
    if (faces(s)) {
        while (n < U && faces(s - 1)) s = s == 0 ? U - 1 : s - 1, ++n;
    } else {
        while (n > 0 && !faces(s)) s = s + 1 == U ? 0 : s + 1, --n;
    }
    if (n == 0 || n == U) return;
    // The end (block s + n, exclusive), likewise.
    if (faces(s + n - 1)) {
        while (n < U && faces(s + n)) ++n;
    } else {
        while (n > 0 && !faces(s + n - 1)) --n;
    }
}

// The sinusoid's part of a row's runs for normals [0, count) (m, psi, both
// readable up to an even count): t = m q and, where |t| < 1, the run's ends
// xlo < xhi in column units (h = roughAcos(t), lo = ψ + h mod 2π, xlo =
// lo/Δ − ½, xhi = xlo + 2(π − h)/Δ). roughAcos is acos to 2e-8 rad
// (Abramowitz & Stegun 4.4.46) at a third of std::acos's cost: it only says
// where a run's ends are, to within kMargin. Two normals at a time in SSE2
// (x86-64's baseline), the same operations in each lane.
struct RunEnds {
    double t[kRunNormals], xlo[kRunNormals], xhi[kRunNormals];
};
void runEnds(const double* m, const double* psi, std::size_t count, double q, double invStep, RunEnds& out) {
    const __m128d vq = _mm_set1_pd(q), inv = _mm_set1_pd(invStep), one = _mm_set1_pd(1), zero = _mm_setzero_pd();
    const __m128d pi = _mm_set1_pd(kPi), twoPi = _mm_set1_pd(2 * kPi), two = _mm_set1_pd(2), half = _mm_set1_pd(0.5);
    const __m128d signBit = _mm_set1_pd(-0.0);
    auto select = [](__m128d mask, __m128d a, __m128d b) { return _mm_or_pd(_mm_and_pd(mask, a), _mm_andnot_pd(mask, b)); };
    for (std::size_t i = 0; i < count; i += 2) {
        const __m128d t = _mm_mul_pd(_mm_loadu_pd(m + i), vq);
        // roughAcos of t clamped to [−1, 1] (a NaN t becomes 1; only |t| < 1 is used).
        const __m128d tc = _mm_max_pd(_mm_min_pd(t, one), _mm_set1_pd(-1));
        const __m128d a = _mm_andnot_pd(signBit, tc);
        __m128d p = _mm_mul_pd(_mm_set1_pd(-0.0012624911), a);
        p = _mm_mul_pd(_mm_add_pd(p, _mm_set1_pd(0.0066700901)), a);
        p = _mm_mul_pd(_mm_sub_pd(p, _mm_set1_pd(0.0170881256)), a);
        p = _mm_mul_pd(_mm_add_pd(p, _mm_set1_pd(0.0308918810)), a);
        p = _mm_mul_pd(_mm_sub_pd(p, _mm_set1_pd(0.0501743046)), a);
        p = _mm_mul_pd(_mm_add_pd(p, _mm_set1_pd(0.0889789874)), a);
        p = _mm_mul_pd(_mm_sub_pd(p, _mm_set1_pd(0.2145988016)), a);
        p = _mm_add_pd(p, _mm_set1_pd(1.5707963050));
        const __m128d r = _mm_mul_pd(_mm_sqrt_pd(_mm_sub_pd(one, a)), p);
        const __m128d h = select(_mm_cmplt_pd(tc, zero), _mm_sub_pd(pi, r), r);
        __m128d lo = _mm_add_pd(_mm_loadu_pd(psi + i), h);
        lo = select(_mm_cmpge_pd(lo, twoPi), _mm_sub_pd(lo, twoPi), lo);
        const __m128d xlo = _mm_sub_pd(_mm_mul_pd(lo, inv), half);
        _mm_storeu_pd(out.t + i, t);
        _mm_storeu_pd(out.xlo + i, xlo);
        _mm_storeu_pd(out.xhi + i, _mm_add_pd(xlo, _mm_mul_pd(_mm_mul_pd(two, _mm_sub_pd(pi, h)), inv)));
    }
}

// Σ max(0, n·D_k) L_k over one row's uniform blocks: the run of blocks
// [s, s+n) (mod U), summed from its prefix sums; `ends` from runEnds.
inline __attribute__((always_inline)) RGB rowIrradiance(const RunNormal& f, const RunRow& w, const RunEnds& ends, std::size_t i) {
    const int U = w.U;
    int s = 0, n = 0;
    bool decided;
    const double t = ends.t[i];
    if (t > -1 && t < 1) {
        // In column units (block c's centre at c, the circle `period` = 2π/Δ
        // around: U, or more when a narrower last block follows the uniform
        // ones), the run holds the blocks with x_lo < c < x_hi, then (wrapping)
        // those with c < x_hi − period.
        const double period = 2 * kPi * w.invStep;
        const double xlo = ends.xlo[i], xhi = ends.xhi[i];
        const double xw = xhi - period;
        const int a = floorInt(xlo), b = floorInt(xhi);
        const int nA = std::max(0, std::min(b, U - 1) - a);
        int nB = xhi >= period - 0.5 ? std::clamp(floorInt(xw) + 1, 0, U) : 0;
        if (nA > 0) nB = std::min(nB, a + 1);
        s = nA > 0 ? a + 1 : 0, n = std::min(U, nA + nB);
        // An end x ∈ [−½, period − ½) is clear of every centre by `margin`
        // columns: beyond U − ½ the nearest centres (U − 1 and 0) are ½ away.
        const double margin = kMargin * w.invStep;
        auto clear = [&](double x) {
            if (x >= U - 0.5) return true;
            const double f = x - floorInt(x);
            return f >= margin && f <= 1 - margin;
        };
        decided = std::abs(t) <= 1 - kTangent && clear(xlo) && clear(xhi >= period - 0.5 ? xw : xhi);
    } else {
        n = t >= 1 ? U : 0;
        // Beyond the tangent the extreme block's |n·D| ≥ 1e-9 Kρ, far above rounding.
        decided = std::abs(t) > 1 + 1e-9;
    }
    if (!decided) checkRun(f, w, s, n);
    if (n == 0) return {0, 0, 0};
    const double* p = w.p;
    const double* ps = p + std::size_t(s) * kEntry;
    double sum[kEntry];
    const int e = s + n;
    if (n == U) {
        for (int j = 0; j < kEntry; ++j) sum[j] = p[std::size_t(U) * kEntry + j];
    } else if (e <= U) {
        const double* pe = p + std::size_t(e) * kEntry;
        for (int j = 0; j < kEntry; ++j) sum[j] = pe[j] - ps[j];
    } else {
        const double *pu = p + std::size_t(U) * kEntry, *pe = p + std::size_t(e - U) * kEntry;
        for (int j = 0; j < kEntry; ++j) sum[j] = (pu[j] - ps[j]) + pe[j];
    }
    return {f.nx * sum[0] + f.ny * sum[3] + f.nz * sum[6], f.nx * sum[1] + f.ny * sum[4] + f.nz * sum[7],
            f.nx * sum[2] + f.ny * sum[5] + f.nz * sum[8]};
}

// The runs' sums of lat-long rows, added row after row to each normal's.
class RunKernel {
public:
    explicit RunKernel(const std::vector<Vec3>& normals)
        : run_(normals.size()), m_(normals.size() + 1, 0.0), psi_(normals.size() + 1, 0.0), out_(normals.size(), RGB{0, 0, 0}) {
        tbb::parallel_for(std::size_t(0), normals.size(), [&](std::size_t i) {
            const Vec3 u = unitNormal(normals[i]);
            if (u == Vec3{0, 0, 0}) return;
            RunNormal& f = run_[i];
            f.nx = u[0], f.ny = u[1], f.nz = u[2], f.zero = false;
            f.psi = std::atan2(u[2], u[0]);
            if (f.psi < 0) f.psi += 2 * kPi;
            f.m = u[1] / std::hypot(u[0], u[2]);
            m_[i] = f.m, psi_[i] = f.psi;
        });
    }

    // Rows per band: rows whose tables (≤ 512 KiB, a core's L2) stay in cache
    // while every normal reads them.
    static int bandRows(int uniform) {
        const std::size_t rowBytes = (std::size_t(uniform) + 1) * kEntry * sizeof(double);
        return int(std::max<std::size_t>(1, (std::size_t(1) << 19) / rowBytes));
    }

    // Adds the rows of t (t.rows complete lat-long rows) to every normal's sum.
    void add(const ProbeTexels& t) {
        addRows(t.rows, t.uniform, t.step, t, [&](int r, RunRow& row) {
            const std::size_t first = std::size_t(r) * t.columns;
            row.in.x = &t.x[first], row.in.y = &t.y[first], row.in.z = &t.z[first];
            row.in.r = &t.r[first], row.in.g = &t.g[first], row.in.b = &t.b[first];
            row.last0 = first + t.uniform, row.last1 = first + t.columns;
        });
    }

    // Adds `count` rows of `uniform` blocks each `step` wide in longitude;
    // texels(r, row) puts row r's texels into `row` (and any narrower last
    // block, whose texels are in `narrow`). Each normal adds its rows in order,
    // band after band.
    template <class Texels>
    void addRows(int count, int uniform, double step, const ProbeTexels& narrow, Texels texels) {
        const int U = uniform, band = bandRows(U);
        const std::size_t rowDoubles = (std::size_t(U) + 1) * kEntry;
        table_.resize(rowDoubles * std::min(band, count));
        rows_.resize(std::min(band, count));
        for (int r0 = 0; r0 < count; r0 += band) {
            const int r1 = std::min(count, r0 + band);
            tbb::parallel_for(r0, r1, [&](int r) {
                RunRow& row = rows_[r - r0];
                row = RunRow{};
                texels(r, row);
                row.p = &table_[(r - r0) * rowDoubles];
                row.U = U, row.invStep = 1 / step;
                if (U > 0) {
                    buildRow(row.in, U, &table_[(r - r0) * rowDoubles]);
                    const Vec3 d0 = row.in.d(0);
                    row.q = d0[1] / std::hypot(d0[0], d0[2]);  // q = Y/K
                }
            });
            tbb::parallel_for(std::size_t(0), (out_.size() + kRunNormals - 1) / kRunNormals, [&](std::size_t chunk) {
                const std::size_t n0 = chunk * kRunNormals, n1 = std::min(out_.size(), n0 + kRunNormals);
                RunEnds ends;
                for (int r = r0; r < r1; ++r) {
                    const RunRow& w = rows_[r - r0];
                    runEnds(&m_[n0], &psi_[n0], n1 - n0, w.q, w.invStep, ends);
                    for (std::size_t i = n0; i < n1; ++i) {
                        const RunNormal& f = run_[i];
                        if (f.zero) continue;
                        RGB sum = U > 0 ? rowIrradiance(f, w, ends, i - n0) : RGB{0, 0, 0};
                        // The narrower last block (downsample not dividing W), texel by texel.
                        for (std::size_t k = w.last0; k < w.last1; ++k) {
                            const double d = facing(f.nx, f.ny, f.nz, narrow.x[k], narrow.y[k], narrow.z[k]);
                            if (d > 0) sum[0] += d * narrow.r[k], sum[1] += d * narrow.g[k], sum[2] += d * narrow.b[k];
                        }
                        for (int c = 0; c < 3; ++c) out_[i][c] += sum[c];
                    }
                }
            });
        }
    }

    std::vector<RGB> result() && { return std::move(out_); }

private:
    std::vector<RunNormal> run_;
    std::vector<double> m_, psi_;  // run_'s m and psi, for runEnds (one more: an even count is read)
    std::vector<RGB> out_;
    std::vector<double> table_;
    std::vector<RunRow> rows_;
};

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
    if (t.rows == 0) return bruteForceIrradiance(t, normals);
    RunKernel kernel(normals);
    kernel.add(t);
    return std::move(kernel).result();
}

std::vector<RGB> exactIrradiance(ProbeReader& probe, int downsample, const std::vector<Vec3>& normals,
                                 std::size_t* texelCount) {
    if (probe.header().layout != Layout::LatLong) {
        const ProbeTexels t = gatherTexels(probe, downsample);
        if (texelCount) *texelCount = t.size();
        return exactIrradiance(t, normals);
    }
    // Band by band: the same rows, the same tables and the same order of
    // additions as exactIrradiance(gatherTexels(probe, downsample), normals).
    TexelBands bands(probe, downsample);
    RunKernel kernel(normals);
    std::size_t count = 0;
    if (downsample == 1) {
        // The tables straight from the pixels (no texel arrays), as many rows
        // at a time as the kernel's band; the next band is read (decoded)
        // while the kernel sums this one. The reads stay in order, one at a time.
        const int w = probe.header().width, read = RunKernel::bandRows(w);
        struct PixelBand {
            int y0 = 0, rows = 0;
            bool ok = false;
            std::vector<float> rgb;
        } current, next;
        current.ok = bands.nextPixelRows(read, current.y0, current.rows, current.rgb);
        while (current.ok) {
            tbb::task_group reading;
            reading.run([&] { next.ok = bands.nextPixelRows(read, next.y0, next.rows, next.rgb); });
            try {
                kernel.addRows(current.rows, w, 2 * kPi / w, ProbeTexels{},
                               [&](int r, RunRow& row) { bands.pixelRow(current.y0, r, current.rgb, row.in); });
            } catch (...) {
                reading.wait();
                throw;
            }
            reading.wait();  // rethrows the read's error (a non-finite pixel, a damaged block)
            count += std::size_t(current.rows) * w;
            std::swap(current, next);
        }
    } else {
        ProbeTexels band;
        for (;;) {
            for (auto* v : {&band.x, &band.y, &band.z, &band.r, &band.g, &band.b}) v->clear();
            band.rows = 0;
            if (!bands.next(band)) break;
            if (band.rows == 0) throw Error(probe.header().path, "a lat-long band without complete rows");
            kernel.add(band);
            count += band.size();
        }
    }
    if (texelCount) *texelCount = count;
    return std::move(kernel).result();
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
