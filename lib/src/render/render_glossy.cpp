#include "render/render_glossy.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "shbake/transfer/brdf.h"
#include "shbake/core/error.h"
#include "shbake/transfer/glossy_transfer.h"
#include "shbake/core/sampling.h"
#include "shbake/core/sh.h"
#include "shbake/mesh/transfer_format.h"
#include "mesh/tinygltf.h"

namespace shbake {

std::shared_ptr<const GlossyPrimitive> gltfGlossyTransfer(const GltfModel& gm, const nlohmann::json& conventions,
                                                          const ScenePrimitive& sp, const std::string& path,
                                                          const std::string& where) {
    const tinygltf::Model& model = gm.model;
    const GlossyLayout layout = glossyLayoutOf(conventions, path, where);
    const int n = layout.coefficients();
    const std::size_t nv = sp.positions.size(), nn = std::size_t(n) * n;
    auto g = std::make_shared<GlossyPrimitive>();
    g->lmax = layout.lmax;
    g->vertices = nv;
    std::vector<float> M;
    if (!layout.identity) {
        const int index = conventions["matrices"]["accessor"].get<int>();
        if (index < 0 || index >= int(model.accessors.size())) throw Error(path, where + ": the glossy matrices' accessor does not exist");
        const tinygltf::Accessor& acc = model.accessors[index];
        const std::string aw = where + " glossy matrices (accessors[" + std::to_string(index) + "])";
        if (acc.type != TINYGLTF_TYPE_SCALAR || acc.componentType != layout.componentType() || acc.sparse.isSparse)
            throw Error(path, aw + " must be a SCALAR " + (layout.half ? "UNSIGNED_SHORT" : "FLOAT") + " accessor");
        if (acc.count != nv * nn)
            throw Error(path, aw + " has " + std::to_string(acc.count) + " values; " + std::to_string(nv) + " vertices need " +
                                  std::to_string(nv * nn));
        if (acc.bufferView < 0 || acc.bufferView >= int(model.bufferViews.size())) throw Error(path, aw + " has no bufferView");
        const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
        if (view.buffer < 0 || view.buffer >= int(model.buffers.size())) throw Error(path, aw + ": missing buffer");
        const std::vector<unsigned char>& data = model.buffers[view.buffer].data;
        const std::size_t start = view.byteOffset + acc.byteOffset, bytes = acc.count * layout.bytesPerValue();
        if ((view.byteStride != 0 && view.byteStride != std::size_t(layout.bytesPerValue())) ||
            start + bytes > std::min<std::size_t>(data.size(), view.byteOffset + view.byteLength))
            throw Error(path, aw + " lies outside its bufferView");
        M.resize(acc.count);
        decodeGlossyMatrices(layout, data.data() + start, nv, M);
        for (float x : M)
            if (!std::isfinite(x)) throw Error(path, aw + " holds a non-finite value");
    }
    // A_p = R_p M_p.
    g->local.resize(nv * nn);
    g->positions = sp.positions;
    g->frames.resize(nv);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 64), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t v = r.begin(); v < r.end(); ++v) {
            const Vec3 nrm = normalized(toVec3(sp.normals[v]));
            std::array<double, 3> t, b;
            orthonormalBasis(nrm, t, b);
            g->frames[v] = {toFloat3(t), toFloat3(b), toFloat3(nrm)};
            const std::vector<double> R = localFrameRotation(nrm, layout.lmax);
            float* A = &g->local[v * nn];
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) {
                    double s = 0;
                    if (M.empty()) s = R[i * n + j];
                    else
                        for (int q = 0; q < n; ++q) s += R[i * n + q] * M[v * nn + q * n + j];
                    A[i * n + j] = float(s);
                }
        }
    });
    const auto brdfJ = conventions.find("brdf");
    if (brdfJ == conventions.end() || !brdfJ->is_object() || !brdfJ->contains("model") || !(*brdfJ)["model"].is_string())
        throw Error(path, where + ": glossy transfer without a \"brdf\" model");
    BrdfSpec spec;
    try {
        spec = parseBrdf((*brdfJ)["model"].get<std::string>());
    } catch (const Error& e) {
        throw Error(path, where + ": " + e.cause());
    }
    const double roughness = brdfJ->contains("roughnessFactor") && (*brdfJ)["roughnessFactor"].is_number()
                                 ? (*brdfJ)["roughnessFactor"].get<double>()
                                 : sp.roughnessFactor;
    g->brdf = brdfName(spec);
    for (const BrdfLobe& lobe : brdfLobes(spec, roughness)) g->lobes.push_back(brdfMatrix(lobe, layout.lmax));
    g->weights = brdfLobeWeights(spec, {sp.baseColorFactor[0], sp.baseColorFactor[1], sp.baseColorFactor[2]}, sp.metallicFactor);
    return g;
}

std::array<double, 4> cameraEye(const Camera& camera) {
    const Mat4& m = camera.view;  // world → camera: x_c = R x + t, so the eye is −Rᵀ t
    if (camera.orthographic) return {m[2][0], m[2][1], m[2][2], 0.0};  // the camera's +Z (it looks down −Z)
    std::array<double, 4> e{0, 0, 0, 1};
    for (int k = 0; k < 3; ++k) e[k] = -(m[0][k] * m[0][3] + m[1][k] * m[1][3] + m[2][k] * m[2][3]);
    return e;
}

void glossyVertexRadiance(const GlossyPrimitive& g, const SHCoefficients& sh, const std::array<double, 4>& eye, float* dst) {
    const int n = shCount(g.lmax), used = std::min(n, shCount(sh.lmax));
    const std::size_t nn = std::size_t(n) * n;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, g.vertices, 256), [&](const tbb::blocked_range<std::size_t>& r) {
        std::vector<double> y(n), t(3 * std::size_t(n)), u(n);
        for (std::size_t v = r.begin(); v < r.end(); ++v) {
            const float* A = &g.local[v * nn];
            for (int i = 0; i < n; ++i) {
                double s[3] = {0, 0, 0};
                for (int j = 0; j < used; ++j)
                    for (int c = 0; c < 3; ++c) s[c] += double(A[i * n + j]) * sh.rgb[j][c];
                for (int c = 0; c < 3; ++c) t[c * n + i] = s[c];
            }
            const Float3& p = g.positions[v];
            Vec3 d = eye[3] == 0 ? Vec3{eye[0], eye[1], eye[2]} : Vec3{eye[0] - p[0], eye[1] - p[1], eye[2] - p[2]};
            d = normalized(d);
            const auto& f = g.frames[v];
            Vec3 vl{dot(toVec3(f[0]), d), dot(toVec3(f[1]), d), dot(toVec3(f[2]), d)};
            vl[2] = std::max(vl[2], 1e-3);  // silhouettes: just above the horizon
            vl = normalized(vl);
            evalSH(g.lmax, vl[0], vl[1], vl[2], y);
            double out[3] = {0, 0, 0};
            for (std::size_t k = 0; k < g.lobes.size(); ++k) {
                lobeViewIntegrals(g.lobes[k], y, u);
                for (int c = 0; c < 3; ++c) {
                    double e = 0;
                    for (int i = 0; i < n; ++i) e += t[c * n + i] * u[i];
                    out[c] += g.weights[k][c] * e;
                }
            }
            for (int c = 0; c < 3; ++c) dst[4 * v + c] = float(out[c]);
        }
    });
}

}  // namespace shbake
