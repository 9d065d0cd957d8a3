// The 4×4 irradiance matrices of Ramamoorthi & Hanrahan 2001 (eq. 12):
// E(n) = nᵀ M n with n = (x, y, z, 1), one M per colour channel, built from
// the l ≤ 2 radiance coefficients L_lm (higher bands are ignored; missing
// bands count as zero).
#pragma once
#include <array>
#include <string>

#include "shbake/lighting/coefficients.h"

namespace shbake {

// c1..c5 of the paper, written exactly: c1 = Â_2·(1.092548/2)·... as
// derived in matrix.cpp; the rounded values are 0.429043, 0.511664,
// 0.743125, 0.886227, 0.247708.
struct IrradianceMatrices {
    std::array<Mat4, 3> rgb;  // R, G, B
};

// Requires radiance coefficients (throws Error otherwise).
IrradianceMatrices irradianceMatrices(const SHCoefficients& sh);
// nᵀ M n for a unit normal.
double evalMatrix(const Mat4& m, double x, double y, double z);

enum class MatrixFormat { Json, Glsl, Hlsl, Text };
MatrixFormat matrixFormatFromName(const std::string& name);
MatrixFormat matrixFormatFromPath(const std::string& path);
std::string matrixToJson(const IrradianceMatrices& m, const SHCoefficients& from);
std::string matrixToGlsl(const IrradianceMatrices& m);
std::string matrixToHlsl(const IrradianceMatrices& m);
std::string matrixToText(const IrradianceMatrices& m);

}  // namespace shbake
