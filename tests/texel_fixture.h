// The low-poly scene of the per-texel tests (issue 16): a unit box standing
// on a 4 × 4 ground plane, as a .gltf with its buffer in a data URI.
//
//  - ground: y = 0 over [-2, 2]², normal +y; box: [-0.5, 0.5] × [0, 1] ×
//    [-0.5, 0.5], outward normals, 4 vertices per face (flat shading); both
//    counter-clockwise from outside, one white non-metallic material.
//  - Each face is an (n+1) × (n+1) grid of vertices (n = 1: 4 + 24
//    vertices, the low-poly scene; larger n: the same surfaces subdivided,
//    the dense per-vertex reference).
//  - TEXCOORD_1 is the lightmap: the ground fills [0, 1]² (u = (x+2)/4,
//    v = (z+2)/4); the box's faces sit in a 3 × 2 grid of cells, each face
//    inset by kInset of its cell. TEXCOORD_0 maps every face onto [0, 1]²
//    (the box's six faces overlap there).
#pragma once
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "fixtures.h"

namespace shbake::fixtures {

struct BoxFace {
    std::array<float, 3> origin, du, dv, normal;  // point = origin + s du + t dv, s, t ∈ [0, 1]
};

// Ground first, then the box's +x, −x, +y, −y, +z, −z faces; du × dv is the
// outward normal, so (s, t) runs counter-clockwise seen from outside.
inline std::vector<BoxFace> boxOnPlaneFaces() {
    return {{{-2, 0, 2}, {4, 0, 0}, {0, 0, -4}, {0, 1, 0}},
            {{0.5f, 0, 0.5f}, {0, 0, -1}, {0, 1, 0}, {1, 0, 0}},
            {{-0.5f, 0, -0.5f}, {0, 0, 1}, {0, 1, 0}, {-1, 0, 0}},
            {{-0.5f, 1, 0.5f}, {1, 0, 0}, {0, 0, -1}, {0, 1, 0}},
            {{-0.5f, 0, -0.5f}, {1, 0, 0}, {0, 0, 1}, {0, -1, 0}},
            {{-0.5f, 0, 0.5f}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}},
            {{0.5f, 0, -0.5f}, {-1, 0, 0}, {0, 1, 0}, {0, 0, -1}}};
}

constexpr double kBoxUvInset = 0.06;  // of a cell: 0.02 of the atlas, 10 texels at 512²

// The lightmap UV (TEXCOORD_1) of face f at (s, t).
inline std::array<float, 2> boxOnPlaneUv(int f, double s, double t) {
    if (f == 0) return {float(s), float(1 - t)};  // u = (x+2)/4, v = (z+2)/4
    const int cell = f - 1, col = cell % 3, row = cell / 3;
    const double w = 1.0 / 3, h = 0.5;
    const double u = (col + kBoxUvInset + s * (1 - 2 * kBoxUvInset)) * w;
    const double v = (row + kBoxUvInset + (1 - t) * (1 - 2 * kBoxUvInset)) * h;
    return {float(u), float(v)};
}

// Bad UVs for the error tests: every TEXCOORD_1 times `uvScale`, vertex 0's
// TEXCOORD_1 NaN, or no TEXCOORD at all; `boxInstances` nodes instancing the
// box (each an atlas of its own in a per-texel bake).
struct BoxOnPlaneFaults {
    double uvScale = 1;
    bool nanUv = false;
    bool noUvs = false;
    int boxInstances = 1;
};

