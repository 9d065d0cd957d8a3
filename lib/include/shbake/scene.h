// The triangles of a glTF scene in the world frame, as `prt` and `evaluate`
// need them: every node of the default scene (or scene 0) with its world
// transform, one ScenePrimitive per (node, primitive) instance, so a mesh
// used by several nodes appears once per node (its transfer differs).
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "shbake/gltf.h"

namespace shbake {

using Float3 = std::array<float, 3>;
using Float2 = std::array<float, 2>;

struct ScenePrimitive {
    int node = -1, mesh = -1, primitive = -1;  // indices in the glTF document
    std::string nodeName;
    std::vector<Float3> positions;             // world space
    std::vector<Float3> normals;               // world space, unit length
    std::vector<Float2> uv0;                   // TEXCOORD_0, empty if absent
    std::vector<std::uint32_t> triangles;      // 3 vertex indices each, degenerate ones removed
    bool normalsComputed = false;              // the file had none: angle-weighted from the triangles
    int material = -1;
    std::array<float, 4> baseColorFactor{1, 1, 1, 1};  // linear
    int baseColorTexture = -1;                 // glTF texture index, -1 none
};

struct Scene {
    std::string path;
    std::vector<ScenePrimitive> primitives;
    std::int64_t degenerateTriangles = 0;  // skipped (zero area or repeated index)
    int skippedPrimitives = 0;             // points and lines
    Float3 boundsMin{0, 0, 0}, boundsMax{0, 0, 0};
};

// Loads the default scene of a .gltf/.glb (Draco and KHR_mesh_quantization
// decoded, strips and fans turned into triangles). Throws Error(path, cause).
Scene loadScene(const std::string& path, const GltfOptions& options);

}  // namespace shbake
