// Engine presets: shbake's l ≤ 2 radiance coefficients L_lm rewritten in the
// convention another engine or tool expects, and as the text a user pastes
// into it. Stage: sh → presets (after `project`, alongside `matrix`).
//
// shbake's side (sh.h, SPEC §2): real orthonormal SH, no Condon–Shortley (CS)
// phase, polynomials in the glTF world direction (x, y, z) (+Y up,
// right-handed), index i = l(l+1)+m. With the exact basis constants
//   k0 = 1/(2√π) = 0.282095,  k1..3 = √3/(2√π) = 0.488603,
//   k4 = k5 = k7 = √15/(2√π) = 1.092548,  k6 = √5/(4√π) = 0.315392,
//   k8 = √15/(4√π) = 0.546274,
// the basis is Y0 = k0, Y1 = k1 y, Y2 = k2 z, Y3 = k3 x, Y4 = k4 xy,
// Y5 = k5 yz, Y6 = k6 (3z² − 1), Y7 = k7 xz, Y8 = k8 (x² − y²), and the
// irradiance is E(n) = Σ Â_l L_i Y_i(n) with Â_0 = π, Â_1 = 2π/3, Â_2 = π/4
// (Ramamoorthi & Hanrahan 2001, eq. 8). Below, i runs over 0..8 and l is the
// band of i.
//
// Mapping per preset (what each engine's own code reads, with the file that
// says so; "flip" = the coefficient changes sign):
//
//  threejs    three.js SphericalHarmonics3 holds radiance L_lm in exactly
//             shbake's basis and order: getAt / getBasisAt use the polynomials
//             above with the same 6-digit constants and coefficient order
//             (mrdoob/three.js src/math/SphericalHarmonics3.js), and the shader
//             evaluates shGetIrradianceAt(worldNormal, lightProbe) with
//             0.886227, 2·0.511664, 2·0.429043, 0.743125, 0.247708 on the
//             world normal (src/renderers/shaders/ShaderChunk/
//             lights_pars_begin.glsl.js). three.js's world is +Y up,
//             right-handed, as glTF's. Mapping: T_i = L_i, no flips.
//             Order: fromArray() reads 27 numbers, RGB per coefficient.
//
//  filament   Filament IndirectLight::Builder::irradiance(3, sh) takes the
//             irradiance "pre-convolved by <n·l>, pre-multiplied by 1/π and
//             pre-scaled by A_l^m" (google/filament filament/include/filament/
//             IndirectLight.h), as cmgen makes it: CubemapSH::computeSH
//             multiplies by computeTruncatedCosSh(l) = Â_l, then
//             CubemapSH::preprocessSHForShader multiplies by A[i]/π with
//             A = {k0, −k1, k2, −k3, k4, −k5, k6, −k7, k8} (libs/ibl/src/
//             CubemapSH.cpp). The shader then evaluates, on the world normal n,
//               E/π = max(sh0 + sh1 y + sh2 z + sh3 x + sh4 yx + sh5 yz
//                         + sh6 (3z² − 1) + sh7 zx + sh8 (x² − y²), 0)
//             (shaders/src/light_indirect.fs, Irradiance_SphericalHarmonics).
//             Filament's basis has the CS phase: computeShBasis starts
//             P_m^m from (1 − 2m)·P_{m−1}^{m−1}, so its Y for m = ±1 is −1
//             times ours (CubemapSH::TSH writes −√3 y/(2√π) for (1, −1)). Its
//             coefficient is therefore −L_i for i = 1, 3, 5, 7, and the minus
//             signs of A cancel it: the shader's sh[i] multiplies the *plain*
//             monomial. Mapping: F_i = (Â_l/π) k_i L_i, no flips:
//               F0 = 0.282095 L0, F1..3 = 0.325735 L1..3,
//               F4,5,7 = 0.273137 L4,5,7, F6 = 0.078848 L6, F8 = 0.136569 L8
//             (the last column of the table in IndirectLight.h, whose minus
//             signs belong to the CS coefficients). sh[0] is the average of
//             E/π: 1 for L ≡ 1. Frame: Filament renders glTF in glTF's own
//             coordinates (gltfio does not convert) and evaluates the SH on
//             the world normal, so no axis change. (IndirectLight::Builder::
//             radiance() would instead want Filament's CS radiance, i.e. L_i
//             with i = 1, 3, 5, 7 negated: not this preset.) Filament scales
//             the result by IndirectLight::intensity (default 30000) times
//             the camera's exposure (light_indirect.fs, iblLuminance):
//             intensity 1 at exposure 1 keeps shbake's radiance units.
//
//  cmgen      The same numbers as `filament`, as `cmgen --sh-shader` writes
//             them to sh.txt: per coefficient
//               "(" %18.15f ", " %18.15f ", " %18.15f "); // L<l><m>, irradiance, pre-scaled base"
//             (tools/cmgen/src/cmgen.cpp, outputSh: std::fixed,
//             setprecision(15), setw(18)). Filament's sample loader reads the
//             first nine lines with sscanf("(%f,%f,%f)") and fails on any
//             other line (libs/filamentapp/src/IBL.cpp, loadFromDirectory),
//             so this is the one preset whose shbake provenance comment comes
//             *after* the nine lines instead of before them.
//             cmgen's own numbers for the same lat-long file differ in two
//             ways that are cmgen's input conventions, not Filament's:
//             equirectangularToCubemap puts the image's centre column at +Z
//             (u = atan2(x, z)/π) and cmgen then mirrors x by default
//             (CubemapUtils::mirrorCubemap, undone by --no-mirror), so its
//             environment is shbake's turned by rotationY(−90°) (rotation.h):
//             `shbake project --rotate-y -90` reproduces it. And cmgen
//             windows the SH by default (--sh-window auto, a sinc⁴ window,
//             CubemapSH::windowSH); shbake applies none (`window` says which).
//
//  unity      UnityEngine.Rendering.SphericalHarmonicsL2, sh[c, i]
//             (c = 0, 1, 2 for R, G, B; i = 0..8 in l(l+1)+m order). Unity
//             stores the coefficients pre-multiplied by
//             SphericalHarmonicsL2::kNormalizationConstants =
//             {c0, −c1, c1, −c1, c2, −c2, c3, −c2, c4} with c0 = 1/(2√π),
//             c1 = √3/(3√π), c2 = √15/(8√π), c3 = √5/(16√π),
//             c4 = √15/(16√π), i.e. the CS canonical radiance times
//             Â_l k_i/π with the CS signs (Unity-Technologies/Graphics,
//             com.unity.render-pipelines.high-definition/Runtime/Lighting/
//             SphericalHarmonics.cs, UndoCosineRescaling, whose inverse these
//             are). The shader constants are built from it as
//               unity_SHAr = (sh[0,3], sh[0,1], sh[0,2], sh[0,0] − sh[0,6]),
//               unity_SHBr = (sh[0,4], sh[0,5], 3 sh[0,6], sh[0,7]),
//               unity_SHC  = (sh[0,8], sh[1,8], sh[2,8], 1)
//             (same file, PackCoefficients), and ShadeSH9 (UnityCG.cginc)
//             returns dot(SHA, (n, 1)) + dot(SHB, n.xyzz·n.yzzx) +
//             SHC·(x² − y²): the same polynomial as Filament's, = E/π, on the
//             Unity world normal. Unity's world is left-handed, +Y up, +Z
//             forward. Which axis flips when a glTF scene enters Unity is an
//             importer's choice, and importers disagree: Khronos UnityGLTF
//             negates x (UnityGLTF/Runtime/Scripts/Extensions/
//             SchemaExtensions.cs, CoordinateSpaceConversionScale =
//             (−1, 1, 1): glTF's "−X is right" becomes Unity's +X right,
//             +Z forward stays), UniGLTF/UniVRM negate z. We follow UnityGLTF:
//             n_Unity = (−x, y, z). Mapping: U[c][i] = σ_i (Â_l/π) k_i L_i[c]
//             with σ_i = −1 for the x-odd functions i = 3 (x), 4 (xy),
//             7 (xz), else +1. (A z-negating importer would need i = 2, 5, 7
//             flipped instead; the two differ by a half turn about +Y.)
//             Flattened as Unity's [3][9] layout: index c·9 + i.
//
//  prefilter  The output of Ramamoorthi & Hanrahan's prefilter.c (2001,
//             graphics.stanford.edu/papers/envmap/prefilter.c): L_lm with the
//             same 6-digit basis constants and order L00, L1−1, L10, L11,
//             L2−2, L2−1, L20, L21, L22, then the matrices of eq. 12
//             (tomatrix, c1..c5 = 0.429043, 0.511664, 0.743125, 0.886227,
//             0.247708), printed with "%9.6f". Its frame comes from its
//             angular-map loop: pixel (row i, column j) of a width-w map has
//             u = (j − w/2)/(w/2) rightward, v = (w/2 − i)/(w/2) upward,
//             θ = πr, φ = atan2(v, u), (x, y, z) = (sin θ cos φ, sin θ sin φ,
//             cos θ): x is image right, y image up, and z points at what the
//             image centre shows. The paper gives no world frame; the input
//             is a Debevec light probe, whose centre looks forward, toward
//             −Z, with +Y up and +X right (shbake's `angular` layout,
//             layout.h). So prefilter's (x, y, z) = world (x, y, −z), a
//             mirror image of the world. Mapping: P_i = σ_i L_i with σ_i = −1
//             for the z-odd functions i = 2 (z), 5 (yz), 7 (xz): the numbers
//             prefilter.c prints for the angular map of the same lighting.
//             Evaluate nᵀ M n with n = (x, y, −z, 1) in world terms.
//
// Every preset reads bands 0..2 only (the engines hold 9 coefficients);
// higher bands of the input are dropped, so for lmax > 2 the engines'
// irradiance lacks the small l = 4, 6, … terms that shbake's irradianceAt
// keeps (Â_4 = −π/24). Inputs with lmax < 2 are refused, not zero-padded:
// band 2 carries a quarter of the cosine lobe's shape (Â_2 = π/4), and
// padding would silently export a different light than projecting with
// --lmax 2 gives. Irradiance inputs (E_lm) are accepted and divided by Â_l
// first. No preset applies a window; the output's comment says which window
// the input had. None of these functions prints; bad input throws Error.
#pragma once
#include <string>
#include <vector>

