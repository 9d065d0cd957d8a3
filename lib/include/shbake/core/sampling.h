// Sample sequences and warps for Monte Carlo integration over the hemisphere.
//
// Every sequence is a pure function of (seed, index): sample point j of
// sample s is the same whatever the thread, the shard or the order in which
// samples are processed, so bakes are bit-identical for any --threads and
// can be split and merged.
#pragma once
#include <array>
#include <cstdint>

#include "shbake/core/sh.h"

namespace shbake {

// A 64-bit mix of a seed and an index (SplitMix64's finaliser applied to
// their combination): per-sample seeds from (bake seed, sample index).
std::uint64_t hashSeed(std::uint64_t seed, std::uint64_t index);

enum class Sequence {
    Sobol,   // Owen-scrambled, shuffled Sobol (0,2)-sequence (Burley 2020): QMC
    Random,  // independent uniform points (PCG32): plain Monte Carlo
};

// Point j in [0,1)² of the 2-D sequence seeded by `seed`. For Sobol, the
// first 2^k points of every seed form a (0,2)-net (stratified in every
// elementary interval of area 2^-k), with an independent Owen scramble and
// index shuffle per seed (Burley, "Practical Hash-based Owen Scrambling",
// JCGT 2020). For Random, points are independent across j.
std::array<double, 2> samplePoint2D(Sequence sequence, std::uint64_t seed, std::uint32_t j);
// Points first .. first+count−1 of the same sequence into (u[k], v[k]): the
// values of samplePoint2D bit for bit, with the per-seed work done once
// (first + count ≤ 2^32).
void samplePoints2D(Sequence sequence, std::uint64_t seed, std::uint32_t first, std::uint32_t count, double* u, double* v);
// samplePoint2D(sequence, seed, j) for one seed and any j, bit for bit,
// with the per-seed work (the scramble seeds) done once, at construction:
// for points of one seed taken out of order (a bake's blocked rays).
class SeededPoints2D {
public:
    SeededPoints2D(Sequence sequence, std::uint64_t seed);
    std::array<double, 2> operator()(std::uint32_t j) const;

private:
    Sequence sequence_;
    std::uint64_t seed_;
    std::uint32_t s_, sx_, sy_;  // Sobol: the index shuffle's and the two dimensions' scramble seeds
};

// Concentric map of the unit square onto the unit disk (Shirley & Chiu
// 1997): area-preserving and low-distortion, so stratification survives.
std::array<double, 2> squareToConcentricDisk(double u, double v);

// Cosine-weighted direction on the +z hemisphere (Malley's method on the
// concentric disk): pdf(ω) = cos θ / π.
std::array<double, 3> squareToCosineHemisphere(double u, double v);
// squareToCosineHemisphere of samplePoints2D's points first .. first+count−1:
// direction k in the local frame (+z the normal) into (x[k], y[k], z[k]),
// bit for bit the per-point functions' values.
void cosineHemisphereSamples(Sequence sequence, std::uint64_t seed, std::uint32_t first, std::uint32_t count, double* x,
                             double* y, double* z);
inline double cosineHemispherePdf(double cosTheta) { return cosTheta > 0 ? cosTheta * 0.31830988618379067 : 0.0; }

// An orthonormal basis (t, b, n) around a unit n, continuous except on a
// measure-zero set (Duff et al., "Building an Orthonormal Basis, Revisited",
// JCGT 2017).
void orthonormalBasis(const std::array<double, 3>& n, std::array<double, 3>& t, std::array<double, 3>& b);

// A frame whose +z is the normal n (any length > 0), turned about n by the
// twist angle τ given by (cos τ, sin τ): R = Rz(α) Ry(β) Rz(τ) with β the
// polar angle of n and α its azimuth (α = 0 when n is ±z), so R·(0,0,1) is
// n normalised and R·(cos φ, sin φ, 0) = Rz(α) Ry(β) (cos(φ+τ), sin(φ+τ), 0).
EulerZYZ normalFrame(const std::array<double, 3>& n, double cosTwist, double sinTwist);

}  // namespace shbake
