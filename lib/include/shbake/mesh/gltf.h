// glTF 2.0 input and output through tinygltf (compiled with
// KHR_draco_mesh_compression), EXT_meshopt_compression through
// libmeshoptimizer's decoders.
//
// Reading (gltf.cpp) checks every buffer, bufferView, accessor, index and
// Draco stream before anything uses them; writing (gltf_write.cpp) produces a
// copy of the input with vertex attributes added per scene instance.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace shbake {

constexpr std::uint64_t kDefaultMaxVertices = std::uint64_t(1) << 24;  // 16,777,216

struct GltfOptions {
    // URIs that leave the input's folder (../, absolute paths, file://) are
    // refused unless this is set.
    bool allowExternalUris = false;
    // Refuse files whose primitives, counted once per node that instances
    // them, hold more vertices than this (the memory of a bake grows with
    // it), and Draco streams claiming more, before decoding them.
    std::uint64_t maxVertices = kDefaultMaxVertices;
};

// Summary of a glTF file for `shbake info`: scenes, nodes, meshes and their
// primitives (mode, vertex and triangle counts, attributes), extensions used
// and required, and the bake settings shbake wrote into asset.extras.shbake
// ("shbake" member, null when absent). Throws Error(path, cause) on any
// unreadable or invalid file.
nlohmann::json gltfSummary(const std::string& path, const GltfOptions& options);

struct GltfModel;  // the loaded file (private to the library, tinygltf.h)

// A loaded and checked glTF file, read once and shared by the scene builder
// (scene.h) and the writer below.
class GltfDocument {
public:
    // Throws Error(path, cause).
    GltfDocument(const std::string& path, const GltfOptions& options);
    ~GltfDocument();
    GltfDocument(GltfDocument&&) noexcept;
    GltfDocument& operator=(GltfDocument&&) noexcept;
    const std::string& path() const;
    bool isGlb() const;
    // The file and every external buffer and image file it names (--depfile).
    const std::vector<std::string>& files() const;
    const GltfModel& model() const { return *model_; }

private:
    std::unique_ptr<GltfModel> model_;
};

// Where the file's transfer metadata (transfer_format.h) and its _PRT_
// attributes disagree, one cause a line, each naming the primitive
// ("meshes[m].primitives[p]: ..."), or the asset's metadata describing a
// bake that no primitive holds any more. Empty for a consistent bake and
// for a file without one. `info` and `report` warn with these, `evaluate`
// refuses the file.
std::vector<std::string> staleTransferMetadata(const GltfDocument& doc);

// A VEC4 vertex attribute: one value per vertex of the primitive.
// Application-specific names start with '_' (glTF 2.0 §3.7.2.1). FLOAT
// (5126) by default; with componentType SHORT (5122) or BYTE (5120) the
// values are the stored integers (written normalized, glTF 2.0 §3.11).
struct AddedAttribute {
    std::string name;
    std::vector<std::array<float, 4>> values;
    int componentType = 5126;
};

// A block of numbers that is not a vertex attribute (glossy transfer
// matrices): written as a bufferView of its own (no target, 4-byte aligned)
// and a SCALAR accessor of `count` elements of `componentType` (a glTF
// accessor component type), whose index is put in the primitive's
// extras.shbake[member]["accessor"].
struct AddedBuffer {
    std::string member;
    std::vector<unsigned char> bytes;
    int componentType = 5126;
    std::uint64_t count = 0;
};

// An image (PNG bytes) for the glTF: written as a bufferView, an image, a
// texture (one sampler for all added images: LINEAR filtering, CLAMP_TO_EDGE), whose
// texture index is put in the primitive's
// extras.shbake[member][array][element]["texture"].
struct AddedImage {
    std::string member, array;
    std::size_t element = 0;
    std::string mimeType = "image/png";
    std::vector<unsigned char> bytes;
};

