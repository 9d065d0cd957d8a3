#include "shbake/transfer/brdf_table.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <tbb/parallel_for.h>

#include "shbake/core/error.h"
#include "shbake/core/math.h"
#include "shbake/core/sh.h"

namespace shbake {

double roughnessNode(int i, int nodes) { return double(i) / (nodes - 1); }

RoughnessWeights roughnessWeights(double roughness, int nodes) {
    const double x = std::clamp(std::isfinite(roughness) ? roughness : 1.0, 0.0, 1.0) * (nodes - 1);
    const int i = std::min(int(x), nodes - 2);
    const double t = x - i;
    RoughnessWeights w;
    if (t == 0) {  // on node i: that node alone
        w.count = 1, w.node[0] = i, w.weight[0] = 1;
        return w;
    }
    if (t == 1) {
        w.count = 1, w.node[0] = i + 1, w.weight[0] = 1;
        return w;
    }
    // Catmull–Rom on p_{i−1}, p_i, p_{i+1}, p_{i+2}; a missing end neighbour
    // is the linear extrapolation (p_{−1} = 2 p_0 − p_1, p_K = 2 p_{K−1} − p_{K−2}).
    const double t2 = t * t, t3 = t2 * t;
    double c[4] = {(-t3 + 2 * t2 - t) / 2, (3 * t3 - 5 * t2 + 2) / 2, (-3 * t3 + 4 * t2 + t) / 2, (t3 - t2) / 2};
    if (i == 0) c[1] += 2 * c[0], c[2] -= c[0], c[0] = 0;
    if (i + 2 == nodes) c[2] += 2 * c[3], c[1] -= c[3], c[3] = 0;
    for (int q = 0; q < 4; ++q)
        if (c[q] != 0) w.node[w.count] = i - 1 + q, w.weight[w.count] = c[q], ++w.count;
    return w;
}

RoughnessWeights nearestRoughnessNode(double roughness, int nodes) {
    const double x = std::clamp(std::isfinite(roughness) ? roughness : 1.0, 0.0, 1.0) * (nodes - 1);
    RoughnessWeights w;
    w.count = 1, w.node[0] = int(std::lround(x)), w.weight[0] = 1;
    return w;
}

bool lobeDependsOnRoughness(const BrdfLobe& lobe) { return lobe.shape == LobeShape::Ggx; }

std::vector<double> BrdfMatrixCache::matrix(const BrdfLobe& lobe, int lmax) {
    if (lobe.shape == LobeShape::Measured) return brdfMatrix(lobe, lmax);
    const Key key{int(lobe.shape), int(lobe.fresnel), lmax, lobe.exponent, lobe.alpha};
    {
        const std::lock_guard<std::mutex> lock(mutex_);
        if (const auto it = kept_.find(key); it != kept_.end()) return it->second;
    }
    std::vector<double> B = brdfMatrix(lobe, lmax);  // outside the lock: another thread may compute the same bits
    const std::lock_guard<std::mutex> lock(mutex_);
    return kept_.try_emplace(key, std::move(B)).first->second;
}

BrdfRoughnessTable::BrdfRoughnessTable(const std::vector<BrdfLobe>& lobes, int lmax, const std::vector<char>& needed,
                                       int nodes, BrdfMatrixCache* cache)
    : lmax_(lmax), nodes_(nodes), lobes_(lobes), matrices_(lobes.size()) {
    if (nodes < 2) throw Error("", "a roughness table needs two nodes or more");
    if (!needed.empty() && needed.size() != std::size_t(nodes)) throw Error("", "a roughness table's node mask of the wrong size");
    std::vector<std::pair<std::size_t, int>> jobs;  // (lobe, node)
    for (std::size_t k = 0; k < lobes.size(); ++k) {
        matrices_[k].resize(lobeDependsOnRoughness(lobes[k]) ? nodes : 1);
        if (!lobeDependsOnRoughness(lobes[k])) jobs.push_back({k, 0});
        else
            for (int i = 0; i < nodes; ++i)
                if (needed.empty() || needed[i]) jobs.push_back({k, i});
    }
    tbb::parallel_for(std::size_t(0), jobs.size(), [&](std::size_t j) {
        const auto [k, i] = jobs[j];
        BrdfLobe lobe = lobes_[k];
        if (lobeDependsOnRoughness(lobe)) {
            const double r = roughnessNode(i, nodes);
            lobe.alpha = std::max(kMinAlpha, r * r);  // brdfLobes()' α
        }
        matrices_[k][i] = cache ? cache->matrix(lobe, lmax_) : brdfMatrix(lobe, lmax_);
    });
}

const std::vector<double>& BrdfRoughnessTable::matrix(std::size_t k, int node) const {
    return matrices_[k][lobeDependsOnRoughness(lobes_[k]) ? node : 0];
}

std::vector<double> BrdfRoughnessTable::interpolate(std::size_t k, const RoughnessWeights& w) const {
    if (!lobeDependsOnRoughness(lobes_[k])) return matrices_[k][0];
    std::vector<double> B(matrices_[k][w.node[0]].size(), 0.0);
    for (int q = 0; q < w.count; ++q) {
        const std::vector<double>& M = matrices_[k][w.node[q]];
        if (M.empty() || M.size() != B.size()) throw Error("", "roughness node " + std::to_string(w.node[q]) + " was not built");
        for (std::size_t e = 0; e < B.size(); ++e) B[e] += w.weight[q] * M[e];
    }
    return B;
}

nlohmann::json brdfTextureMetadata(const BrdfSpec& spec) {
    using json = nlohmann::json;
    if (spec.model == BrdfModel::Measured) return nullptr;
    json j;
    j["applied"] = "by the renderer, per vertex (the bake's matrices do not depend on the BRDF): each texture sampled "
                   "bilinearly at the vertex's TEXCOORD_n with its sampler's wrap modes, times its factor; a texture "
                   "with KHR_texture_transform or without that TEXCOORD_n is not applied (a warning names the material)";
    j["baseColorTexture"] = "rgb, sRGB decoded, times baseColorFactor";
    if (spec.model != BrdfModel::Material) return j;
    j["metallicRoughnessTexture"] = "b: metallic, times metallicFactor; g: roughness, times roughnessFactor";
    j["KHR_materials_specular"] = "specularTexture.a times specularFactor; specularColorTexture.rgb, sRGB decoded, "
                                  "times specularColorFactor";
    j["KHR_materials_ior"] = "ior only (the extension has no texture)";
    j["roughnessTable"] = {
        {"nodes", kRoughnessNodes},
        {"spacing", "uniform in roughness: r_i = i/" + std::to_string(kRoughnessNodes - 1)},
        {"interpolation", "Catmull-Rom through B_k(r_i) (uniform knots; at the ends the missing neighbour linearly "
                          "extrapolated), for the GGX lobes; the other lobes do not depend on roughness"},
        {"lobes", "the material's four (f_3 = s/pi always, w_3 = 0 where F90 = 1), weights per vertex from its "
                  "textured base colour, metallic, specular and specular colour"}};
    return j;
}

double lobeMatrixError(const std::vector<double>& A, const std::vector<double>& B, int lmax) {
    const int n = shCount(lmax), nphi = 2 * lmax + 2;
    // ‖M y(v)‖² is a polynomial of degree 2 lmax in (x, y, z): lmax + 1
    // Gauss–Legendre nodes in cos θ_v and 2 lmax + 2 azimuths integrate it exactly.
    std::vector<double> mus, wmu;
    gaussLegendre(lmax + 1, mus, wmu);
    double num = 0, den = 0;
    std::vector<double> y(n);
    for (std::size_t a = 0; a < mus.size(); ++a) {
        const double mu = 0.5 + 0.5 * mus[a], st = std::sqrt(std::max(0.0, 1 - mu * mu));
        for (int p = 0; p < nphi; ++p) {
            const double phi = 2 * std::numbers::pi * (p + 0.5) / nphi, w = 0.5 * wmu[a];
            evalSH(lmax, st * std::cos(phi), st * std::sin(phi), mu, y);
            for (int i = 0; i < n; ++i) {
                double d = 0, b = 0;
                for (int j = 0; j < n; ++j) d += (A[i * n + j] - B[i * n + j]) * y[j], b += B[i * n + j] * y[j];
                num += w * d * d, den += w * b * b;
            }
        }
    }
    return den > 0 ? std::sqrt(num / den) : (num > 0 ? INFINITY : 0.0);
}

}  // namespace shbake
