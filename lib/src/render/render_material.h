// Textured glossy materials in `evaluate` (issue 15): the glTF material's
// textures applied to glossy transfer per vertex.
//
// At each vertex v of a glossy primitive (render_glossy.h) with
// --brdf material, the material is its factors times its textures, sampled
// bilinearly (sampleTexture, the sampler's wrap modes) at the vertex's
// TEXCOORD_n of each texture (glTF 2.0 §3.9.2 and the extensions):
//   baseColor_v = baseColorFactor · baseColorTexture.rgb (sRGB decoded),
//   metallic_v  = metallicFactor  · metallicRoughnessTexture.b,
//   roughness_v = roughnessFactor · metallicRoughnessTexture.g,
//   specular_v  = specularFactor · specularTexture.a (KHR_materials_specular),
//   specularColor_v = specularColorFactor · specularColorTexture.rgb (sRGB decoded),
//   ior: KHR_materials_ior's factor (it has no texture).
// The lobe weights w_k(v) are brdfLobeWeights() of those values; the lobes'
// shapes follow roughness_v through the roughness table (brdf_table.h:
// Catmull–Rom over 17 nodes uniform in roughness), so per vertex
//   u_c(v) = Σ_k w_k[c](v) Σ_q β_q(roughness_v) B_k(r_q) y(v_local)
// (β the spline weights), in place of the untextured S_c y(v_local). With
// --brdf phong=S or lambert the base colour texture alone applies (the
// weight is the base colour). Per vertex, as the rest of glossy transfer
// (its exit radiance is formed per vertex and interpolated): texture detail
// finer than the triangles is point-sampled at the vertices.
//
// A texture that cannot be honoured — no TEXCOORD_n of the glossy samples'
// (per-texel glossy transfer has none), or a KHR_texture_transform — is not
// applied, with a one-line warning naming the material. A metallicRoughness,
// specular or specular colour texture index out of range, or an image that
// cannot be decoded, is an Error(path, …) naming the material (a base
// colour texture that cannot be decoded counts as white, as the scene
// loader has warned).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "shbake/mesh/scene.h"
#include "shbake/transfer/brdf.h"

namespace shbake {

struct GltfModel;
class BrdfMatrixCache;

// Per-vertex lobes of a textured glossy primitive: table lobe q is B_k at
// one roughness node (its nonzero entries), and each block of
// kGlossyBlock vertices sums terms (q, per-lane weights w[c][lane]).
struct GlossyVertexLobes {
    struct Entry {
        int i, j;
        float value;
    };
    struct Term {
        std::uint32_t lobe;
        float w[3][8];
    };
    std::vector<std::vector<Entry>> lobes;   // by table lobe q
    std::vector<std::uint32_t> blockFirst;   // block b's terms: [blockFirst[b], blockFirst[b + 1])
    std::vector<Term> terms;
    std::vector<std::string> warnings;       // one line each, for the CLI
};

// The per-vertex lobes of scene primitive `sp` with textures applied (see
// above), or null when its material has no texture that applies (the
// untextured lobes S_c serve). `roughness` and `d`: the factors as baked
// (the "brdf" metadata) or the material's. Warnings go into the result, or
// into `warnings` when the result is null. Lobe matrices through `cache`
// when given (brdf_table.h).
std::shared_ptr<const GlossyVertexLobes> glossyVertexLobes(const GltfModel& gm, const ScenePrimitive& sp, const BrdfSpec& spec,
                                                           double roughness, const DielectricSpecular& d, int lmax,
                                                           const std::string& path, const std::string& where,
                                                           std::vector<std::string>& warnings, BrdfMatrixCache* cache = nullptr);

// u[(c n + i) 8 + q] = Σ_terms w[c][q] Σ_entries value · y[j 8 + q] for block
// `block` (u zero on entry; y the block's basis at the views, j-major).
void glossyVertexLobeIntegrals(const GlossyVertexLobes& v, std::size_t block, int n, const float* y, float* u);

}  // namespace shbake