// Attributes and extras for one instance of a primitive: mesh `mesh`,
// primitive `primitive`, as drawn by node `node` of the default scene.
// `extras` is merged into the primitive's extras object (its members replace
// members of the same name).
struct InstanceAttributes {
    int node = -1, mesh = -1, primitive = -1;
    std::vector<AddedAttribute> attributes;
    nlohmann::json extras = nlohmann::json::object();
    std::vector<AddedBuffer> buffers;
    std::vector<AddedImage> images;
};

// What an output gains at its root (gltf_lights.h builds it): PNG images
// appended to images[] (each a bufferView), extensions merged into the root's
// `extensions` (built by `extensions` once the first added image's index is
// known), nodes appended to nodes[] and to the default scene's root nodes,
// members merged into the default scene's `extensions`, and names added to
// extensionsUsed. An extension the input already has at its root is refused
// (Error), not merged.
struct GltfRootAdditions {
    std::vector<std::vector<unsigned char>> pngImages;
    std::function<nlohmann::json(int firstImage)> extensions;
    std::vector<nlohmann::json> nodes;
    nlohmann::json sceneExtensions = nlohmann::json::object();
    std::vector<std::string> extensionsUsed;
};

// How writeGltfWithAttributes compresses its output's bufferViews.
enum class GltfCompression {
    None,
    // EXT_meshopt_compression (required), libmeshoptimizer's encoders, filter
    // NONE: mode ATTRIBUTES for every bufferView that only vertex attributes
    // read and that has a byteStride (or holds one accessor), mode INDICES
    // for every one that only UNSIGNED_SHORT or UNSIGNED_INT indices read;
    // their data in buffers[0], the decoded bytes' place in buffers[1], a
    // fallback buffer without data. Other bufferViews stay as they are.
    Meshopt,
    // KHR_draco_mesh_compression (required), libdraco's edgebreaker encoder
    // (sequential where edgebreaker would change the vertex count): every
    // triangle-list primitive without morph targets whose accessors no
    // other primitive, animation or skin reads. POSITION quantized to 14
    // bits, NORMAL 10, TEXCOORD_n 12, COLOR_n 8 (Draco's own quantization,
    // as glTF-Transform's draco defaults); every other attribute (TANGENT,
    // JOINTS/WEIGHTS, application-specific ones like _PRT_n) is a Draco
    // GENERIC attribute, stored losslessly. Their accessors lose their
    // bufferViews; bufferViews nothing reads any more are dropped.
    Draco,
};

// Writes a copy of `doc` to `path`, a .glb or a .gltf by its extension
// (anything else is an Error), atomically (output.h):
//  - everything in the file is kept (scenes, materials, textures, samplers,
//    animations, skins, cameras, extras and extensions), except that
//    KHR_draco_mesh_compression primitives are written uncompressed, with the
//    extension removed from them and from extensionsUsed/Required, and their
//    compressed bufferViews dropped; EXT_meshopt_compression bufferViews
//    are written decoded, the extension removed from them and the lists;
//  - all buffers become one: the GLB's BIN chunk, or a base64 data URI in a
//    .gltf; external images are embedded (a bufferView in a .glb, a data URI
//    in a .gltf), so the output stands alone wherever it is written;
//  - a mesh drawn by several nodes gets one copy per node after the first
//    (node.mesh is repointed), so per-instance attributes can differ; the
//    copies share every accessor but the added ones;
//  - each added attribute is an accessor of its own bufferView, 4-byte
//    aligned: 16-byte FLOAT elements, or normalized SHORT (8) or BYTE (4);
//  - `assetExtras` is merged into asset.extras; `root` is added (GltfRootAdditions);
//  - with `compression`, bufferViews are compressed (GltfCompression).
// Throws Error(path, cause); nothing is left at `path` on failure.
void writeGltfWithAttributes(const GltfDocument& doc, const std::vector<InstanceAttributes>& added,
                             const nlohmann::json& assetExtras, const std::string& path,
                             GltfCompression compression = GltfCompression::None, const GltfRootAdditions& root = {});

}  // namespace shbake