// Writes the scene (n cells per face side) to `path`; returns it.
inline std::string writeBoxOnPlane(const std::string& path, int n, const BoxOnPlaneFaults& faults = {}) {
    using nlohmann::json;
    const std::vector<BoxFace> faces = boxOnPlaneFaces();
    std::string bin;
    json accessors = json::array(), views = json::array(), meshes = json::array(), nodes = json::array();
    auto view = [&](const void* data, std::size_t bytes, int target) {
        while (bin.size() % 4) bin.push_back('\0');
        views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}, {"target", target}});
        bin.append(static_cast<const char*>(data), bytes);
        return int(views.size()) - 1;
    };
    for (int prim = 0; prim < 2; ++prim) {
        std::vector<float> pos, nor, uv0, uv1;
        std::vector<std::uint32_t> idx;
        const int first = prim == 0 ? 0 : 1, last = prim == 0 ? 1 : 7;
        for (int f = first; f < last; ++f) {
            const BoxFace& F = faces[f];
            const std::uint32_t base = std::uint32_t(pos.size() / 3);
            for (int j = 0; j <= n; ++j)
                for (int i = 0; i <= n; ++i) {
                    const double s = double(i) / n, t = double(j) / n;
                    for (int c = 0; c < 3; ++c) pos.push_back(float(F.origin[c] + s * F.du[c] + t * F.dv[c]));
                    nor.insert(nor.end(), F.normal.begin(), F.normal.end());
                    uv0.push_back(float(s)), uv0.push_back(float(1 - t));
                    const std::array<float, 2> l = boxOnPlaneUv(f, s, t);
                    uv1.push_back(float(l[0] * faults.uvScale)), uv1.push_back(float(l[1] * faults.uvScale));
                }
            for (int j = 0; j < n; ++j)
                for (int i = 0; i < n; ++i) {
                    const std::uint32_t a = base + std::uint32_t(j * (n + 1) + i), b = a + 1, c = a + std::uint32_t(n + 1), d = c + 1;
                    idx.insert(idx.end(), {a, b, d, a, d, c});
                }
        }
        if (faults.nanUv) uv1[0] = std::nanf("");
        const std::size_t V = pos.size() / 3;
        std::array<float, 3> lo{1e30f, 1e30f, 1e30f}, hi{-1e30f, -1e30f, -1e30f};
        for (std::size_t v = 0; v < V; ++v)
            for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], pos[3 * v + c]), hi[c] = std::max(hi[c], pos[3 * v + c]);
        const int a0 = int(accessors.size());
        accessors.push_back({{"bufferView", view(pos.data(), pos.size() * 4, 34962)}, {"componentType", 5126}, {"count", V},
                             {"type", "VEC3"}, {"min", lo}, {"max", hi}});
        accessors.push_back({{"bufferView", view(nor.data(), nor.size() * 4, 34962)}, {"componentType", 5126}, {"count", V}, {"type", "VEC3"}});
        accessors.push_back({{"bufferView", view(uv0.data(), uv0.size() * 4, 34962)}, {"componentType", 5126}, {"count", V}, {"type", "VEC2"}});
        accessors.push_back({{"bufferView", view(uv1.data(), uv1.size() * 4, 34962)}, {"componentType", 5126}, {"count", V}, {"type", "VEC2"}});
        accessors.push_back({{"bufferView", view(idx.data(), idx.size() * 4, 34963)}, {"componentType", 5125}, {"count", idx.size()}, {"type", "SCALAR"}});
        json attributes = {{"POSITION", a0}, {"NORMAL", a0 + 1}, {"TEXCOORD_0", a0 + 2}, {"TEXCOORD_1", a0 + 3}};
        if (faults.noUvs) attributes.erase("TEXCOORD_0"), attributes.erase("TEXCOORD_1");
        meshes.push_back({{"name", prim == 0 ? "ground" : "box"},
                          {"primitives", json::array({{{"attributes", attributes}, {"indices", a0 + 4}, {"material", 0}}})}});
        nodes.push_back({{"name", prim == 0 ? "ground" : "box"}, {"mesh", prim}});
    }
    json sceneNodes = {0, 1};
    for (int k = 1; k < faults.boxInstances; ++k) {
        nodes.push_back({{"name", "box" + std::to_string(k)}, {"mesh", 1}, {"translation", {0, k, 0}}});
        sceneNodes.push_back(nodes.size() - 1);
    }
    while (bin.size() % 4) bin.push_back('\0');
    json doc = {{"asset", {{"version", "2.0"}}},
                {"scene", 0},
                {"scenes", json::array({{{"nodes", sceneNodes}}})},
                {"nodes", nodes},
                {"meshes", meshes},
                {"materials", json::array({{{"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 1}}, {"metallicFactor", 0}}}}})},
                {"accessors", accessors},
                {"bufferViews", views},
                {"buffers", json::array({{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}})}};
    std::ofstream(path) << doc.dump();
    return path;
}

}  // namespace shbake::fixtures
