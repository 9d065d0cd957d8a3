#include "render/render_glossy.h"
#include "render/render_material.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "shbake/transfer/brdf.h"
#include "shbake/transfer/brdf_table.h"
#include "shbake/core/error.h"
#include "shbake/transfer/glossy_transfer.h"
#include "shbake/core/sampling.h"
#include "shbake/core/sh.h"
#include "shbake/mesh/tangent_frame.h"
#include "shbake/mesh/transfer_format.h"
#include "core/format.h"
#include "mesh/tinygltf.h"

namespace shbake {

namespace {

// KHR_materials_anisotropy as the bake recorded it in "brdf" (material
// only): refused when malformed, when it is not the material's (stale: the
// file changed after the bake, or the bake predates anisotropy), or when the
// primitive's tangent frame would now come from another source.
Anisotropy bakedAnisotropy(const nlohmann::json& brdf, const ScenePrimitive& sp, const std::string& path,
                           const std::string& where) {
    const Anisotropy material = anisotropyOf(sp);
    const auto strength = brdf.find("anisotropyStrength");
    if (strength == brdf.end()) {
        if (material.active())
            throw Error(path, where + ": glossy transfer baked without KHR_materials_anisotropy, but the material has "
                                      "anisotropyStrength " + formatNumber("%g", material.strength) + ": bake again");
        return {};
    }
    const auto rotation = brdf.find("anisotropyRotation");
    if (!strength->is_number() || !(strength->get<double>() >= 0 && strength->get<double>() <= kMaxAnisotropyStrength) ||
        rotation == brdf.end() || !rotation->is_number() || !std::isfinite(rotation->get<double>()))
        throw Error(path, where + ": glossy transfer's brdf.anisotropyStrength is not a number in 0..1 or its "
                                  "anisotropyRotation not a number");
    const Anisotropy baked{strength->get<double>(), rotation->get<double>()};
    if (baked.strength != material.strength || baked.rotation != material.rotation)
        throw Error(path, where + ": glossy transfer baked with anisotropyStrength " + formatNumber("%g", baked.strength) +
                              ", anisotropyRotation " + formatNumber("%g", baked.rotation) + "; the material has " +
                              formatNumber("%g", material.strength) + ", " + formatNumber("%g", material.rotation) +
                              ": bake again");
    if (!baked.active()) return baked;
    // texel_glossy's primitive of texels has no triangles.
    const std::string source = anisotropyTangentSource(sp, path, sp.triangles.empty() && !sp.positions.empty());
    const auto recorded = brdf.find("tangentSource");
    if (recorded == brdf.end() || !recorded->is_string() || recorded->get<std::string>() != source)
        throw Error(path, where + ": glossy transfer's tangent frame was baked from " +
                              (recorded != brdf.end() && recorded->is_string() ? recorded->get<std::string>() : "(none)") +
                              ", the primitive's now comes from " + source + ": bake again");
    return baked;
}

}  // namespace

std::shared_ptr<const GlossyPrimitive> gltfGlossyTransfer(const GltfModel& gm, const nlohmann::json& conventions,
                                                          const ScenePrimitive& sp, const std::string& path,
                                                          const std::string& where, BrdfMatrixCache* cache) {
    const GlossyLayout layout = glossyLayoutOf(conventions, path, where);
    if (layout.lmax > kMaxGlossyLmax)
        throw Error(path, where + ": glossy transfer of lmax " + std::to_string(layout.lmax) + " (at most " +
                              std::to_string(kMaxGlossyLmax) + ")");
    const std::size_t nv = sp.positions.size();
    std::vector<float> M;
    if (!layout.identity) {
        M.resize(nv * layout.valuesPerVertex());
        decodeGlossyMatrices(layout, glossyMatricesBytes(gm, conventions, layout, nv, path, where), nv, M);
        for (float x : M)
            if (!std::isfinite(x))
                throw Error(path, where + " glossy matrices (accessors[" + std::to_string(conventions["matrices"]["accessor"].get<int>()) +
                                      "]) holds a non-finite value");
    }
    const auto brdfJ = conventions.find("brdf");
    if (brdfJ == conventions.end() || !brdfJ->is_object() || !brdfJ->contains("model") || !(*brdfJ)["model"].is_string())
        throw Error(path, where + ": glossy transfer without a \"brdf\" model");
    BrdfSpec spec;
    try {
        spec = parseBrdf((*brdfJ)["model"].get<std::string>());
    } catch (const Error& e) {
        throw Error(path, where + ": " + e.cause());
    }
    loadMeasuredBrdf(spec);  // measured=FILE: the MERL file at the path the bake recorded
    const double roughness = brdfJ->contains("roughnessFactor") && (*brdfJ)["roughnessFactor"].is_number()
                                 ? (*brdfJ)["roughnessFactor"].get<double>()
                                 : sp.roughnessFactor;
    const DielectricSpecular dielectric = dielectricSpecularOf(*brdfJ, dielectricSpecular(sp));  // as baked, else the material's
    const Anisotropy anisotropy = spec.model == BrdfModel::Material ? bakedAnisotropy(*brdfJ, sp, path, where) : Anisotropy{};
    std::vector<Vec3> directions;
    if (anisotropy.active())
        directions = anisotropyDirections(sp, vertexTangents(sp, tangentSourceOf(sp, path, where)), anisotropy.rotation);
    std::vector<std::string> warnings;
    auto textured = glossyVertexLobes(gm, sp, spec, roughness, dielectric, layout.lmax, path, where, warnings, cache);
    if (textured && anisotropy.active()) {
        // The roughness table holds isotropic lobes: an anisotropic material keeps its factors.
        warnings = textured->warnings;
        warnings.push_back(where + ": the material's textures are not applied to anisotropic glossy transfer (its factors are)");
        textured = nullptr;
    }
    std::vector<std::vector<double>> lobes;
    if (!textured)
        for (const BrdfLobe& lobe : anisotropicLobes(brdfLobes(spec, roughness, dielectric, sp.metallicFactor), anisotropy))
            lobes.push_back(cache ? cache->matrix(lobe, layout.lmax) : brdfMatrix(lobe, layout.lmax));
    auto out = makeGlossyPrimitive(layout.lmax, sp.positions, sp.normals, M, lobes,
                                   textured ? std::vector<RGB>{}
                                            : brdfLobeWeights(spec, {sp.baseColorFactor[0], sp.baseColorFactor[1], sp.baseColorFactor[2]},
                                                              sp.metallicFactor, dielectric),
                                   brdfName(spec), anisotropy.active() ? &directions : nullptr);
    out->warnings = textured ? textured->warnings : warnings;
    out->vertexLobes = std::move(textured);
    return out;
}

std::shared_ptr<GlossyPrimitive> makeGlossyPrimitive(int lmax, const std::vector<Float3>& positions,
                                                           const std::vector<Float3>& normals, const std::vector<float>& M,
                                                           const std::vector<std::vector<double>>& lobes,
                                                           const std::vector<RGB>& weights, const std::string& brdf,
                                                           const std::vector<Vec3>* directions) {
    const int n = shCount(lmax);
    const std::size_t nv = positions.size(), nn = std::size_t(n) * n, K = kGlossyBlock;
    auto g = std::make_shared<GlossyPrimitive>();
    g->lmax = lmax;
    g->vertices = nv;
    g->positions = positions;
    g->brdf = brdf;
    g->frames.resize(nv);
    if (lmax < 0 || lmax > kMaxGlossyLmax) throw Error("", "glossy transfer of lmax " + std::to_string(lmax) + ": at most " +
                                                          std::to_string(kMaxGlossyLmax));
    if (!M.empty() && M.size() != nv * nn && M.size() != 3 * nv * nn)
        throw Error("", "glossy transfer: " + std::to_string(M.size()) + " matrix values for " + std::to_string(nv) + " vertices");
    const int C = M.size() == 3 * nv * nn && nv > 0 ? 3 : 1;
    g->channels = C;
    // A_p = R_p M_p, transposed and coefficient-major within each block.
    const std::size_t channelSize = (nv + K - 1) / K * nn * K;
    g->local.assign(C * channelSize, 0.0f);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, K), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t v = r.begin(); v < r.end(); ++v) {
            const Vec3 nrm = normalized(toVec3(normals[v]));
            std::array<double, 3> t, b;
            std::vector<double> R;
            if (directions) {  // the anisotropic lobes' frame (t', n × t', n)
                t = (*directions)[v], b = cross(nrm, t);
                R = frameRotation({t, b, nrm}, lmax);
            } else {
                orthonormalBasis(nrm, t, b);
                R = localFrameRotation(nrm, lmax);
            }
            g->frames[v] = {toFloat3(t), toFloat3(b), toFloat3(nrm)};
            for (int c = 0; c < C; ++c) {
                float* A = &g->local[c * channelSize + v / K * nn * K + v % K];
                const float* Mv = M.empty() ? nullptr : &M[(v * C + c) * nn];
                for (int i = 0; i < n; ++i)
                    for (int j = 0; j < n; ++j) {
                        double s = 0;
                        if (!Mv) s = R[i * n + j];
                        else
                            for (int q = 0; q < n; ++q) s += R[i * n + q] * Mv[q * n + j];
                        A[(j * n + i) * K] = float(s);
                    }
            }
        }
    });
    // S_c = Σ_k w_k[c] B_k, its nonzero entries.
    std::vector<std::array<double, 3>> S(nn, {0, 0, 0});
    double largest = 0;
    for (std::size_t k = 0; k < lobes.size(); ++k)
        for (std::size_t e = 0; e < nn; ++e)
            for (int c = 0; c < 3; ++c) {
                S[e][c] += weights[k][c] * lobes[k][e];
                largest = std::max(largest, std::abs(S[e][c]));
            }
    for (std::size_t e = 0; e < nn; ++e)
        if (std::max({std::abs(S[e][0]), std::abs(S[e][1]), std::abs(S[e][2])}) > 1e-12 * largest)
            g->lobe.push_back({int(e / n), int(e % n), {float(S[e][0]), float(S[e][1]), float(S[e][2])}});
    return g;
}

