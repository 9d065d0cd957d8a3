// BRDFs for glossy transfer (Sloan, Kautz & Snyder 2002, §6 "Arbitrary
// BRDF"), and each BRDF as an SH matrix in the local frame.
//
// Every function works in the local shading frame: +z is the surface normal
// n, wi the unit direction toward the light, wo the unit direction toward
// the viewer; a BRDF value is in 1/sr and is 0 unless both lie above the
// surface (z > 0).
//
// A BRDF is a sum of scalar lobes with per-channel weights,
// f(wi, wo) = Σ_k w_k f_k(wi, wo): the lobes depend on the BRDF's shape
// (roughness, exponent), the weights on the colours only, so a renderer
// applies the (possibly textured) base colour per pixel:
//  - `lambert`: f_0 = 1/π, w_0 = ρ (the base colour × (1 − metallic)).
//  - `phong=S`: the normalised Phong lobe about the mirror direction,
//    f_0 = (S+2)/(2π) · max(0, r·wi)^S with r = (−wo_x, −wo_y, wo_z) the
//    reflection of wo about n; w_0 = the base colour. Its directional albedo
//    ∫ f_0 max(0, n·wi) dwi is 1 at normal incidence, less elsewhere.
//  - `material`: glTF 2.0's metallic-roughness BRDF (specification,
//    Appendix B "BRDF Implementation"):
//        f = (1 − F) c_diff / π + F D V,   F = f0 + (1 − f0) (1 − |wo·h|)^5,
//    c_diff = baseColor (1 − metallic), f0 = 0.04 (1 − metallic) +
//    baseColor · metallic, h the half vector, D the GGX/Trowbridge–Reitz
//    distribution with α = roughness², V the height-correlated Smith
//    visibility (G / (4 |n·wi| |n·wo|)). With s = (1 − |wo·h|)^5 it is three
//    lobes: f_0 = (1 − s)/π, w_0 = c_diff (1 − f0); f_1 = (1 − s) D V,
//    w_1 = f0; f_2 = s D V, w_2 = 1. α is floored at kMinAlpha (a mirror is a
//    delta no band-limited basis holds).
//    KHR_materials_ior and KHR_materials_specular (DielectricSpecular)
//    change the Fresnel term only (the extension's "Implementation"):
//        F = F0 + (F90 − F0) s,  F0 = lerp(f0_d, baseColor, metallic),
//        F90 = lerp(f90_d, 1, metallic),
//        f0_d = min(((ior − 1)/(ior + 1))² · specularColorFactor, 1) · specularFactor,
//        f90_d = specularFactor,
//    so the metallic branch is unchanged, and ior 1.5 with specular 1 and
//    white specular colour is the plain material above (f0_d = 0.04,
//    f90_d = 1). (1 − F) = (1 − F0)(1 − s) + (1 − F90) s, so the lobes are
//    w_0 = c_diff (1 − F0), w_1 = F0, w_2 = F90, and when F90 < 1 a fourth,
//    f_3 = s/π with w_3 = c_diff (1 − F90).
//  - `measured=FILE`: an isotropic measured BRDF in the MERL format
//    (merl.h), three lobes f_c = the table's channel c, w_c = the unit
//    vector of channel c: the table is the whole BRDF (the material's base
//    colour and factors do not apply).
#pragma once
#include <array>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/core/math.h"
#include "shbake/mesh/scene.h"
#include "shbake/transfer/merl.h"

