// Irradiance E(n) = ∫ L(ω) max(n·ω, 0) dω of a probe, two ways:
//  - exact: Σ_k L_k max(n·D_k, 0) over every probe texel k, with D_k its
//    vector solid angle, accumulated in double (the reference). On a lat-long
//    probe it costs O(rows) per normal, not O(texels) (exactIrradiance);
//    bruteForceIrradiance is the same sum texel by texel;
//  - from SH: E(n) = Σ Â_l L_lm Y_lm(n) (Ramamoorthi & Hanrahan 2001).
// Exit radiance of a white Lambertian surface is E/π.
#pragma once
#include <array>
#include <vector>

#include "shbake/lighting/coefficients.h"
#include "shbake/probe/layout.h"
#include "shbake/probe/probe.h"

namespace shbake {

// A probe as texels for the exact integral (structure of arrays, for
// vectorisation): each texel's vector solid angle D = ∫ω dω (layout.h) and
// its radiance L, so that its irradiance is L max(n·D, 0) — exact for every
// texel wholly above the horizon of n, whatever the texel's size.
struct ProbeTexels {
    std::vector<double> x, y, z;  // D
    std::vector<double> r, g, b;  // L
    std::size_t size() const { return x.size(); }
    // Lat-long probes only (rows = 0 otherwise): the texels are `rows` rows of
    // `columns` blocks, row-major; the first `uniform` blocks of a row each
    // span the longitudes [c·step, (c+1)·step), step = 2π·downsample/W, and a
    // narrower last block follows them when downsample does not divide W.
    int rows = 0, columns = 0, uniform = 0;
    double step = 0;
};

// Reads the whole probe. `downsample` N > 1 merges N×N blocks of texels
// into one (summed D, solid-angle-weighted mean L): faster, exact for a
// constant probe, and the same as N = 1 for N = 1. A lat-long row's D are
// its first texel's turned about +Y, equal to texelGeometry's to rounding.
ProbeTexels gatherTexels(ProbeReader& probe, int downsample = 1);

// Exact E for each normal (need not be unit; a zero normal gives 0). Texels
// straddling the horizon of n are clamped whole: the only approximation.
// On a lat-long probe, n·D_k along a row is A cos(φ_k − ψ) + B, so the texels
// with n·D_k > 0 are one run of columns (wrapping at the seam): the row costs
// two look-ups in its prefix sums of D_k ⊗ L_k, with the run's ends found
// from the sinusoid: where an end lies within 1e-7 rad of a texel centre (or
// the horizon nearly touches the row) they are checked texel by texel (n·D_k
// computed as the brute force computes it), so the same texels are summed.
// The result equals bruteForceIrradiance to rounding (~1e-14 of the mean E).
// Other layouts take the brute force. Either way each normal's sum runs in a
// fixed order: the same bits for every thread count.
std::vector<RGB> exactIrradiance(const ProbeTexels& texels, const std::vector<Vec3>& normals);
// The same, bit for bit, as exactIrradiance(gatherTexels(probe, downsample),
// normals), reading a lat-long probe a band of rows at a time (its texels
// are never all held: memory O(band + normals)); the number of texels
// (blocks) summed goes to *texels.
std::vector<RGB> exactIrradiance(ProbeReader& probe, int downsample, const std::vector<Vec3>& normals,
                                 std::size_t* texels = nullptr);
// The same sum texel by texel, O(texels) per normal (vectorised).
std::vector<RGB> bruteForceIrradiance(const ProbeTexels& texels, const std::vector<Vec3>& normals);
// E from coefficients (radiance or irradiance, as they say) for each normal.
std::vector<RGB> shIrradiance(const SHCoefficients& sh, const std::vector<Vec3>& normals);

// The texel directions of an output image in `layout` (row-major, W×H);
// texels outside the sphere (cross padding, disc corners) get {0, 0, 0}.
std::vector<Vec3> layoutDirections(Layout layout, int width, int height);

// Error of `approx` against `exact` in luminance Y (Rec.709) over all
// normals: mean = Σ|ΔY| / ΣY and rms = √(ΣΔY² / ΣY²) (relative, weighted by
// the exact luminance, so dark directions do not dominate), and max = the
// largest |ΔY| / Y over normals with Y > 0.
struct IrradianceError {
    double mean = 0, rms = 0, max = 0;
};
IrradianceError relativeError(const std::vector<RGB>& approx, const std::vector<RGB>& exact);

}  // namespace shbake
