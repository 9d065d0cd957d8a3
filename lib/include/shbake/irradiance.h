// Irradiance E(n) = ∫ L(ω) max(n·ω, 0) dω of a probe, two ways:
//  - exact: every probe texel against every normal, with the clamped cosine
//    and the texels' solid angles, accumulated in double (the reference);
//  - from SH: E(n) = Σ Â_l L_lm Y_lm(n) (Ramamoorthi & Hanrahan 2001).
// Exit radiance of a white Lambertian surface is E/π.
#pragma once
#include <array>
#include <vector>

#include "shbake/coefficients.h"
#include "shbake/layout.h"
#include "shbake/probe.h"

namespace shbake {

// A probe as texels for the exact integral (structure of arrays, for
// vectorisation): each texel's vector solid angle D = ∫ω dω (layout.h) and
// its radiance L, so that its irradiance is L max(n·D, 0) — exact for every
// texel wholly above the horizon of n, whatever the texel's size.
struct ProbeTexels {
    std::vector<double> x, y, z;  // D
    std::vector<double> r, g, b;  // L
    std::size_t size() const { return x.size(); }
};

// Reads the whole probe. `downsample` N > 1 merges N×N blocks of texels
// into one (summed D, solid-angle-weighted mean L): faster, exact for a
// constant probe, and the same as N = 1 for N = 1.
ProbeTexels gatherTexels(ProbeReader& probe, int downsample = 1);

// Exact E for each normal (need not be unit; a zero normal gives 0). Texels
// straddling the horizon of n are clamped whole: the only approximation.
std::vector<RGB> exactIrradiance(const ProbeTexels& texels, const std::vector<Vec3>& normals);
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
