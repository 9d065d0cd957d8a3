#include "shbake/core/sh.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <type_traits>

#include "shbake/core/error.h"
#include "shbake/core/rotation.h"

namespace shbake {

namespace {

// Q_l^m(z) = N_lm P_l^m(z) / sin^m θ with N_lm the orthonormalising factor
// √((2l+1)/(4π) (l−m)!/(l+m)!) and P_l^m without the Condon–Shortley phase.
// Recurrences (no factorials):
//   Q_0^0 = 1/√(4π),  Q_m^m = √((2m+1)/(2m)) Q_{m−1}^{m−1},
//   Q_{m+1}^m = √(2m+3) z Q_m^m,
//   Q_l^m = a_lm (z Q_{l−1}^m − b_lm Q_{l−2}^m),
//   a_lm = √((4l²−1)/(l²−m²)),  b_lm = √(((l−1)²−m²)/(4(l−1)²−1)).
// The constants depend on (l, m) only: computed once, by the same
// expressions for every evaluation, so no square root is left per direction.
struct Recurrence {
    double qmm[kMaxLmax + 1];              // Q_m^m
    double c[kMaxLmax + 1];                // √(2m+3)
    double a[legendreCount(kMaxLmax)];     // a_lm at legendreIndex(l, m), l ≥ m+2
    double b[legendreCount(kMaxLmax)];     // b_lm likewise
    Recurrence() {
        double q = 0.5 / std::sqrt(std::numbers::pi);
        for (int m = 0; m <= kMaxLmax; ++m) {
            if (m > 0) q *= std::sqrt((2.0 * m + 1.0) / (2.0 * m));
            qmm[m] = q;
            c[m] = std::sqrt(2.0 * m + 3.0);
            for (int l = m + 2; l <= kMaxLmax; ++l) {
                const double l2 = double(l) * l, m2 = double(m) * m, lm1 = double(l - 1) * (l - 1);
                a[legendreIndex(l, m)] = std::sqrt((4.0 * l2 - 1.0) / (l2 - m2));
                b[legendreIndex(l, m)] = std::sqrt((lm1 - m2) / (4.0 * lm1 - 1.0));
            }
        }
    }
};
const Recurrence& recurrence() {
    static const Recurrence r;
    return r;
}

// The basis for B unit directions at once (structure of arrays, so the
// per-direction arithmetic vectorises): Y_l0 = Q_l^0, and for m > 0
// Y_l±m = (√2 Q_l^m) · {Re, Im}((x + iy)^m), (x + iy)^m built by complex
// multiplication. Lmax is an int, or std::integral_constant for a fixed
// lmax (loops unrolled). put(i, q) stores the B values of index i.
template <int B, class Lmax, class Put>
inline void evalBlock(Lmax lmax, const double* x, const double* y, const double* z, Put&& put) {
    const Recurrence& R = recurrence();
    double re[B], im[B], p1[B], p2[B], v[B], w[B];
    for (int k = 0; k < B; ++k) re[k] = 1, im[k] = 0;
    auto emit = [&](int l, int m, const double* q) {
        if (m == 0) {
            put(shIndex(l, 0), q);
            return;
        }
#pragma omp simd
        for (int k = 0; k < B; ++k) {
            const double s = std::numbers::sqrt2 * q[k];
            v[k] = s * re[k];
            w[k] = s * im[k];
        }
        put(shIndex(l, m), v);
        put(shIndex(l, -m), w);
    };
    for (int m = 0; m <= int(lmax); ++m) {
        if (m > 0)
#pragma omp simd
            for (int k = 0; k < B; ++k) {
                const double nre = re[k] * x[k] - im[k] * y[k];
                im[k] = re[k] * y[k] + im[k] * x[k];
                re[k] = nre;
            }
        for (int k = 0; k < B; ++k) p2[k] = R.qmm[m];
        emit(m, m, p2);
        if (m == int(lmax)) break;
        for (int k = 0; k < B; ++k) p1[k] = R.c[m] * z[k] * R.qmm[m];
        emit(m + 1, m, p1);
        for (int l = m + 2; l <= int(lmax); ++l) {
            const double a = R.a[legendreIndex(l, m)], b = R.b[legendreIndex(l, m)];
#pragma omp simd
            for (int k = 0; k < B; ++k) {
                const double q = a * (z[k] * p1[k] - b * p2[k]);
                p2[k] = p1[k];
                p1[k] = q;
            }
            emit(l, m, p1);
        }
    }
}

// One direction: out[i] = Y_i.
template <class Lmax>
void evalOne(Lmax lmax, double x, double y, double z, double* out) {
    evalBlock<1>(lmax, &x, &y, &z, [&](int i, const double* q) { out[i] = q[0]; });
}

// count directions, kBlock at a time; the last block padded with +Z.
template <int L>
void evalMany(std::size_t count, const double* xs, const double* ys, const double* zs, double* out) {
    constexpr int kBlock = 8, n = shCount(L);
    for (std::size_t k0 = 0; k0 < count; k0 += kBlock) {
        const int nb = int(std::min<std::size_t>(kBlock, count - k0));
        double x[kBlock], y[kBlock], z[kBlock];
        for (int k = 0; k < kBlock; ++k) {
            x[k] = k < nb ? xs[k0 + k] : 0.0;
            y[k] = k < nb ? ys[k0 + k] : 0.0;
            z[k] = k < nb ? zs[k0 + k] : 1.0;
        }
        double* o = out + k0 * n;
        if (nb == kBlock)
            evalBlock<kBlock>(std::integral_constant<int, L>{}, x, y, z, [&](int i, const double* q) {
                for (int k = 0; k < kBlock; ++k) o[k * n + i] = q[k];
            });
        else
            evalBlock<kBlock>(std::integral_constant<int, L>{}, x, y, z, [&](int i, const double* q) {
                for (int k = 0; k < nb; ++k) o[k * n + i] = q[k];
            });
    }
}

// Calls f(std::integral_constant<int, L>) for lmax = L ≤ kMaxFixedLmax;
// false for a larger lmax.
constexpr int kMaxFixedLmax = 8;
template <class F, int L = 0>
bool withFixedLmax(int lmax, F&& f) {
    if constexpr (L > kMaxFixedLmax) {
        return false;
    } else {
        if (lmax == L) {
            f(std::integral_constant<int, L>{});
            return true;
        }
        return withFixedLmax<F, L + 1>(lmax, std::forward<F>(f));
    }
}

}  // namespace

void evalLegendreQ(int lmax, double z, std::span<double> out) {
    const Recurrence& R = recurrence();
    for (int m = 0; m <= lmax; ++m) {
        out[legendreIndex(m, m)] = R.qmm[m];
        if (m == lmax) break;
        double prev2 = R.qmm[m];
        double prev1 = R.c[m] * z * R.qmm[m];
        out[legendreIndex(m + 1, m)] = prev1;
        for (int l = m + 2; l <= lmax; ++l) {
            const double q = R.a[legendreIndex(l, m)] * (z * prev1 - R.b[legendreIndex(l, m)] * prev2);
            out[legendreIndex(l, m)] = q;
            prev2 = prev1;
            prev1 = q;
        }
    }
}

void evalSH(int lmax, double x, double y, double z, std::span<double> out) {
    // Scale by the largest component first so tiny and huge vectors neither
    // underflow nor overflow when squared.
    const double big = std::max({std::abs(x), std::abs(y), std::abs(z)});
    if (big > 0 && std::isfinite(big)) x /= big, y /= big, z /= big;
    const double len = std::sqrt(x * x + y * y + z * z);
    if (!(big > 0) || !std::isfinite(big) || !std::isfinite(len)) {
        out[0] = 0.5 / std::sqrt(std::numbers::pi);
        for (int i = 1; i < shCount(lmax); ++i) out[i] = 0;
        return;
    }
    x /= len, y /= len, z /= len;
    if (!withFixedLmax(lmax, [&](auto L) { evalOne(L, x, y, z, out.data()); })) evalOne(lmax, x, y, z, out.data());
}

std::vector<double> evalSH(int lmax, double x, double y, double z) {
    std::vector<double> out(shCount(lmax));
    evalSH(lmax, x, y, z, out);
    return out;
}

void evalSHUnit(int lmax, std::size_t count, const double* x, const double* y, const double* z, double* out) {
    // Blocks of 8 directions up to lmax 6; from 7 on the block's working set
    // outgrows the registers and one direction at a time is faster
    // (lmax 8: 126 against 147 ns a direction, one thread).
    if (withFixedLmax(lmax, [&](auto L) {
            if constexpr (decltype(L)::value <= 6)
                evalMany<decltype(L)::value>(count, x, y, z, out);
            else
                for (std::size_t k = 0; k < count; ++k) evalOne(L, x[k], y[k], z[k], out + k * shCount(L));
        }))
        return;
    for (std::size_t k = 0; k < count; ++k) evalOne(lmax, x[k], y[k], z[k], out + k * shCount(lmax));
}

double cosineLobe(int l) {
    const double pi = std::numbers::pi;
    if (l == 0) return pi;
    if (l == 1) return 2.0 * pi / 3.0;
    if (l % 2 == 1) return 0.0;
    // r_k = (2k)! / (2^{2k} (k!)²) for l = 2k, via r_k = r_{k−1} (2k−1)/(2k).
    double ratio = 1.0;
    for (int k = 1; k <= l / 2; ++k) ratio *= (2.0 * k - 1.0) / (2.0 * k);
    const double sign = (l / 2 - 1) % 2 == 0 ? 1.0 : -1.0;
    return 2.0 * pi * sign / ((l + 2.0) * (l - 1.0)) * ratio;
}

Mat3 EulerZYZ::matrix() const {
    const Mat3 za{{{cosAlpha, -sinAlpha, 0}, {sinAlpha, cosAlpha, 0}, {0, 0, 1}}};
    const Mat3 yb{{{cosBeta, 0, sinBeta}, {0, 1, 0}, {-sinBeta, 0, cosBeta}}};
    const Mat3 zg{{{cosGamma, -sinGamma, 0}, {sinGamma, cosGamma, 0}, {0, 0, 1}}};
    return multiply(za, multiply(yb, zg));
}

SHEulerRotation::SHEulerRotation(int lmax) : lmax_(lmax) {
    if (lmax < 0 || lmax > kMaxLmax) throw Error("", "lmax " + std::to_string(lmax) + " is outside 0..64");
    const SHRotation quarter(rotationYawPitchRoll(0, 90, 0), lmax);  // Rx(90°), its matrix exact
    for (int l = 0; l <= lmax; ++l) j_.insert(j_.end(), quarter.band(l).begin(), quarter.band(l).end());
}

namespace {

// cos mθ and sin mθ, m = 0 .. lmax, by complex multiplication.
void anglePowers(int lmax, double c, double s, double* cm, double* sm) {
    cm[0] = 1, sm[0] = 0;
    for (int m = 1; m <= lmax; ++m) cm[m] = cm[m - 1] * c - sm[m - 1] * s, sm[m] = sm[m - 1] * c + cm[m - 1] * s;
}

// Z(θ) on band l, in place, on the values v[k * stride] (a vector, or a
// column of a row-major block): (Y_lm, Y_l−m) at positions l + m and l − m.
void turn(int l, const double* cm, const double* sm, double* v, int stride = 1) {
    for (int m = 1; m <= l; ++m) {
        double &p = v[(l + m) * stride], &q = v[(l - m) * stride];
        const double a = p, b = q;
        p = cm[m] * a - sm[m] * b;
        q = sm[m] * a + cm[m] * b;
    }
}

}  // namespace

void SHEulerRotation::apply(const EulerZYZ& r, const double* in, double* out) const {
    double ca[kMaxLmax + 1], sa[kMaxLmax + 1], cb[kMaxLmax + 1], sb[kMaxLmax + 1], cg[kMaxLmax + 1], sg[kMaxLmax + 1];
    anglePowers(lmax_, r.cosAlpha, r.sinAlpha, ca, sa);
    anglePowers(lmax_, r.cosBeta, r.sinBeta, cb, sb);
    anglePowers(lmax_, r.cosGamma, r.sinGamma, cg, sg);
    const double* J = j_.data();
    for (int l = 0; l <= lmax_; ++l) {
        const int n = 2 * l + 1;
        const double* src = in + l * l;
        double a[2 * kMaxLmax + 1], b[2 * kMaxLmax + 1];
        for (int k = 0; k < n; ++k) a[k] = src[k];
        turn(l, cg, sg, a);
        for (int row = 0; row < n; ++row) {
            double sum = 0;
            for (int k = 0; k < n; ++k) sum += J[row * n + k] * a[k];
            b[row] = sum;
        }
        turn(l, cb, sb, b);
        for (int k = 0; k < n; ++k) a[k] = 0;
        for (int row = 0; row < n; ++row)
            for (int k = 0; k < n; ++k) a[k] += J[row * n + k] * b[row];
        turn(l, ca, sa, a);
        for (int k = 0; k < n; ++k) out[l * l + k] = a[k];
        J += n * n;
    }
}

void SHEulerRotation::matrix(const EulerZYZ& r, double* blocks) const {
    double ca[kMaxLmax + 1], sa[kMaxLmax + 1], cb[kMaxLmax + 1], sb[kMaxLmax + 1], cg[kMaxLmax + 1], sg[kMaxLmax + 1];
    anglePowers(lmax_, r.cosAlpha, r.sinAlpha, ca, sa);
    anglePowers(lmax_, r.cosBeta, r.sinBeta, cb, sb);
    anglePowers(lmax_, r.cosGamma, r.sinGamma, cg, sg);
    // X = Z(β) J Z(γ) in D's block (Z(γ)ᵀ = Z(−γ) on J's rows, Z(β) on the
    // columns), then column by column Jᵀ X, then Z(α) on the columns:
    // D_l = Z(α) Jᵀ Z(β) J Z(γ).
    double sgNeg[kMaxLmax + 1];
    for (int m = 0; m <= lmax_; ++m) sgNeg[m] = -sg[m];
    const double* J = j_.data();
    double* D = blocks;
    for (int l = 0; l <= lmax_; ++l) {
        const int n = 2 * l + 1;
        std::copy(J, J + n * n, D);
        for (int row = 0; row < n; ++row) turn(l, cg, sgNeg, &D[row * n]);
        for (int k = 0; k < n; ++k) turn(l, cb, sb, &D[k], n);
        for (int k = 0; k < n; ++k) {
            double column[2 * kMaxLmax + 1];
            for (int i = 0; i < n; ++i) {
                double sum = 0;
                for (int row = 0; row < n; ++row) sum += J[row * n + i] * D[row * n + k];
                column[i] = sum;
            }
            for (int i = 0; i < n; ++i) D[i * n + k] = column[i];
        }
        for (int k = 0; k < n; ++k) turn(l, ca, sa, &D[k], n);
        J += n * n;
        D += n * n;
    }
}

}  // namespace shbake
