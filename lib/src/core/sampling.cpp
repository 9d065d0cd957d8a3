#include "shbake/core/sampling.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace shbake {
namespace {

std::uint64_t splitmix(std::uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

std::uint32_t reverseBits(std::uint32_t x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0F0F0F0Fu) | ((x & 0x0F0F0F0Fu) << 4);
    x = ((x >> 8) & 0x00FF00FFu) | ((x & 0x00FF00FFu) << 8);
    return (x >> 16) | (x << 16);
}

// The hash-based Owen scramble of Burley 2020 (§3, the Laine–Karras style
// permutation with his improved constants), applied to bit-reversed values
// so that each bit is flipped depending only on the bits above it.
std::uint32_t laineKarras(std::uint32_t x, std::uint32_t seed) {
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return x;
}
std::uint32_t nestedUniformScramble(std::uint32_t x, std::uint32_t seed) {
    return reverseBits(laineKarras(reverseBits(x), seed));
}

// The first two Sobol dimensions as 32-bit fixed point: dimension 0 is the
// van der Corput sequence (bit reversal, folded into samplePoints2D),
// dimension 1 has direction numbers
// v_k = v_{k-1} ^ (v_{k-1} >> 1) from v_0 = 2^31 (primitive polynomial x + 1).
std::uint32_t sobol1(std::uint32_t i) {
    std::uint32_t r = 0;
    for (std::uint32_t v = 1u << 31; i; i >>= 1, v ^= v >> 1)
        if (i & 1) r ^= v;
    return r;
}

// reverseBits(sobol1(i)) for the bits of each byte of i: dimension 1 is
// linear over GF(2) in the bits of i, so four look-ups XORed give it.
struct Sobol1Table {
    std::uint32_t byte[4][256];
    Sobol1Table() {
        for (int b = 0; b < 4; ++b)
            for (std::uint32_t i = 0; i < 256; ++i) byte[b][i] = reverseBits(sobol1(i << (8 * b)));
    }
};
std::uint32_t reversedSobol1(std::uint32_t i) {
    static const Sobol1Table t;
    return t.byte[0][i & 255] ^ t.byte[1][(i >> 8) & 255] ^ t.byte[2][(i >> 16) & 255] ^ t.byte[3][i >> 24];
}

// PCG32 (O'Neill 2014), XSH RR output, stream 0, advanced to step j by the
// jump-ahead of Brown (1994) so any point is a pure function of (seed, j).
constexpr std::uint64_t kPcgMult = 6364136223846793005ull, kPcgInc = 1442695040888963407ull;
std::uint64_t pcgState(std::uint64_t seed, std::uint64_t j) {
    std::uint64_t accMult = 1, accPlus = 0, curMult = kPcgMult, curPlus = kPcgInc;
    for (std::uint64_t delta = j; delta; delta >>= 1) {
        if (delta & 1) accMult *= curMult, accPlus = accPlus * curMult + curPlus;
        curPlus = (curMult + 1) * curPlus;
        curMult *= curMult;
    }
    return accMult * (seed + kPcgInc) + accPlus;
}
std::uint32_t pcgOutput(std::uint64_t state) {
    const std::uint32_t xorshifted = std::uint32_t(((state >> 18u) ^ state) >> 27u);
    const std::uint32_t rot = std::uint32_t(state >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32 - rot) & 31));
}

constexpr double kInv2To32 = 1.0 / 4294967296.0;

}  // namespace

std::uint64_t hashSeed(std::uint64_t seed, std::uint64_t index) { return splitmix(splitmix(seed) ^ index); }

std::array<double, 2> samplePoint2D(Sequence sequence, std::uint64_t seed, std::uint32_t j) {
    return SeededPoints2D(sequence, seed)(j);
}

// nestedUniformScramble(sobol0(i), ·) = reverseBits(laineKarras(i, ·)),
// sobol0 being the bit reversal; dimension 1 from its table, already
// bit-reversed. The per-seed scramble seeds are hashed once.
SeededPoints2D::SeededPoints2D(Sequence sequence, std::uint64_t seed)
    : sequence_(sequence), seed_(seed), s_(std::uint32_t(seed) ^ std::uint32_t(seed >> 32)),
      sx_(sequence == Sequence::Random ? 0 : std::uint32_t(hashSeed(seed, 1))),
      sy_(sequence == Sequence::Random ? 0 : std::uint32_t(hashSeed(seed, 2))) {}

