// A mesh lit per vertex by a scene's transfer grid (`evaluate --grid G
// --at X,Y,Z`; issue 17, item 4), as a light probe grid lights a moving
// object, the lighting still dynamic.
//
// The mesh stands in the grid moved by `offset` (--at minus the centre of
// its bounds). Each vertex p_v takes the incident radiance of
// volume_format.h's sampleVolumeGrid there, L_c(p_v) = M_c(p_v) L_c (the
// trilinear blend of the kept corners k, volumeGridWeights, never across a
// wall), and shades as with distant lighting through its diffuse transfer
// T_v: the primitive's own, or for a primitive without transfer the
// unshadowed (1/π) Â_l Y_i(n_v), l ≤ 2 (addUnshadowedTransfer: the
// irradiance E/π per vertex, interpolated across its triangles). So
//     t_v,c = T_v,cᵀ M_c(p_v) L_c = z_v,cᵀ L_c,   z_v,c = Σ_k w_k M_c,kᵀ T_v,c.
// z_v (3 n floats, n the grid's coefficient count; the bands of T above the
// grid's lmax dropped) does not depend on the lighting: it is formed once,
// and a light turn costs 3 n multiply-adds a vertex (gridVertexRadiance),
// which the renderer takes as its per-vertex radiance (setVertexRadiance).
// Glossy and per-texel primitives get no z_v: they shade from the
// renderer's setLighting, the grid sampled at one point.
#pragma once
#include <cstddef>
#include <vector>

#include "shbake/core/math.h"
#include "shbake/core/rotation.h"
#include "shbake/lighting/coefficients.h"
#include "shbake/mesh/volume_format.h"
#include "shbake/render/render.h"

namespace shbake {

// Gives every primitive without transfer (rs.transfer filled out if empty)
// the unshadowed transfer of `lmax` (transfer.h's unshadowedTransfer at its
// vertices), so that the renderer shades it per vertex.
void addUnshadowedTransfer(RenderScene& rs, int lmax);

struct GridVertexLight {
    int n = 0;                   // the grid's coefficient count, shCount(lmax)
    std::vector<float> z;        // z_v,c,j at (v · 3 + c) · n + j, scene vertex order; 0 for glossy and per-texel primitives
    std::size_t vertices = 0;
    std::size_t outside = 0;     // vertices (moved) outside the grid's bounds, lit by its nearest points
};
// z_v of every vertex with diffuse transfer. Throws Error("", …) on a grid of
// vectors (a medium's).
GridVertexLight gridVertexLight(const VolumeGridData& grid, const RenderScene& rs, const Float3& offset);
// t_v of every vertex (4 floats a vertex, the 4th 0) under `light` turned
// by `rotation` (rotateCoefficients; bands past the grid's lmax dropped,
// missing ones zero): the renderer's setVertexRadiance. Each sum in the
// order j (deterministic).
std::vector<float> gridVertexRadiance(const GridVertexLight& g, const SHCoefficients& light, const Mat3& rotation);

}  // namespace shbake
