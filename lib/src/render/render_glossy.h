// Glossy transfer in `evaluate` (issue 15): what the renderer keeps of a
// primitive's glossy transfer, and its exit radiance per vertex and frame.
//
// Per vertex (on the CPU, like diffuse transfer's t_v): t_local = A_p L with
// A_p = R_p M_p (the world → local SH rotation folded into the baked matrix
// once, at load), then B(v) = Σ_k w_k · t_localᵀ (B_k y(v_local)) toward the
// camera, v_local the unit direction from the vertex to the eye in the
// vertex's frame (t, b, n) (clamped just above the horizon at silhouettes).
// The lobe weights w_k come from the material's factors (base colour,
// metallic): the base colour texture is not applied to glossy primitives,
// whose per-vertex radiance is the whole exit radiance (the shader's albedo
// is set to 1 for them).
#pragma once
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/lighting/coefficients.h"
#include "shbake/core/math.h"
#include "shbake/render/render.h"
#include "shbake/mesh/scene.h"

namespace shbake {

struct GltfModel;

struct GlossyPrimitive {
    int lmax = 0;
    std::size_t vertices = 0;
    std::vector<float> local;               // A_p, vertex-major, row-major n × n
    std::vector<Float3> positions;          // world
    std::vector<std::array<Float3, 3>> frames;  // (t, b, n) per vertex
    std::vector<std::vector<double>> lobes;  // B_k, row-major n × n
    std::vector<RGB> weights;                // w_k
    std::string brdf;                        // brdfName()
};

// The glossy transfer of scene primitive `sp` from its conventions (encoding
// glossy-matrices). Throws Error(path, …) naming `where` on a malformed one.
std::shared_ptr<const GlossyPrimitive> gltfGlossyTransfer(const GltfModel& gm, const nlohmann::json& conventions,
                                                          const ScenePrimitive& sp, const std::string& path,
                                                          const std::string& where);

// The camera's eye in the world (perspective), or for an orthographic one
// the unit direction toward it (w = 0).
std::array<double, 4> cameraEye(const Camera& camera);

// B(v) of every vertex toward `eye` under lighting `sh` into dst[4 v + c].
void glossyVertexRadiance(const GlossyPrimitive& g, const SHCoefficients& sh, const std::array<double, 4>& eye, float* dst);

}  // namespace shbake