std::array<double, 2> SeededPoints2D::operator()(std::uint32_t j) const {
    if (sequence_ == Sequence::Random) {
        // Two draws per point: the generator's steps 2j and 2j+1.
        std::uint64_t state = pcgState(seed_, 2ull * j);
        const double u = pcgOutput(state) * kInv2To32;
        state = state * kPcgMult + kPcgInc;
        return {u, pcgOutput(state) * kInv2To32};
    }
    const std::uint32_t index = nestedUniformScramble(j, s_);
    return {reverseBits(laineKarras(index, sx_)) * kInv2To32, reverseBits(laineKarras(reversedSobol1(index), sy_)) * kInv2To32};
}

void samplePoints2D(Sequence sequence, std::uint64_t seed, std::uint32_t first, std::uint32_t count, double* u, double* v) {
    if (sequence == Sequence::Random) {
        // Two draws per point: the generator's steps 2j and 2j+1, stepped
        // from the first point's state.
        std::uint64_t state = pcgState(seed, 2ull * first);
        for (std::uint32_t k = 0; k < count; ++k) {
            u[k] = pcgOutput(state) * kInv2To32;
            state = state * kPcgMult + kPcgInc;
            v[k] = pcgOutput(state) * kInv2To32;
            state = state * kPcgMult + kPcgInc;
        }
        return;
    }
    const SeededPoints2D points(sequence, seed);
    for (std::uint32_t k = 0; k < count; ++k) {
        const auto p = points(first + k);
        u[k] = p[0], v[k] = p[1];
    }
}

void cosineHemisphereSamples(Sequence sequence, std::uint64_t seed, std::uint32_t first, std::uint32_t count, double* x,
                             double* y, double* z) {
    samplePoints2D(sequence, seed, first, count, x, y);
    for (std::uint32_t k = 0; k < count; ++k) {
        const auto d = squareToCosineHemisphere(x[k], y[k]);
        x[k] = d[0], y[k] = d[1], z[k] = d[2];
    }
}

std::array<double, 2> squareToConcentricDisk(double u, double v) {
    const double a = 2 * u - 1, b = 2 * v - 1;
    if (a == 0 && b == 0) return {0, 0};
    double r, phi;
    if (std::abs(a) > std::abs(b)) {
        r = a;
        phi = std::numbers::pi / 4 * (b / a);
    } else {
        r = b;
        phi = std::numbers::pi / 2 - std::numbers::pi / 4 * (a / b);
    }
    return {r * std::cos(phi), r * std::sin(phi)};
}

std::array<double, 3> squareToCosineHemisphere(double u, double v) {
    const auto d = squareToConcentricDisk(u, v);
    const double z = std::sqrt(std::max(0.0, 1 - d[0] * d[0] - d[1] * d[1]));
    return {d[0], d[1], z};
}

void orthonormalBasis(const std::array<double, 3>& n, std::array<double, 3>& t, std::array<double, 3>& b) {
    const double sign = std::copysign(1.0, n[2]);
    const double a = -1.0 / (sign + n[2]);
    const double c = n[0] * n[1] * a;
    t = {1 + sign * n[0] * n[0] * a, sign * c, -sign * n[0]};
    b = {c, sign + n[1] * n[1] * a, -n[1]};
}

EulerZYZ normalFrame(const std::array<double, 3>& n, double cosTwist, double sinTwist) {
    // Scaled by the largest component first (no underflow or overflow when squared).
    const double big = std::max({std::abs(n[0]), std::abs(n[1]), std::abs(n[2])});
    const double x = n[0] / big, y = n[1] / big, z = n[2] / big;
    const double len = std::sqrt(x * x + y * y + z * z), rho = std::hypot(x, y);
    EulerZYZ e;
    e.cosBeta = z / len;
    e.sinBeta = rho / len;
    if (rho > 0) e.cosAlpha = x / rho, e.sinAlpha = y / rho;
    e.cosGamma = cosTwist, e.sinGamma = sinTwist;
    return e;
}

}  // namespace shbake
