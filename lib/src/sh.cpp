#include "shbake/sh.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace shbake {

// Q_l^m(z) = N_lm P_l^m(z) / sin^m θ with N_lm the orthonormalising factor
// √((2l+1)/(4π) (l−m)!/(l+m)!) and P_l^m without the Condon–Shortley phase.
// Recurrences (no factorials):
//   Q_0^0 = 1/√(4π),  Q_m^m = √((2m+1)/(2m)) Q_{m−1}^{m−1},
//   Q_{m+1}^m = √(2m+3) z Q_m^m,
//   Q_l^m = a_lm (z Q_{l−1}^m − b_lm Q_{l−2}^m),
//   a_lm = √((4l²−1)/(l²−m²)),  b_lm = √(((l−1)²−m²)/(4(l−1)²−1)).
void evalLegendreQ(int lmax, double z, std::span<double> out) {
    const double q00 = 0.5 / std::sqrt(std::numbers::pi);
    double qmm = q00;
    for (int m = 0; m <= lmax; ++m) {
        if (m > 0) qmm *= std::sqrt((2.0 * m + 1.0) / (2.0 * m));
        out[legendreIndex(m, m)] = qmm;
        if (m == lmax) break;
        double prev2 = qmm;
        double prev1 = std::sqrt(2.0 * m + 3.0) * z * qmm;
        out[legendreIndex(m + 1, m)] = prev1;
        for (int l = m + 2; l <= lmax; ++l) {
            const double l2 = double(l) * l, m2 = double(m) * m, lm1 = double(l - 1) * (l - 1);
            const double a = std::sqrt((4.0 * l2 - 1.0) / (l2 - m2));
            const double b = std::sqrt((lm1 - m2) / (4.0 * lm1 - 1.0));
            const double q = a * (z * prev1 - b * prev2);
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
    double q[legendreCount(kMaxLmax)];
    evalLegendreQ(lmax, z, q);
    // (x + iy)^m = sin^m θ e^{imφ}, built by complex multiplication.
    double re = 1, im = 0;
    for (int m = 0; m <= lmax; ++m) {
        if (m == 0) {
            for (int l = 0; l <= lmax; ++l) out[shIndex(l, 0)] = q[legendreIndex(l, 0)];
        } else {
            const double nre = re * x - im * y;
            im = re * y + im * x;
            re = nre;
            for (int l = m; l <= lmax; ++l) {
                const double s = std::numbers::sqrt2 * q[legendreIndex(l, m)];
                out[shIndex(l, m)] = s * re;
                out[shIndex(l, -m)] = s * im;
            }
        }
    }
}

std::vector<double> evalSH(int lmax, double x, double y, double z) {
    std::vector<double> out(shCount(lmax));
    evalSH(lmax, x, y, z, out);
    return out;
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

}  // namespace shbake
