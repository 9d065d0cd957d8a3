#include "render/render_material.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <tbb/parallel_for.h>

#include "mesh/tinygltf.h"
#include "render/render_glossy.h"
#include "shbake/core/error.h"
#include "shbake/core/sh.h"
#include "shbake/transfer/brdf_table.h"

namespace shbake {

static_assert(kGlossyBlock == 8, "GlossyVertexLobes::Term holds 8 lanes");

namespace {

// One of the material's textures as the glossy path reads it.
struct MaterialTexture {
    std::string what;      // "pbrMetallicRoughness.metallicRoughnessTexture", ...
    int index = -1, texCoord = 0;
    bool srgb = false, alpha = false;
    bool required = false;  // an index out of range or an undecodable image is an error
    bool transform = false;  // KHR_texture_transform (not applied)
    SceneTexture texture;
    const std::vector<Float2>* uv = nullptr;  // set when the texture applies
};

MaterialTexture textureInfo(const std::string& what, int index, int texCoord, const tinygltf::ExtensionMap& extensions,
                            bool srgb, bool alpha, bool required) {
    MaterialTexture t;
    t.what = what, t.index = index, t.texCoord = texCoord, t.srgb = srgb, t.alpha = alpha, t.required = required;
    t.transform = extensions.count("KHR_texture_transform") > 0;
    return t;
}

// KHR_materials_specular's textureInfo `name` ({"index": i, "texCoord": n}).
MaterialTexture extensionTexture(const tinygltf::Value& ext, const std::string& name, bool srgb, bool alpha) {
    MaterialTexture t;
    t.what = "extensions.KHR_materials_specular." + name, t.srgb = srgb, t.alpha = alpha, t.required = true;
    if (!ext.IsObject() || !ext.Has(name)) return t;
    const tinygltf::Value& info = ext.Get(name);
    if (!info.IsObject() || !info.Has("index") || !info.Get("index").IsNumber()) {
        t.index = -2;  // present but not a textureInfo: refused below
        return t;
    }
    t.index = int(info.Get("index").GetNumberAsInt());
    if (info.Has("texCoord") && info.Get("texCoord").IsNumber()) t.texCoord = int(info.Get("texCoord").GetNumberAsInt());
    if (info.Has("extensions") && info.Get("extensions").IsObject() && info.Get("extensions").Has("KHR_texture_transform"))
        t.transform = true;
    return t;
}

std::array<double, 3> sampleAt(const MaterialTexture& t, std::size_t v) {
    if (!t.uv) return {1, 1, 1};
    const Float2& uv = (*t.uv)[v];
    return sampleTexture(t.texture, uv[0], uv[1]);
}

// The nonzero entries of lobe matrix B (n × n); entries below 1e-12 of the
// largest are the fit's round-off, as for the untextured lobes.
std::vector<GlossyVertexLobes::Entry> nonzeroEntries(const std::vector<double>& B, int n) {
    double largest = 0;
    for (double x : B) largest = std::max(largest, std::abs(x));
    std::vector<GlossyVertexLobes::Entry> out;
    for (std::size_t e = 0; e < B.size(); ++e)
        if (std::abs(B[e]) > 1e-12 * largest) out.push_back({int(e / n), int(e % n), float(B[e])});
    return out;
}

}  // namespace

std::shared_ptr<const GlossyVertexLobes> glossyVertexLobes(const GltfModel& gm, const ScenePrimitive& sp, const BrdfSpec& spec,
                                                           double roughness, const DielectricSpecular& d, int lmax,
                                                           const std::string& path, const std::string& where,
                                                           std::vector<std::string>& warnings, BrdfMatrixCache* cache) {
    const tinygltf::Model& model = gm.model;
    if (spec.model == BrdfModel::Measured || sp.material < 0 || sp.material >= int(model.materials.size())) return nullptr;
    const tinygltf::Material& material = model.materials[sp.material];
    const std::string mw = "materials[" + std::to_string(sp.material) + "]" + (material.name.empty() ? "" : " '" + material.name + "'");
    const tinygltf::PbrMetallicRoughness& pbr = material.pbrMetallicRoughness;
    const bool isMaterial = spec.model == BrdfModel::Material;
    std::vector<MaterialTexture> textures;
    textures.push_back(textureInfo("pbrMetallicRoughness.baseColorTexture", pbr.baseColorTexture.index,
                                   pbr.baseColorTexture.texCoord, pbr.baseColorTexture.extensions, true, false, false));
    if (isMaterial) {
        textures.push_back(textureInfo("pbrMetallicRoughness.metallicRoughnessTexture", pbr.metallicRoughnessTexture.index,
                                       pbr.metallicRoughnessTexture.texCoord, pbr.metallicRoughnessTexture.extensions, false,
                                       false, true));
        const auto e = material.extensions.find("KHR_materials_specular");
        const tinygltf::Value none;
        const tinygltf::Value& ext = e == material.extensions.end() ? none : e->second;
        textures.push_back(extensionTexture(ext, "specularTexture", false, true));
        textures.push_back(extensionTexture(ext, "specularColorTexture", true, false));
    }
    const std::size_t nv = sp.positions.size();
    std::vector<std::string> notes;
    bool any = false;
    for (MaterialTexture& t : textures) {
        if (t.index == -1) continue;
        const std::string tw = where + " (" + mw + "): its " + t.what;
        if (t.index < 0 || t.index >= int(model.textures.size()))
            throw Error(path, tw + " names texture " + std::to_string(t.index) + ", outside the file's " +
                                  std::to_string(model.textures.size()) + " textures");
        if (t.transform) {
            notes.push_back(path + ": " + tw + " has a KHR_texture_transform, which glossy transfer does not apply: not applied");
            continue;
        }
        const std::string set = "TEXCOORD_" + std::to_string(t.texCoord);
        if (t.texCoord < 0 || std::size_t(t.texCoord) >= sp.uvSets.size() || sp.uvSets[t.texCoord].size() != nv) {
            notes.push_back(path + ": " + tw + " uses " + set + ", which the glossy samples do not have" +
                            (sp.uvSets.empty() && !sp.positions.empty() ? " (per-texel glossy transfer)" : "") +
                            ": not applied (its factor alone)");
            continue;
        }
        std::string why;
        if (!decodeSceneTexture(gm, t.index, t.srgb, t.alpha, t.texture, why)) {
            if (t.required) throw Error(path, tw + ": textures[" + std::to_string(t.index) + "]: " + why);
            continue;  // a base colour texture: counts as white, as the scene loader said
        }
        t.uv = &sp.uvSets[t.texCoord];
        any = true;
    }
    if (!any) {
        warnings.insert(warnings.end(), notes.begin(), notes.end());
        return nullptr;
    }
    auto out = std::make_shared<GlossyVertexLobes>();
    out->warnings = std::move(notes);
    const MaterialTexture& baseTex = textures[0];
    const bool roughnessVaries = isMaterial && textures[1].uv;
    // Every lobe the vertices may need: the material's fourth lobe (F90 < 1)
    // always (its weight is 0 where F90 = 1), so the lobes are the same at
    // every vertex.
    const std::vector<BrdfLobe> lobes = brdfLobes(spec, roughness, DielectricSpecular{1.5, 0, {1, 1, 1}}, 0);
    // The vertices' materials.
    const int n = shCount(lmax);
    std::vector<double> vr(nv, roughness);
    std::vector<std::vector<RGB>> vw(nv);
    for (std::size_t v = 0; v < nv; ++v) {
        const std::array<double, 3> bc = sampleAt(baseTex, v);
        const RGB base{sp.baseColorFactor[0] * bc[0], sp.baseColorFactor[1] * bc[1], sp.baseColorFactor[2] * bc[2]};
        double metallic = sp.metallicFactor;
        DielectricSpecular dv = d;
        if (isMaterial) {
            const std::array<double, 3> mr = sampleAt(textures[1], v), sf = sampleAt(textures[2], v), sc = sampleAt(textures[3], v);
            vr[v] = std::clamp(roughness * mr[1], 0.0, 1.0), metallic = std::clamp(metallic * mr[2], 0.0, 1.0);
            dv.specular = std::clamp(d.specular * sf[0], 0.0, 1.0);
            for (int c = 0; c < 3; ++c) dv.specularColor[c] = d.specularColor[c] * sc[c];
        }
        vw[v] = brdfLobeWeights(spec, base, metallic, dv);
        vw[v].resize(lobes.size(), RGB{0, 0, 0});  // no fourth lobe: its weight c_diff (1 − F90) is 0 (brdf.h)
    }
    // The table lobes q: (lobe k, roughness node) and their matrices.
    std::vector<std::vector<int>> lobeIds(lobes.size());  // [k][node] → q, −1 unused
    std::vector<std::vector<double>> mats;
    if (roughnessVaries) {
        std::vector<char> needed(kRoughnessNodes, 0);
        for (double r : vr) {
            const RoughnessWeights w = roughnessWeights(r);
            for (int q = 0; q < w.count; ++q) needed[w.node[q]] = 1;
        }
        const BrdfRoughnessTable table(lobes, lmax, needed, kRoughnessNodes, cache);
        for (std::size_t k = 0; k < lobes.size(); ++k) {
            lobeIds[k].assign(lobeDependsOnRoughness(lobes[k]) ? kRoughnessNodes : 1, -1);
            for (std::size_t i = 0; i < lobeIds[k].size(); ++i)
                if (!table.matrix(k, int(i)).empty()) lobeIds[k][i] = int(mats.size()), mats.push_back(table.matrix(k, int(i)));
        }
    } else {
        mats.resize(lobes.size());
        tbb::parallel_for(std::size_t(0), lobes.size(), [&](std::size_t k) {
            mats[k] = cache ? cache->matrix(lobes[k], lmax) : brdfMatrix(lobes[k], lmax);
        });
        for (std::size_t k = 0; k < lobes.size(); ++k) lobeIds[k] = {int(k)};
    }
    for (const std::vector<double>& B : mats) out->lobes.push_back(nonzeroEntries(B, n));
    // Each block's terms, in table-lobe order.
    const std::size_t K = kGlossyBlock, blocks = (nv + K - 1) / K;
    out->blockFirst.push_back(0);
    for (std::size_t b = 0; b < blocks; ++b) {
        std::map<std::uint32_t, GlossyVertexLobes::Term> terms;
        for (std::size_t lane = 0; lane < K && b * K + lane < nv; ++lane) {
            const std::size_t v = b * K + lane;
            const RoughnessWeights rw = roughnessVaries ? roughnessWeights(vr[v]) : RoughnessWeights{1, {0}, {1}};
            for (std::size_t k = 0; k < lobes.size(); ++k) {
                const bool shaped = roughnessVaries && lobeDependsOnRoughness(lobes[k]);
                for (int q = 0; q < (shaped ? rw.count : 1); ++q) {
                    const std::uint32_t id = std::uint32_t(lobeIds[k][shaped ? rw.node[q] : 0]);
                    GlossyVertexLobes::Term& t = terms.try_emplace(id, GlossyVertexLobes::Term{id, {}}).first->second;
                    for (int c = 0; c < 3; ++c) t.w[c][lane] += float(vw[v][k][c] * (shaped ? rw.weight[q] : 1.0));
                }
            }
        }
        for (const auto& [id, t] : terms) {
            bool zero = true;
            for (int c = 0; c < 3; ++c)
                for (std::size_t lane = 0; lane < K; ++lane) zero = zero && t.w[c][lane] == 0;
            if (!zero) out->terms.push_back(t);
        }
        out->blockFirst.push_back(std::uint32_t(out->terms.size()));
    }
    return out;
}

void glossyVertexLobeIntegrals(const GlossyVertexLobes& v, std::size_t block, int n, const float* y, float* u) {
    constexpr std::size_t K = kGlossyBlock;
    for (std::uint32_t t = v.blockFirst[block]; t < v.blockFirst[block + 1]; ++t) {
        const GlossyVertexLobes::Term& term = v.terms[t];
        for (const GlossyVertexLobes::Entry& e : v.lobes[term.lobe]) {
            const float* yj = y + std::size_t(e.j) * K;
            for (int c = 0; c < 3; ++c) {
                float* ui = u + (std::size_t(c) * n + e.i) * K;
                for (std::size_t q = 0; q < K; ++q) ui[q] += term.w[c][q] * (e.value * yj[q]);
            }
        }
    }
}

}  // namespace shbake
