// Tangent frames per vertex, for KHR_materials_anisotropy's anisotropy
// direction (issue 15 item 7).
//
// The tangent t of a vertex is unit and perpendicular to its normal n, the
// bitangent b = w n × t with w = ±1 (glTF 2.0 §3.7.2.1), from:
//  - TANGENT (ScenePrimitive::tangents, world frame) when the primitive has
//    it: xyz made perpendicular to n (Gram–Schmidt), w as given;
//  - else TEXCOORD_0 (ScenePrimitive::uv0): per triangle, ∂p/∂u and ∂p/∂v
//    from its UV derivatives (triangles with a zero UV area skipped), summed
//    per vertex over its triangles, t the sum of ∂p/∂u made perpendicular
//    to n, w the sign that makes b point along −∂p/∂v (up in the image,
//    glTF's normal-texture convention). Not MikkTSpace: seams and mirrored
//    UVs are not split, so a vertex shared across a seam gets the sum.
// A vertex whose t comes out zero or non-finite (a zero TANGENT, UVs that
// do not vary about it) takes t, b of orthonormalBasis(n) (sampling.h).
#pragma once
#include <array>
#include <string>
#include <vector>

#include "shbake/core/math.h"
#include "shbake/mesh/scene.h"

namespace shbake {

enum class TangentSource { Attribute, Texcoord };
std::string tangentSourceName(TangentSource source);  // "TANGENT", "TEXCOORD_0"

// TANGENT when the primitive has it, else TEXCOORD_0 when it has UVs and
// triangles; else throws Error(path, where + ": KHR_materials_anisotropy
// needs a tangent frame, and the primitive has neither TANGENT nor TEXCOORD_0").
TangentSource tangentSourceOf(const ScenePrimitive& prim, const std::string& path, const std::string& where);

// Per vertex (t, w): the header's tangent and bitangent sign from `source`.
std::vector<std::array<double, 4>> vertexTangents(const ScenePrimitive& prim, TangentSource source);

// The anisotropy direction per vertex, t' = cos(r) t + sin(r) b (the
// tangent turned by anisotropyRotation r counter-clockwise toward b), unit
// and perpendicular to the vertex's normal: the x axis of the anisotropic
// lobe's frame (t', n × t', n) (brdf.h).
std::vector<Vec3> anisotropyDirections(const ScenePrimitive& prim, const std::vector<std::array<double, 4>>& tangents,
                                       double rotation);

}  // namespace shbake
