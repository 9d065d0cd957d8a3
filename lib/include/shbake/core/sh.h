// Real spherical harmonics in shbake's one basis (SPEC §2):
//  - orthonormal over the sphere: ∫ Y_i Y_j dω = δ_ij;
//  - no Condon–Shortley phase (Y11 = +0.488603 x), as in Ramamoorthi &
//    Hanrahan 2001 and three.js;
//  - written as polynomials in the world-frame direction (x, y, z), +Z being
//    the polar axis of the Legendre factor (Y10 = 0.488603 z);
//  - index i = l(l+1) + m, so band l occupies [l², (l+1)²).
// Evaluation uses recurrences in double (no factorials, no trigonometry; the
// recurrence constants are tabulated once), stable to lmax 30+; lmax ≤ 8 is
// unrolled at compile time.
#pragma once
#include <cstddef>
#include <span>
#include <vector>

#include "shbake/core/math.h"

namespace shbake {

constexpr int kMaxLmax = 64;  // hard limit of the recurrences' tables

constexpr int shIndex(int l, int m) { return l * (l + 1) + m; }
constexpr int shCount(int lmax) { return (lmax + 1) * (lmax + 1); }

// Y_i(d) for i < shCount(lmax), written into `out` (size ≥ shCount(lmax)).
// d need not be unit length: it is normalised first. The zero vector (and a
// non-finite one) gives the directional average of each basis function:
// Y00 for i = 0 and 0 for every other index.
void evalSH(int lmax, double x, double y, double z, std::span<double> out);
std::vector<double> evalSH(int lmax, double x, double y, double z);

// The basis for `count` directions at once, for unit directions only (no
// normalisation, no zero-vector case): Y_i(x[k], y[k], z[k]) written to
// out[k * shCount(lmax) + i]. The arithmetic per direction is evalSH's after
// its normalisation, so the values are evalSH's bit for bit wherever that
// normalisation leaves the direction unchanged, and within its rounding
// (≤ 1e-14) otherwise. lmax ≤ 6 runs 8 directions per vectorised block.
void evalSHUnit(int lmax, std::size_t count, const double* x, const double* y, const double* z, double* out);

// The Legendre factors of the basis with the azimuthal part divided out:
// Q_l^m(z) for 0 ≤ m ≤ l ≤ lmax, stored at legendreIndex(l, m), such that
//   Y_l0 = Q_l^0(z),  Y_l±m = √2 Q_l^m(z) · {Re, Im}((x + i y)^m)  (m > 0).
// Q_l^m is a polynomial in z (the sin^m θ factor lives in (x + iy)^m).
constexpr int legendreIndex(int l, int m) { return l * (l + 1) / 2 + m; }
constexpr int legendreCount(int lmax) { return (lmax + 1) * (lmax + 2) / 2; }
void evalLegendreQ(int lmax, double z, std::span<double> out);

// Â_l, the clamped-cosine kernel max(cos θ, 0) in SH (Ramamoorthi & Hanrahan
// 2001, eq. 8): E_lm = Â_l L_lm. Â_0 = π, Â_1 = 2π/3, Â_l = 0 for odd l > 1,
// and for even l ≥ 2 Â_l = 2π (−1)^(l/2−1) / ((l+2)(l−1)) · l!/(2^l ((l/2)!)²),
// evaluated with the ratio l!/(2^l ((l/2)!)²) by recurrence (no overflow).
double cosineLobe(int l);

// A rotation by its zyz Euler angles, given by their cosines and sines:
// R = Rz(α) Ry(β) Rz(γ), right-handed, acting on column vectors.
struct EulerZYZ {
    double cosAlpha = 1, sinAlpha = 0, cosBeta = 1, sinBeta = 0, cosGamma = 1, sinGamma = 0;
    Mat3 matrix() const;
};

// The SH rotation of an EulerZYZ for bands 0..lmax: out = D(R) in with
// Y(R s) = D(R) Y(s) (rotation.h's D_l, band by band), as
// D(R) = Z(α) Jᵀ Z(β) J Z(γ): Z(θ) the rotation about +Z, which turns each
// pair (Y_lm, Y_l−m) by mθ, and J = D(Rx(90°)) (Ry(β) = Rx(90°)ᵀ Rz(β) Rx(90°)),
// tabulated once by SHRotation. Per call 2 Σ_l (2l+1)² multiply-adds plus
// 3 shCount(lmax): for lmax 4, 330 and 75. Orthogonal operations only, so
// accurate to round-off (≤ 1e-14 per coefficient for |in| ≤ 1, sh_test).
class SHEulerRotation {
public:
    explicit SHEulerRotation(int lmax);
    int lmax() const { return lmax_; }
    // in and out hold shCount(lmax) values; they must not overlap.
    void apply(const EulerZYZ& r, const double* in, double* out) const;
    // D(R) itself: its band blocks D_l, row-major, band l at offset
    // Σ_{k<l} (2k+1)² (blockCount() values), by the same factors as apply's
    // (Σ_l (2l+1)³ + 6 (2l+1)² multiply-adds: 2,215 for lmax 4), so that
    // D_l's column k is apply's output for the basis vector of that index to
    // round-off (sh_test's tolerance; glossy_transfer_test).
    void matrix(const EulerZYZ& r, double* blocks) const;
    std::size_t blockCount() const { return j_.size(); }

private:
    int lmax_;
    std::vector<double> j_;  // J's band blocks, row-major, band l at offset Σ_{k<l} (2k+1)²
};

}  // namespace shbake