std::array<double, 4> cameraEye(const Camera& camera) {
    const Mat4& m = camera.view;  // world → camera: x_c = R x + t, so the eye is −Rᵀ t
    if (camera.orthographic) return {m[2][0], m[2][1], m[2][2], 0.0};  // the camera's +Z (it looks down −Z)
    std::array<double, 4> e{0, 0, 0, 1};
    for (int k = 0; k < 3; ++k) e[k] = -(m[0][k] * m[0][3] + m[1][k] * m[1][3] + m[2][k] * m[2][3]);
    return e;
}

namespace {

// Four floats in one SSE register (GCC/Clang vector extension): the lanes
// are vertices of a block (two quads), so each lane's sums keep their order.
using F4 = float __attribute__((vector_size(16)));
struct F8 {  // a block's eight lanes
    F4 lo{}, hi{};
};
constexpr std::size_t kLanes = 4;
static_assert(kGlossyBlock == 2 * kLanes);

void load8(F8& v, const float* p) {
    std::memcpy(&v.lo, p, sizeof v.lo);
    std::memcpy(&v.hi, p + kLanes, sizeof v.hi);
}
void store8(float* p, const F8& v) {
    std::memcpy(p, &v.lo, sizeof v.lo);
    std::memcpy(p + kLanes, &v.hi, sizeof v.hi);
}
// acc += a · b, lane by lane.
void madd(F8& acc, const F8& a, const F8& b) {
    acc.lo += a.lo * b.lo;
    acc.hi += a.hi * b.hi;
}
void madd(F8& acc, const F8& a, float b) {
    acc.lo += a.lo * b;
    acc.hi += a.hi * b;
}

// u_c = S_c y(v_local) of one block toward `eye` into u[c n + i] (zero on
// entry; lanes past the last vertex stay zero).
void blockLobe(const GlossyPrimitive& g, std::size_t block, const std::array<double, 4>& eye, std::span<double> yv, F8* u) {
    const int n = shCount(g.lmax);
    const std::size_t K = kGlossyBlock, v0 = block * K, count = std::min(K, g.vertices - v0);
    // y(v_local) toward the eye (zero past the last vertex), the block's directions at once.
    std::array<double, kGlossyBlock> x{}, yy{}, zz{};
    for (std::size_t q = 0; q < count; ++q) {
        const Float3& p = g.positions[v0 + q];
        Vec3 d = eye[3] == 0 ? Vec3{eye[0], eye[1], eye[2]} : Vec3{eye[0] - p[0], eye[1] - p[1], eye[2] - p[2]};
        d = normalized(d);
        const auto& f = g.frames[v0 + q];
        Vec3 vl{dot(toVec3(f[0]), d), dot(toVec3(f[1]), d), dot(toVec3(f[2]), d)};
        vl[2] = std::max(vl[2], 1e-3);  // silhouettes: just above the horizon
        vl = normalized(vl);
        x[q] = vl[0], yy[q] = vl[1], zz[q] = vl[2];
    }
    evalSHUnit(g.lmax, count, x.data(), yy.data(), zz.data(), yv.data());
    std::array<float, shCount(kMaxGlossyLmax) * kGlossyBlock> y{};
    for (std::size_t q = 0; q < count; ++q)
        for (int j = 0; j < n; ++j) y[std::size_t(j) * K + q] = float(yv[q * n + j]);
    if (g.vertexLobes) {  // a textured material: per-vertex lobes (render_material.h)
        std::array<float, 3 * shCount(kMaxGlossyLmax) * kGlossyBlock> ub{};
        glossyVertexLobeIntegrals(*g.vertexLobes, block, n, y.data(), ub.data());
        for (std::size_t e = 0; e < 3 * std::size_t(n); ++e) load8(u[e], &ub[e * K]);
        return;
    }
    for (const GlossyLobeEntry& e : g.lobe) {
        F8 yj;
        load8(yj, &y[std::size_t(e.j) * K]);
        for (int c = 0; c < 3; ++c) madd(u[std::size_t(c) * n + e.i], yj, e.value[c]);
    }
}

// z_c = A_pᵀ u_c of one block into z[(c n + j) K + q], A_pᵀ read once for
// the three channels (mono).
void blockView(const GlossyPrimitive& g, std::size_t block, const F8* u, float* z) {
    const int n = shCount(g.lmax);
    const std::size_t nn = std::size_t(n) * n, K = kGlossyBlock;
    const float* At = &g.local[block * nn * K];
    if (g.channels == 3) {
        const std::size_t channelSize = g.local.size() / 3;
        for (int c = 0; c < 3; ++c)
            for (int j = 0; j < n; ++j) {
                F8 acc{};
                for (int i = 0; i < n; ++i) {
                    F8 a;
                    load8(a, At + c * channelSize + (std::size_t(j) * n + i) * K);
                    madd(acc, a, u[std::size_t(c) * n + i]);
                }
                store8(z + (std::size_t(c) * n + j) * K, acc);
            }
        return;
    }
    for (int j = 0; j < n; ++j) {
        F8 acc[3] = {};
        for (int i = 0; i < n; ++i) {
            F8 a;
            load8(a, At + (std::size_t(j) * n + i) * K);
            for (int c = 0; c < 3; ++c) madd(acc[c], a, u[std::size_t(c) * n + i]);
        }
        for (int c = 0; c < 3; ++c) store8(z + (std::size_t(c) * n + j) * K, acc[c]);
    }
}

// t_c = A_p L_c of one block into t[(c n + i) K + q] (L[c n + j], the
// first `used` coefficients of each channel), A_p read once for the three
// channels (mono).
void blockLit(const GlossyPrimitive& g, std::size_t block, const float* L, int used, float* t) {
    const int n = shCount(g.lmax);
    const std::size_t nn = std::size_t(n) * n, K = kGlossyBlock;
    const float* At = &g.local[block * nn * K];
    const std::size_t channelSize = g.local.size() / std::size_t(g.channels);
    for (int i = 0; i < n; ++i) {
        F8 acc[3] = {};
        for (int j = 0; j < used; ++j)
            for (int c = 0; c < 3; ++c) {
                F8 a;
                load8(a, At + (g.channels == 3 ? c * channelSize : 0) + (std::size_t(j) * n + i) * K);
                madd(acc[c], a, L[std::size_t(c) * n + j]);
            }
        for (int c = 0; c < 3; ++c) store8(t + (std::size_t(c) * n + i) * K, acc[c]);
    }
}

// A block's B_c into dst[4 (v0 + q) + c].
void storeRadiance(const GlossyPrimitive& g, std::size_t block, const F8* out, float* dst) {
    const std::size_t v0 = block * kGlossyBlock, count = std::min(kGlossyBlock, g.vertices - v0);
    for (std::size_t q = 0; q < count; ++q)
        for (int c = 0; c < 3; ++c) dst[4 * (v0 + q) + c] = q < kLanes ? out[c].lo[q] : out[c].hi[q - kLanes];
}

}  // namespace

