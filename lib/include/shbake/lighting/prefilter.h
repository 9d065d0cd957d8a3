// GGX-prefiltered radiance of a probe (the split-sum approximation's first
// factor, Karis 2013, "Real Shading in Unreal Engine 4"): with n = v = r,
//   L_pre(r, α) = ∫ L(l) D(h) max(n·l, 0) dl / ∫ D(h) max(n·l, 0) dl,
//   h = (r + l)/|r + l|, D(h) = α² / (π ((n·h)² (α² − 1) + 1)²),
// α = roughness² (glTF 2.0 Appendix B). The importance-sampled estimator's
// weights reduce to D(h) (n·l) here, since its pdf D (n·h)/(4 v·h) is D/4
// at n = v: so the integral is summed as an exact quadrature over the
// probe's texels (irradiance.h's ProbeTexels), no Monte Carlo noise. Each
// texel counts at its centre direction D_k/|D_k| with weight |D_k| (its
// solid angle to within 1e-4 for texels of a few degrees or less).
#pragma once
#include <vector>

#include "shbake/lighting/irradiance.h"

namespace shbake {

// L_pre at each direction (unit or not; a zero direction gives 0), for GGX
// α in (0, 1]. O(texels) per direction, directions in parallel, each sum in
// a fixed order: the same bits for any thread count. Throws Error("", ...)
// for α outside (0, 1].
// `correction` (optional): texels whose radiance is added to the numerator
// only, the probe's geometry being already counted in `texels`: the sun
// taken out (sun.h) as the negative of its excess at the full resolution,
// while `texels` are the whole probe downsampled.
std::vector<RGB> prefilterGgx(const ProbeTexels& texels, double alpha, const std::vector<Vec3>& directions,
                              const ProbeTexels* correction = nullptr);

}  // namespace shbake