namespace shbake {

// GGX/Trowbridge–Reitz: D(h) = α² χ⁺(n·h) / (π ((n·h)² (α² − 1) + 1)²);
// ∫ D(h) (n·h) dh = 1 over the hemisphere.
double ggxD(double alpha, double cosH);
// Height-correlated Smith visibility V = G₂ / (4 |n·wi| |n·wo|) =
// 0.5 / (cosI √(cosO² (1 − α²) + α²) + cosO √(cosI² (1 − α²) + α²)) for
// cosI, cosO > 0, else 0 (glTF 2.0 Appendix B).
double smithVisibility(double alpha, double cosI, double cosO);
// Schlick's Fresnel weight (1 − |cosVH|)^5: F = f0 + (1 − f0) · weight.
double schlickWeight(double cosVH);

constexpr double kMinAlpha = 1e-3;

enum class BrdfModel { Lambert, Phong, Material, Measured };
struct BrdfSpec {
    BrdfSpec() = default;
    BrdfSpec(BrdfModel m, double e) : model(m), exponent(e) {}
    BrdfModel model = BrdfModel::Material;
    double exponent = 0;  // Phong's S
    std::string file;     // measured: the MERL file, as given
    std::shared_ptr<const MerlBrdf> measured;  // measured: its table, once loadMeasuredBrdf() has read it
};
// "lambert", "phong=S" (0 ≤ S ≤ kMaxPhongExponent), "material" or
// "measured=FILE" (the file is not read). Throws Error("", cause) for
// anything else.
BrdfSpec parseBrdf(std::string_view text);
// Reads a measured spec's file (readMerl(): Error(file, cause)); nothing
// for the other models.
void loadMeasuredBrdf(BrdfSpec& spec);
std::string brdfName(const BrdfSpec& spec);  // the text parseBrdf reads
constexpr double kMaxPhongExponent = 10000;

enum class LobeShape { Diffuse, Phong, Ggx, Measured };
enum class LobeFresnel { None, OneMinusSchlick, Schlick };  // × 1, × (1 − s), × s
struct BrdfLobe {
    BrdfLobe() = default;
    BrdfLobe(LobeShape s, LobeFresnel f, double e, double a, int c = 0, std::shared_ptr<const MerlBrdf> m = nullptr)
        : shape(s), fresnel(f), exponent(e), alpha(a), channel(c), measured(std::move(m)) {}
    LobeShape shape = LobeShape::Diffuse;
    LobeFresnel fresnel = LobeFresnel::None;
    double exponent = 0;  // Phong
    double alpha = 0;     // GGX: α (along local y, α_b, when anisotropic)
    double alphaT = 0;    // GGX, anisotropic: α_t along local x (the anisotropy direction); 0: isotropic
    int channel = 0;      // Measured: the table's channel
    std::shared_ptr<const MerlBrdf> measured;  // Measured
    bool anisotropic() const { return shape == LobeShape::Ggx && alphaT > 0 && alphaT != alpha; }
    double eval(const Vec3& wi, const Vec3& wo) const;  // f_k(wi, wo)
    std::string describe() const;  // the lobe's equation, for metadata
};

// KHR_materials_ior's ior and KHR_materials_specular's factors (material
// only; the defaults are a material without those extensions).
struct DielectricSpecular {
    double ior = 1.5;              // KHR_materials_ior: 0 (f0 1) or >= 1
    double specular = 1;           // specularFactor, 0..1
    RGB specularColor{1, 1, 1};    // specularColorFactor, >= 0, linear
};
// The primitive's ior, specularFactor and specularColorFactor.
DielectricSpecular dielectricSpecular(const ScenePrimitive& prim);
// A glossy bake's "brdf" metadata members "ior", "specularFactor" and
// "specularColorFactor": written from d; read back member by member, each
// one that is missing or not a number (three numbers) taken from fallback.
void writeDielectricSpecular(nlohmann::json& brdf, const DielectricSpecular& d);
DielectricSpecular dielectricSpecularOf(const nlohmann::json& brdf, const DielectricSpecular& fallback);
// f0_d = min(((ior − 1)/(ior + 1))² · specularColorFactor, 1) · specularFactor.
RGB dielectricF0(const DielectricSpecular& d);
// F90 = lerp(specularFactor, 1, metallic) < 1: the material needs its fourth lobe.
bool needsGrazingDiffuseLobe(const DielectricSpecular& d, double metallic);

// The lobes of a BRDF (header comment); `roughness` is the glTF
// roughnessFactor (material only), and the material's fourth lobe is there
// when needsGrazingDiffuseLobe(d, metallic).
std::vector<BrdfLobe> brdfLobes(const BrdfSpec& spec, double roughness, const DielectricSpecular& d = {},
                                double metallic = 0);
// The lobes' weights w_k (RGB) for a base colour and metallic factor, as
// many as brdfLobes() gives for the same d and metallic.
std::vector<RGB> brdfLobeWeights(const BrdfSpec& spec, const RGB& baseColor, double metallic,
                                 const DielectricSpecular& d = {});
// f(wi, wo) = Σ_k w_k f_k(wi, wo), per channel.
RGB brdfValue(const BrdfSpec& spec, const RGB& baseColor, double metallic, double roughness, const Vec3& wi,
              const Vec3& wo, const DielectricSpecular& d = {});

// KHR_materials_anisotropy (material only): the GGX lobes' roughness grows
// along the anisotropy direction, the tangent turned by anisotropyRotation
// counter-clockwise toward the bitangent (extension's "Anisotropy"):
//     α_t = mix(α, 1, strength²) along it, α_b = α across it,
// with the extension's "Implementation" D and V, in the anisotropic local
// frame (x the anisotropy direction t', y = n × t', z = n):
//     D(h) = a² w² / π, a = α_t α_b, w = a / |(α_b h_x, α_t h_y, a h_z)|²,
//     V = clamp(0.5 / (n·wi |(α_t wo_x, α_b wo_y, wo_z)| +
//                      n·wo |(α_t wi_x, α_b wi_y, wi_z)|), 0, 1),
// F (Schlick) and the diffuse lobes unchanged. The lobes' matrices are then
// not isotropic (anisotropicBrdfMatrix()), and the renderer turns the
// lighting into the full frame (t', b', n) per vertex (tangent_frame.h).
// anisotropyTexture is not read (the loader warns).
struct Anisotropy {
    double strength = 0;  // anisotropyStrength, 0..1; 0: isotropic
    double rotation = 0;  // anisotropyRotation, radians
    bool active() const { return strength > 0; }
};
constexpr double kMaxAnisotropyStrength = 1;
Anisotropy anisotropyOf(const ScenePrimitive& prim);  // the material's
double anisotropicAlphaT(double alpha, double strength);  // mix(α, 1, strength²)
// The brdfLobes() of a material with anisotropy a: its GGX lobes get
// α_t = anisotropicAlphaT(α, a.strength); the others are unchanged.
std::vector<BrdfLobe> anisotropicLobes(std::vector<BrdfLobe> lobes, const Anisotropy& a);
// The extension's D_GGX_anisotropic and V_GGX_anisotropic above (h, wi, wo
// unit, in the anisotropic local frame; 0 unless h_z, resp. wi_z and wo_z, > 0).
double ggxAnisotropicD(double alphaT, double alphaB, const Vec3& h);
double smithVisibilityAnisotropic(double alphaT, double alphaB, const Vec3& wi, const Vec3& wo);
// A glossy bake's "brdf" metadata members "anisotropyStrength",
// "anisotropyRotation", "tangentSource" (tangentSourceName(), or "none"
// when a is not active) and, when active, "anisotropyEquation".
void writeAnisotropy(nlohmann::json& brdf, const Anisotropy& a, const std::string& tangentSource);
// The tangent source (tangentSourceName()) of a primitive whose material's
// anisotropy is active, as the bake and the renderer take it; throws
// Error(path, "meshes[m].primitives[p]: …") when it has neither TANGENT nor
// TEXCOORD_0, or when its samples are texels (`perTexel`: not supported).
std::string anisotropyTangentSource(const ScenePrimitive& prim, const std::string& path, bool perTexel);

// The lobe's exit integrals g_i(wo) = ∫ Y_i(ω) f_k(ω, wo) max(0, ω_z) dω
// (i < shCount(lmax), local frame) at one view, by a deterministic
// quadrature that follows the lobe (uniform in cos θ for Diffuse, about
// the mirror direction for Phong, GGX-distributed half vectors for Ggx,
// for Measured half vectors uniform in √(θ_h / (π/2)), the table's own
// variable, and in φ_h; for anisotropic GGX the cosine-distributed half
// vectors of α = 1 stretched by (α_t, α_b, 1), which have density D(h) (n·h)
// and are the isotropic nodes when α_t = α_b):
// 128 × 128 nodes. g_0 / Y_00 is the lobe's directional albedo.
std::vector<double> lobeExitIntegrals(const BrdfLobe& lobe, int lmax, const Vec3& wo);

// How much of a BRDF its SH exit integrals up to band l hold (glossy
// --lmax auto). For a view v, g_c(v) = Σ_k w_k[c] g_k(v) (lobeExitIntegrals)
// are the SH coefficients of h_{v,c}(ω) = f_c(ω, v) max(0, ω_z), so by
// Parseval Σ_i g_{c,i}(v)² over all bands is ∫ h_{v,c}(ω)² dω. Over the
// hemisphere of views (uniform measure, as brdfMatrix fits; 16
// Gauss–Legendre nodes in cos θ_v, the band energies being invariant
// under turns about the normal) and the channels:
//   bands[l] = ∫ Σ_c Σ_m g_{c,lm}(v)² dv (l = 0..lmax),
//   total    = ∫ Σ_c ∫ h_{v,c}(ω)² dω dv  (every band),
// each lobe's nodes integrating its share w_k h_k h_c of h_c², with the
// same nodes as its exit integrals. Both in the same units (sr⁻¹ · sr).
struct BrdfBandEnergy {
    std::vector<double> bands;
    double total = 0;
};
BrdfBandEnergy brdfBandEnergy(const std::vector<BrdfLobe>& lobes, const std::vector<RGB>& weights, int lmax);

// Glossy --lmax auto: the BRDF's truncation error at lmax L,
//   e(L) = √(max(0, 1 − Σ_{l≤L} bands[l] / total)),
// the relative RMS, over views and channels, of the exit integrals' dropped
// bands (Parseval: of h_v minus its projection to band L). As for diffuse
// transfer (quality.h), by Cauchy–Schwarz the exit radiance's error
// Σ_{i≥(L+1)²} t_i g_i(v) for transferred radiance t of unit norm is at
// most e(L) of the RMS bound ‖g(v)‖ on the exit radiance itself.
// The choice is the smallest L ≤ energy.bands.size() − 1 with
// e(L) ≤ tolerance, else the largest (met false); e = 0 for a zero BRDF.
struct GlossyLmaxChoice {
    int lmax = 0;
    double error = 0;
    bool met = true;
    std::vector<double> tried;  // e(0) .. e(lmax), in order
};
GlossyLmaxChoice chooseGlossyLmax(const BrdfBandEnergy& energy, double tolerance);

// The lobe as an SH matrix in the local frame, row-major n × n
// (n = shCount(lmax)): g_i(v) ≈ Σ_j B[i n + j] Y_j(v), the view dependence
// band-limited to lmax by a least-squares fit over the hemisphere of views
// (uniform measure; 48 Gauss–Legendre nodes in cos θ_v × 2 lmax + 2 in φ_v,
// the lobe's isotropy giving each φ_v from φ_v = 0). Then for transferred
// radiance t (local-frame SH), the exit radiance of the lobe toward v is
// Σ_i t_i g_i(v) ≈ Σ_j (Σ_i t_i B[i n + j]) Y_j(v), exact in the lighting
// for t of band ≤ lmax.
// An anisotropic lobe (BrdfLobe::anisotropic()) is fitted by
// anisotropicBrdfMatrix().
std::vector<double> brdfMatrix(const BrdfLobe& lobe, int lmax);
// The same least-squares fit with no isotropy assumed: the exit integrals
// computed at every view node, 24 Gauss–Legendre nodes in cos θ_v × 2 lmax + 2
// midpoint nodes in φ_v over the whole circle (exact in φ_v for the normal
// equations' Y_j Y_j', of degree ≤ 2 lmax in φ_v; twice the nodes in each
// changed the fit's error at roughness 0.5, strength 0.5, lmax 4 by < 1e-3
// of g_0); the views' integrals in parallel, summed in a fixed order
// (thread-independent).
std::vector<double> anisotropicBrdfMatrix(const BrdfLobe& lobe, int lmax);

// u = B y(v), u_i = Σ_j B[i n + j] Y_j(v): the lobe's exit integrals at the
// local view v as the fit gives them (yView: the basis at v, n values; B
// from brdfMatrix()), into u (n values).
void lobeViewIntegrals(std::span<const double> B, std::span<const double> yView, std::span<double> u);
// Σ_i t_i u_i with u from lobeViewIntegrals: a lobe's exit radiance toward v
// for local-frame transferred radiance t (n values).
double lobeExitRadiance(std::span<const double> B, std::span<const double> t, std::span<const double> yView);

}  // namespace shbake
