#include "shbake/core/rotation.h"

#include <cmath>
#include <numbers>

#include "shbake/core/sh.h"

namespace shbake {

namespace {
// cos and sin of an angle in degrees, exact at multiples of 90° so that
// quarter turns permute coefficients without round-off.
void cosSinDegrees(double deg, double& c, double& s) {
    const double q = deg / 90.0;
    if (q == std::round(q)) {
        const int k = ((int(std::fmod(q, 4.0)) % 4) + 4) % 4;
        const double cs[4] = {1, 0, -1, 0}, sn[4] = {0, 1, 0, -1};
        c = cs[k], s = sn[k];
        return;
    }
    const double rad = deg * std::numbers::pi / 180.0;
    c = std::cos(rad), s = std::sin(rad);
}
}  // namespace

Mat3 rotationY(double degrees) {
    double c, s;
    cosSinDegrees(degrees, c, s);
    return {{{c, 0, s}, {0, 1, 0}, {-s, 0, c}}};
}

Mat3 rotationYawPitchRoll(double yawDeg, double pitchDeg, double rollDeg) {
    double c, s;
    cosSinDegrees(pitchDeg, c, s);
    const Mat3 rx{{{1, 0, 0}, {0, c, -s}, {0, s, c}}};
    cosSinDegrees(rollDeg, c, s);
    const Mat3 rz{{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}};
    return multiply(rz, multiply(rx, rotationY(yawDeg)));
}

// D_l[m][m'] = ∫ Y_lm(R s) Y_lm'(s) ds. The integrand of band l is a
// polynomial of degree 2l on the sphere, integrated exactly by Gauss–Legendre
// with lmax+1 nodes in z (exact to degree 2lmax+1) times 2lmax+1 uniform
// nodes in φ (exact for trigonometric degree 2lmax). Then f(R⁻¹s) has
// coefficients D f, because ∫ f(R⁻¹s) Y(s) ds = ∫ f(t) Y(R t) dt.
SHRotation::SHRotation(const Mat3& r, int lmax) : lmax_(lmax), bands_(lmax + 1) {
    for (int l = 0; l <= lmax; ++l) bands_[l].assign((2 * l + 1) * (2 * l + 1), 0.0);
    if (r == identityMat3()) {  // exact, rather than identity to round-off
        for (int l = 0; l <= lmax; ++l)
            for (int a = 0; a < 2 * l + 1; ++a) bands_[l][a * (2 * l + 1) + a] = 1.0;
        return;
    }
    const int nz = lmax + 1, nphi = 2 * lmax + 1;
    std::vector<double> zs, wz;
    gaussLegendre(nz, zs, wz);
    std::vector<double> ys(shCount(lmax)), yr(shCount(lmax));
    for (int i = 0; i < nz; ++i) {
        const double st = std::sqrt(std::max(0.0, 1 - zs[i] * zs[i]));
        for (int j = 0; j < nphi; ++j) {
            const double phi = 2 * std::numbers::pi * j / nphi;
            const double s[3] = {st * std::cos(phi), st * std::sin(phi), zs[i]};
            double rs[3];
            for (int k = 0; k < 3; ++k) rs[k] = r[k][0] * s[0] + r[k][1] * s[1] + r[k][2] * s[2];
            evalSH(lmax, s[0], s[1], s[2], ys);
            evalSH(lmax, rs[0], rs[1], rs[2], yr);
            const double w = wz[i] * 2 * std::numbers::pi / nphi;
            for (int l = 0; l <= lmax; ++l) {
                const int n = 2 * l + 1, base = l * l;
                double* d = bands_[l].data();
                for (int a = 0; a < n; ++a) {
                    const double wa = w * yr[base + a];
                    for (int b = 0; b < n; ++b) d[a * n + b] += wa * ys[base + b];
                }
            }
        }
    }
}

void SHRotation::apply(std::vector<double>& coeffs, int channels) const {
    std::vector<double> tmp;
    for (int l = 0; l <= lmax_; ++l) {
        const int n = 2 * l + 1, base = l * l;
        tmp.assign(std::size_t(n) * channels, 0.0);
        const double* d = bands_[l].data();
        for (int a = 0; a < n; ++a)
            for (int b = 0; b < n; ++b)
                for (int c = 0; c < channels; ++c) tmp[a * channels + c] += d[a * n + b] * coeffs[(base + b) * channels + c];
        std::copy(tmp.begin(), tmp.end(), coeffs.begin() + std::ptrdiff_t(base) * channels);
    }
}

}  // namespace shbake
