// Isotropic measured BRDFs in the MERL binary format (Matusik, Pfister,
// Brand & McMillan 2003, "A Data-Driven Reflectance Model"), for
// `--brdf measured=FILE` (brdf.h).
//
// The file: three little-endian int32 dimensions, 90 90 180 (θ_h, θ_d, φ_d
// resolutions), then 3 × 90 × 90 × 180 float64 values, the red, green and
// blue tables one after the other, each indexed
// ((i_h · 90) + i_d) · 180 + i_φ. A value times its channel's scale (1/1500,
// 1.15/1500, 1.66/1500 for R, G, B) is the BRDF in 1/sr; values below 0
// (the format's marker for directions the gonioreflectometer did not reach)
// read as 0. With (θ_h, θ_d, φ_d) the half/difference angles of
// Rusinkiewicz (the half vector h of wi and wo, and wi in the frame turned
// so that h is +z, φ_d folded into [0, π) by reciprocity), the indices are
//     i_h = ⌊√(θ_h / (π/2)) · 90⌋,  i_d = ⌊θ_d / (π/2) · 90⌋,  i_φ = ⌊φ_d / π · 180⌋,
// each clamped to its range (nearest cell, as the format's reference reader).
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "shbake/core/math.h"

namespace shbake {

constexpr int kMerlThetaH = 90, kMerlThetaD = 90, kMerlPhiD = 180;
constexpr std::size_t kMerlCells = std::size_t(kMerlThetaH) * kMerlThetaD * kMerlPhiD;
constexpr std::array<double, 3> kMerlScale{1.0 / 1500, 1.15 / 1500, 1.66 / 1500};

// Rusinkiewicz's half/difference angles of (wi, wo) in the local frame (+z
// the normal): θ_h, θ_d, φ_d with φ_d in [0, π).
std::array<double, 3> halfDifferenceAngles(const Vec3& wi, const Vec3& wo);
// The table cell of (θ_h, θ_d, φ_d): ((i_h 90) + i_d) 180 + i_φ.
std::size_t merlCell(double thetaH, double thetaD, double phiD);

struct MerlBrdf {
    std::string path;
    std::vector<double> table;  // 3 kMerlCells values, scaled (1/sr), negatives as 0
    // Channel c's BRDF at (wi, wo), local frame; 0 unless both are above the surface.
    double eval(int channel, const Vec3& wi, const Vec3& wo) const;
};

// Reads and checks a MERL file: Error(path, cause) when it cannot be read,
// is shorter or longer than the header and 3 × 90 × 90 × 180 doubles say,
// has other dimensions, or holds a NaN or an infinity.
MerlBrdf readMerl(const std::string& path);

}  // namespace shbake