void glossyVertexRadiance(const GlossyPrimitive& g, const SHCoefficients& sh, const std::array<double, 4>& eye, float* dst) {
    const int n = shCount(g.lmax), used = std::min(n, shCount(sh.lmax));
    const std::size_t K = kGlossyBlock, blocks = (g.vertices + K - 1) / K, perBlock = 3 * std::size_t(n) * K;
    std::vector<float> L(3 * std::size_t(n), 0.0f);
    for (int j = 0; j < used; ++j)
        for (int c = 0; c < 3; ++c) L[c * n + j] = float(sh.rgb[j][c]);
    std::lock_guard<std::mutex> lock(g.viewMutex);
    bool eyeKept = g.view.size() == blocks * perBlock && g.viewEye == eye;
    const bool lightKept = !eyeKept && g.lit.size() == blocks * perBlock && g.litL == L;
    if (!eyeKept && !lightKept) {
        if (g.called && g.lastEye == eye) {  // the eye stays, the lighting moved: z_c for this eye
            g.view.resize(blocks * perBlock);
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 16), [&](const tbb::blocked_range<std::size_t>& r) {
                std::vector<double> yv(kGlossyBlock * std::size_t(n));  // y(v_local), direction-major
                for (std::size_t b = r.begin(); b < r.end(); ++b) {
                    std::array<F8, 3 * shCount(kMaxGlossyLmax)> u{};
                    blockLobe(g, b, eye, yv, u.data());
                    blockView(g, b, u.data(), &g.view[b * perBlock]);
                }
            });
            g.viewEye = eye;
            eyeKept = true;
        } else {  // the eye moved: t_c for this lighting
            g.lit.resize(blocks * perBlock);
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 16), [&](const tbb::blocked_range<std::size_t>& r) {
                for (std::size_t b = r.begin(); b < r.end(); ++b) blockLit(g, b, L.data(), used, &g.lit[b * perBlock]);
            });
            g.litL = L;
        }
    }
    g.lastEye = eye;
    g.called = true;
    if (eyeKept) {
        // B_c = z_cᵀ L_c.
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 64), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t b = r.begin(); b < r.end(); ++b) {
                const float* z = &g.view[b * perBlock];
                F8 out[3] = {};
                for (int c = 0; c < 3; ++c)
                    for (int j = 0; j < used; ++j) {
                        F8 zj;
                        load8(zj, z + (std::size_t(c) * n + j) * K);
                        madd(out[c], zj, L[c * n + j]);
                    }
                storeRadiance(g, b, out, dst);
            }
        });
        return;
    }
    // B_c = u_cᵀ t_c, u_c toward this eye.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 16), [&](const tbb::blocked_range<std::size_t>& r) {
        std::vector<double> yv(kGlossyBlock * std::size_t(n));
        for (std::size_t b = r.begin(); b < r.end(); ++b) {
            std::array<F8, 3 * shCount(kMaxGlossyLmax)> u{};
            blockLobe(g, b, eye, yv, u.data());
            const float* t = &g.lit[b * perBlock];
            F8 out[3] = {};
            for (int c = 0; c < 3; ++c)
                for (int i = 0; i < n; ++i) {
                    F8 ti;
                    load8(ti, t + (std::size_t(c) * n + i) * K);
                    madd(out[c], ti, u[std::size_t(c) * n + i]);
                }
            storeRadiance(g, b, out, dst);
        }
    });
}

}  // namespace shbake
