// Rotation of SH coefficient vectors for any lmax.
//
// A rotation R of the sphere acts on band l by a (2l+1)×(2l+1) orthogonal
// matrix D_l with Y_l(R s) = D_l Y_l(s); the coefficients of the rotated
// function g(s) = f(R⁻¹ s) (f turned by R) are then D_l f_l. D_l is built by exact quadrature over our
// own basis — Gauss–Legendre in z times a uniform φ rule, exact for the
// degree-2l products — so it holds in shbake's convention (no Condon–Shortley
// phase) by construction, with round-off error only (~1e-15 per entry).
#pragma once
#include <array>
#include <vector>

#include "shbake/core/math.h"

namespace shbake {

// Right-handed rotation by `degrees` about the world +Y axis (up).
Mat3 rotationY(double degrees);
// yaw about +Y, then pitch about +X, then roll about +Z, applied to the
// lighting in that order: R = Rz(roll) · Rx(pitch) · Ry(yaw). Degrees.
Mat3 rotationYawPitchRoll(double yawDeg, double pitchDeg, double rollDeg);

// A rotation of the lighting as the CLI states it (--rotate YAW,PITCH,ROLL).
struct Rotation {
    double yaw = 0, pitch = 0, roll = 0;  // degrees
    bool isIdentity() const { return yaw == 0 && pitch == 0 && roll == 0; }
    Mat3 matrix() const { return rotationYawPitchRoll(yaw, pitch, roll); }
};

// Block-diagonal SH rotation for bands 0..lmax.
class SHRotation {
public:
    SHRotation(const Mat3& r, int lmax);
    int lmax() const { return lmax_; }
    // Rotates `n` interleaved channels in place: coeffs[i * n + c].
    void apply(std::vector<double>& coeffs, int channels) const;
    // D_l as a row-major (2l+1)² block, for tests.
    const std::vector<double>& band(int l) const { return bands_[l]; }

private:
    int lmax_;
    std::vector<std::vector<double>> bands_;
};

}  // namespace shbake
