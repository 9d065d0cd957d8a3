#include "shbake/mesh/tangent_frame.h"

#include <cmath>

#include "shbake/core/error.h"
#include "shbake/core/sampling.h"

namespace shbake {

namespace {

// t − n (n·t), unit; false when it is zero or not finite.
bool perpendicularUnit(const Vec3& n, const Vec3& t, Vec3& out) {
    const Vec3 p = sub(t, scale(n, dot(n, t)));
    const double len = length(p);
    if (!(len > 0) || !std::isfinite(len)) return false;
    out = scale(p, 1 / len);
    return true;
}

}  // namespace

std::string tangentSourceName(TangentSource source) { return source == TangentSource::Attribute ? "TANGENT" : "TEXCOORD_0"; }

TangentSource tangentSourceOf(const ScenePrimitive& prim, const std::string& path, const std::string& where) {
    if (!prim.tangents.empty() && prim.tangents.size() == prim.positions.size()) return TangentSource::Attribute;
    if (!prim.uv0.empty() && prim.uv0.size() == prim.positions.size() && !prim.triangles.empty()) return TangentSource::Texcoord;
    throw Error(path, where + ": KHR_materials_anisotropy needs a tangent frame, and the primitive has neither TANGENT nor TEXCOORD_0");
}

std::vector<std::array<double, 4>> vertexTangents(const ScenePrimitive& prim, TangentSource source) {
    const std::size_t nv = prim.positions.size();
    std::vector<Vec3> t(nv, Vec3{0, 0, 0}), up(nv, Vec3{0, 0, 0});  // Σ ∂p/∂u, Σ −∂p/∂v
    std::vector<double> sign(nv, 1.0);
    if (source == TangentSource::Attribute) {
        for (std::size_t v = 0; v < nv; ++v) {
            t[v] = {prim.tangents[v][0], prim.tangents[v][1], prim.tangents[v][2]};
            sign[v] = prim.tangents[v][3] < 0 ? -1.0 : 1.0;
        }
    } else {
        for (std::size_t k = 0; k + 2 < prim.triangles.size(); k += 3) {
            const std::uint32_t a = prim.triangles[k], b = prim.triangles[k + 1], c = prim.triangles[k + 2];
            const Vec3 e1 = sub(toVec3(prim.positions[b]), toVec3(prim.positions[a]));
            const Vec3 e2 = sub(toVec3(prim.positions[c]), toVec3(prim.positions[a]));
            const double du1 = double(prim.uv0[b][0]) - prim.uv0[a][0], dv1 = double(prim.uv0[b][1]) - prim.uv0[a][1];
            const double du2 = double(prim.uv0[c][0]) - prim.uv0[a][0], dv2 = double(prim.uv0[c][1]) - prim.uv0[a][1];
            const double det = du1 * dv2 - du2 * dv1;
            if (!(std::abs(det) > 0)) continue;  // no UV area: no derivatives
            // [e1 e2] = [∂p/∂u ∂p/∂v] [[du1 du2] [dv1 dv2]].
            const Vec3 pu = scale(sub(scale(e1, dv2), scale(e2, dv1)), 1 / det);
            const Vec3 pv = scale(sub(scale(e2, du1), scale(e1, du2)), 1 / det);
            for (std::uint32_t v : {a, b, c}) t[v] = add(t[v], pu), up[v] = sub(up[v], pv);
        }
    }
    std::vector<std::array<double, 4>> out(nv);
    for (std::size_t v = 0; v < nv; ++v) {
        const Vec3 n = normalized(toVec3(prim.normals[v]));
        Vec3 tv;
        if (!perpendicularUnit(n, t[v], tv)) {
            std::array<double, 3> ft, fb;
            orthonormalBasis(n, ft, fb);
            out[v] = {ft[0], ft[1], ft[2], 1.0};
            continue;
        }
        if (source == TangentSource::Texcoord) sign[v] = dot(cross(n, tv), up[v]) < 0 ? -1.0 : 1.0;
        out[v] = {tv[0], tv[1], tv[2], sign[v]};
    }
    return out;
}

std::vector<Vec3> anisotropyDirections(const ScenePrimitive& prim, const std::vector<std::array<double, 4>>& tangents,
                                       double rotation) {
    const double c = std::cos(rotation), s = std::sin(rotation);
    std::vector<Vec3> out(tangents.size());
    for (std::size_t v = 0; v < tangents.size(); ++v) {
        const Vec3 n = normalized(toVec3(prim.normals[v])), t{tangents[v][0], tangents[v][1], tangents[v][2]};
        const Vec3 b = scale(cross(n, t), tangents[v][3]);  // unit: t is unit and ⊥ n
        out[v] = normalized(add(scale(t, c), scale(b, s)));
    }
    return out;
}

}  // namespace shbake