#include "shbake/lighting/coefficients.h"

namespace shbake {

enum class Preset { ThreeJs, Filament, Unity, PrefilterC, Cmgen };

// The names, as the CLI's --preset takes them.
constexpr const char* kPresetList = "threejs, filament, unity, prefilter, cmgen";

// "threejs", "filament", "unity", "prefilter", "cmgen"; throws Error("", ...)
// naming the bad name and listing the accepted ones.
Preset presetFromName(const std::string& name);
const char* presetName(Preset);

// The nine RGB coefficients the engine expects, indexed by the engine's own
// coefficient index i = 0..8 (l(l+1)+m in every preset), with the scale,
// signs and frame of the mapping table above. `sh` needs lmax ≥ 2 (throws
// Error otherwise, or for non-finite values or a wrong coefficient count).
std::vector<RGB> presetCoefficients(Preset preset, const SHCoefficients& sh);

// The same 27 numbers in the engine's own memory layout: coefficient-major
// (c0.r, c0.g, c0.b, c1.r, …) for threejs (fromArray), filament, cmgen and
// prefilter (coeffs[9][3]); channel-major for unity (sh[c, i] at c·9 + i).
std::vector<double> presetArray(Preset preset, const SHCoefficients& sh);

// The file a user pastes into the engine: threejs plain JSON, three.js's
// Object format holding a LightProbe (THREE.ObjectLoader().parse(json)),
// its object.sh the 27 numbers of SphericalHarmonics3.fromArray() and its
// metadata.shbake the provenance line; filament a
// C++ float3[9] for IndirectLight::Builder::irradiance(3, sh); cmgen the
// nine sh.txt lines of `cmgen --sh-shader`, provenance after them; unity C#
// statements filling a SphericalHarmonicsL2; prefilter prefilter.c's printed
// report. All but cmgen and threejs start with a comment line naming
// shbake, the preset and what the numbers are.
std::string presetText(Preset preset, const SHCoefficients& sh);

}  // namespace shbake
