// Lighting carried in a glTF output (gltf.h's GltfRootAdditions):
//
// EXT_lights_image_based (Vendor extension, read by Babylon.js's glTF
// loader; github.com/KhronosGroup/glTF, extensions/2.0/Vendor):
//  - irradianceCoefficients, 9 RGB: the irradiance coefficients
//    E_lm = Â_l L_lm (Â = π, 2π/3, π/4; not divided by π) in Babylon's SH
//    basis, which has the Condon–Shortley sign (its l1_1, l11, l2_1, l21
//    basis constants are negative), so coefficients 1, 5 are negated
//    against shbake's basis; Babylon's loader scales them by `intensity`
//    and 1/π (convertIrradianceToLambertianRadiance) and its shader sums
//    them against its basis: the exit radiance E(n)/π of a white
//    Lambertian surface;
//  - the frame: Babylon's loader puts a glTF world point (x, y, z) at
//    Babylon's (−x, y, z) (its __root__ node: a turn of 180° about +Y and
//    a z scale of −1, for its left-handed scene) and looks the environment
//    up by Babylon's world direction; the data are written for that lookup,
//    so that a glTF normal n sees shbake's E(n): the SH of E(−x, y, z)
//    (coefficients 3, 4, 7, odd in x, negated as well: 1, 4, 5 negated in
//    all) and cube texels holding the radiance from the mirrored direction;
//  - specularImages: a cube per mip (faces +X −X +Y −Y +Z −Z in OpenGL's
//    orientation, layout.h; row 0 at t = −1), specularImageSize S at mip 0,
//    halving down to kIblMinSize; mip m of N holds the GGX-prefiltered
//    radiance (prefilter.h) for α_m = S^(m/(N−1) − 1), which is the α at
//    which Babylon's shader reads mip m (getLodFromAlphaG: lod =
//    log2(S α) · lodGenerationScale, the loader's lodGenerationScale
//    (N−1)/log2(S), at N·V = 1): α = 1/S at mip 0, 1 at the last;
//  - images: 8-bit RGBA PNG in Babylon's RGBD (the extension: a 4-channel
//    PNG is RGBD): D = min(floor(max(255 / max(r, g, b), 1)), 255) / 255,
//    RGB = (rgb · D)^(1/2.2) (Babylon's toGammaSpace), each rounded to 8
//    bits; decoded rgb = RGB^2.2 / D, range 0 to 255;
//  - intensity 1 (always written: Babylon's loader scales the SH by it,
//    and by NaN when it is absent), rotation identity.
//
// KHR_lights_punctual (Khronos): each extracted source (sun.h) a directional
// light on a node of its own in the default scene. The light shines along
// its node's −Z, so the node's rotation turns +Z to the direction toward
// the light; color × intensity is its RGB irradiance at normal incidence:
// intensity (the spec's lux) = the largest channel, color = irradiance /
// intensity, the probe's units taken as photometric (radiance in cd/m²,
// irradiance in lux). The specular images then hold the residual too.
#pragma once
#include <array>
#include <vector>

#include "shbake/lighting/coefficients.h"
#include "shbake/lighting/irradiance.h"
#include "shbake/mesh/gltf.h"

namespace shbake {

constexpr int kDefaultIblSize = 32;  // --ibl-size: brute-force prefiltering costs ~36 S^4 texel pairs
constexpr int kMaxIblSize = 512;
constexpr int kIblMinSize = 8;       // the last mip's faces (roughness 1)

// The extension's numbers before they are encoded: irradiance coefficients
// as written, and per mip the 6 faces of linear RGB (size² · 3 floats each).
struct ImageBasedLight {
    std::array<RGB, 9> irradianceCoefficients{};
    int size = 0;
    std::vector<double> alpha;                               // per mip
    std::vector<std::array<std::vector<float>, 6>> faces;    // per mip
};

// `radiance`: L_lm with lmax >= 2 (bands above 2 are dropped) of the same
// probe as `texels`. `size` a power of two from kIblMinSize to kMaxIblSize
// (Error otherwise).
// `correction`: prefilter.h's (the sources taken out of the probe).
ImageBasedLight imageBasedLight(const SHCoefficients& radiance, const ProbeTexels& texels, int size,
                                const ProbeTexels* correction = nullptr);

// Babylon's RGBD of linear RGB, 4 bytes.
std::array<unsigned char, 4> encodeRgbd(float r, float g, float b);

// The root additions for EXT_lights_image_based (images, extension, the
// default scene's light 0) and KHR_lights_punctual (one node per light);
// either may be empty.
GltfRootAdditions lightAdditions(const ImageBasedLight* ibl, const std::vector<DirectionalLight>& lights);

// The unit quaternion (x, y, z, w) turning +Z to the unit vector `to`.
std::array<double, 4> rotationFromZ(const Vec3& to);

}  // namespace shbake
