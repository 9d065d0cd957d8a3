// Glossy transfer in `evaluate` (issue 15): what the renderer keeps of a
// primitive's glossy transfer, and its exit radiance per vertex and frame.
//
// Per vertex (on the CPU, like diffuse transfer's t_v), with A_p = R_p M_p
// (the world → local SH rotation folded into the baked matrix once, at
// load) and v_local the unit direction from the vertex to the eye in the
// vertex's frame (t, b, n) (clamped just above the horizon at silhouettes):
//     B_c(v) = Σ_k w_k[c] · (A_p L_c)ᵀ B_k y(v_local) = z_cᵀ L_c,
//     z_c = A_pᵀ S_c y(v_local),  S_c = Σ_k w_k[c] B_k,
// z_c the view-dependent transfer vector (3 n floats), or, grouped the other
// way,
//     B_c(v) = u_cᵀ t_c,  u_c = S_c y(v_local),  t_c = A_p L_c,
// t_c the transferred incident radiance in the local frame (3 n floats).
// Each is kept for the next frame: z_c while the eye stays (a light turn
// then costs what diffuse RGB transfer costs, 3 n multiply-adds a vertex),
// t_c while the lighting stays (a camera turn then costs y(v_local), S_c's
// entries and 3 n a vertex). The 3 n² of forming either (A_p read once for
// the three channels) are paid only when both change: z_c when the eye is
// the last call's, t_c otherwise. The two groupings agree to float
// rounding (the image of a frame may depend on that history by as much;
// on the threads, never). S_c keeps the nonzero entries only: an
// isotropic lobe couples equal m alone (85 of the 625 entries at lmax 4;
// an anisotropic one more: 171 at roughness 0.5, strength 0.5 in brdf_test);
// entries below 1e-12 of the largest are the fit's round-off and dropped.
// The loops run over blocks of kGlossyBlock vertices along contiguous floats
// (a vertex per vector lane; vectorised without reassociating anything):
// each vertex's sums have a fixed order whatever the threads.
// The lobe weights w_k come from the material's factors (base colour,
// metallic); a textured material's come per vertex, with its lobes
// (render_material.h: u_c per vertex in place of S_c y). The per-vertex
// radiance is the whole exit radiance (the shader's albedo is set to 1 for
// glossy primitives).
#pragma once
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/lighting/coefficients.h"
#include "shbake/core/math.h"
#include "shbake/render/render.h"
#include "shbake/mesh/scene.h"

namespace shbake {

struct GltfModel;
struct GlossyVertexLobes;  // render_material.h
class BrdfMatrixCache;     // shbake/transfer/brdf_table.h

constexpr std::size_t kGlossyBlock = 8;

struct GlossyLobeEntry {
    int i, j;
    float value[3];  // S_c,ij per channel
};

struct GlossyPrimitive {
    int lmax = 0;
    std::size_t vertices = 0;
    // (A_p)_ij of vertex p = b kGlossyBlock + q at local[(b n² + j n + i) kGlossyBlock + q]
    // (A_pᵀ, coefficient-major within its block); the last block zero-padded.
    // Three channels (interreflected): channel c's at local[c·(blocks n² K) + …].
    std::vector<float> local;
    int channels = 1;
    std::vector<Float3> positions;              // world
    std::vector<std::array<Float3, 3>> frames;  // (t, b, n) per vertex
    std::vector<GlossyLobeEntry> lobe;          // S_c's nonzero entries, row-major order
    std::string brdf;                           // brdfName()
    // A textured material (render_material.h): per-vertex lobes in place of S_c; null otherwise.
    std::shared_ptr<const GlossyVertexLobes> vertexLobes;
    std::vector<std::string> warnings;          // textures not applied, one line each
    // glossyVertexRadiance's caches (the mutex lets renderers share the
    // primitive): z_c of eye viewEye at view[(b 3 n + c n + j) kGlossyBlock + q],
    // t_c of lighting litL (L_c as used, 3 n floats) at lit[(b 3 n + c n + i)
    // kGlossyBlock + q]; empty when not formed; lastEye: the last call's eye.
    mutable std::mutex viewMutex;
    mutable std::vector<float> view, lit, litL;
    mutable std::array<double, 4> viewEye{}, lastEye{};
    mutable bool called = false;
};

// A glossy primitive from its vertices (world positions and normals), its
// baked matrices M_p (vertex-major, row-major n × n, one or three a vertex
// (glossy_transfer.h); empty for M_p = I), and
// the BRDF's lobe matrices B_k (brdfMatrix()) with their weights w_k.
// Each vertex's frame is (t, b, n) of orthonormalBasis(n), which an
// isotropic lobe's matrix makes immaterial; anisotropic lobes (brdf.h) need
// their frame (t', n × t', n): `directions` gives t' per vertex (unit, ⊥ n;
// anisotropyDirections()).
std::shared_ptr<GlossyPrimitive> makeGlossyPrimitive(int lmax, const std::vector<Float3>& positions,
                                                           const std::vector<Float3>& normals, const std::vector<float>& M,
                                                           const std::vector<std::vector<double>>& lobes,
                                                           const std::vector<RGB>& weights, const std::string& brdf,
                                                           const std::vector<Vec3>* directions = nullptr);

// The glossy transfer of scene primitive `sp` from its conventions (encoding
// glossy-matrices), its material's textures applied (render_material.h);
// the lobe matrices through `cache` when given. Throws Error(path, …) naming `where` on a malformed one.
std::shared_ptr<const GlossyPrimitive> gltfGlossyTransfer(const GltfModel& gm, const nlohmann::json& conventions,
                                                          const ScenePrimitive& sp, const std::string& path,
                                                          const std::string& where, BrdfMatrixCache* cache = nullptr);

// The camera's eye in the world (perspective), or for an orthographic one
// the unit direction toward it (w = 0).
std::array<double, 4> cameraEye(const Camera& camera);

// B(v) of every vertex toward `eye` under lighting `sh` into dst[4 v + c]
// (from z_c or t_c, whichever is kept for `eye` or `sh`; see above).
void glossyVertexRadiance(const GlossyPrimitive& g, const SHCoefficients& sh, const std::array<double, 4>& eye, float* dst);

}  // namespace shbake
