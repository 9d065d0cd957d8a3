// glTF 2.0 input through tinygltf (compiled with KHR_draco_mesh_compression).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace shbake {

struct GltfOptions {
    // URIs that leave the input's folder (../, absolute paths, file://) are
    // refused unless this is set.
    bool allowExternalUris = false;
};

// Summary of a glTF file for `shbake info`: scenes, nodes, meshes and their
// primitives (mode, vertex and triangle counts, attributes), extensions used
// and required. Throws Error(path, cause) on any unreadable or invalid file.
nlohmann::json gltfSummary(const std::string& path, const GltfOptions& options);

}  // namespace shbake
