// The triangles of a glTF scene in the world frame, as `prt` and `evaluate`
// need them: every node of the default scene (or scene 0) with its world
// transform, one ScenePrimitive per (node, primitive) instance, so a mesh
// used by several nodes appears once per node (its transfer differs).
//
// Vertex i of a ScenePrimitive is vertex i of the glTF primitive (the same
// count and order as its accessors), so per-vertex results can be written
// back into the primitive. Strips and fans become triangle lists; triangles
// follow glTF's winding (counter-clockwise front faces in the node's frame).
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "shbake/mesh/gltf.h"
#include "shbake/core/math.h"

namespace shbake {

struct ScenePrimitive {
    int node = -1, mesh = -1, primitive = -1;  // indices in the glTF document
    std::string nodeName;
    std::vector<Float3> positions;             // world space
    std::vector<Float3> normals;               // world space, unit length
    std::vector<Float2> uv0;                   // TEXCOORD_0, empty if absent
    std::vector<std::uint32_t> triangles;      // 3 vertex indices each, degenerate ones removed
    bool normalsComputed = false;              // the file had none: angle-weighted from the triangles
    // The material, as glTF 2.0 gives it. The loader fills in glTF's default
    // material (baseColorFactor 1, metallicFactor 1, single-sided) for a
    // primitive without one; a primitive built in memory defaults to a white,
    // non-metallic, single-sided diffuse surface.
    int material = -1;
    std::array<float, 4> baseColorFactor{1, 1, 1, 1};  // linear
    float metallicFactor = 0;                  // metallicRoughnessTexture: read by glossy evaluate only (render_material.h)
    float roughnessFactor = 1;                 // glTF's default; the glossy BRDF (brdf.h) reads it
    // KHR_materials_ior and KHR_materials_specular (their defaults when
    // absent; their textures are read by glossy evaluate only): the glossy BRDF's Fresnel (brdf.h).
    float ior = 1.5f;                          // 0 or >= 1
    float specularFactor = 1;                  // 0..1
    std::array<float, 3> specularColorFactor{1, 1, 1};  // >= 0, linear
    // KHR_materials_anisotropy (0, 0 when absent; anisotropyTexture is not
    // read, a warning says so): the glossy BRDF's GGX lobes (brdf.h).
    float anisotropyStrength = 0;              // 0..1
    float anisotropyRotation = 0;              // radians, counter-clockwise from the tangent
    bool doubleSided = false;                  // back faces reflect too, with the flipped normal
    int baseColorTexture = -1;                 // glTF texture index, -1 none
    int baseColorTexCoord = 0;                 // TEXCOORD_n the base colour texture uses
    std::vector<Float2> baseColorUv;           // that TEXCOORD_n when n != 0 (else use uv0)
    // Every TEXCOORD_n of the file, uvSets[n] (empty where the file has no
    // TEXCOORD_n; size() is one past the highest n it has): per-texel bakes
    // (texel.h) rasterise one of them.
    std::vector<std::vector<Float2>> uvSets;
    // TANGENT in the world frame: xyz unit (the upper 3×3 of the node
    // transform applied), w the bitangent sign (B = w N × T, glTF 2.0
    // §3.7.2.1); empty if absent.
    std::vector<std::array<float, 4>> tangents;
    int normalTexture = -1;                    // glTF texture index of material.normalTexture, -1 none
    int normalTexCoord = 0;                    // the TEXCOORD_n it uses
    float normalScale = 1;                     // normalTexture.scale
    Mat4 world = identityMat4();               // node → world (math.h: row-major, column vectors)
};

// A decoded base colour texture: linear RGB (the sRGB transfer function of
// glTF's baseColorTexture undone), rows from the top of the image (glTF's
// UV origin), with its sampler's wrap modes (GL enums).
struct SceneTexture {
    int width = 0, height = 0;
    std::vector<float> rgb;  // width * height * 3
    int wrapS = 10497, wrapT = 10497;  // REPEAT
};

struct SceneOptions {
    // Decode the base colour textures the primitives use (OpenImageIO); a
    // texture that cannot be decoded is a warning and counts as white.
    bool loadTextures = false;
    // Warn where albedoAt() may not be what the file means: primitives with
    // glTF's default material (metallic: diffuse albedo 0), and
    // metallicRoughnessTextures (not read: metallicFactor alone is used).
    bool warnMaterials = false;
};

struct Scene {
    std::string path;
    std::vector<ScenePrimitive> primitives;
    std::int64_t degenerateTriangles = 0;  // skipped (zero area or repeated index)
    std::int64_t zeroNormals = 0;          // zero or non-finite NORMAL values replaced by computed ones
    int skippedPrimitives = 0;             // points and lines
    Float3 boundsMin{0, 0, 0}, boundsMax{0, 0, 0};
    std::vector<SceneTexture> textures;    // by glTF texture index, with SceneOptions::loadTextures
    // Normal textures, decoded without the sRGB curve (linear codes in
    // [0, 1]), by glTF texture index, with SceneOptions::loadTextures.
    std::vector<SceneTexture> normalTextures;
    std::vector<std::string> warnings;     // for the CLI to print, one line each
};

// Loads the default scene of a .gltf/.glb (Draco and KHR_mesh_quantization
// decoded, strips and fans turned into triangles). Throws Error(path, cause).
Scene loadScene(const std::string& path, const GltfOptions& options);
Scene loadScene(const GltfDocument& doc, const SceneOptions& options = {});

// glTF's diffuse colour factor: baseColorFactor's RGB × (1 - metallicFactor)
// (glTF 2.0 Appendix B: a metal has no diffuse part; its specular part is not
// a diffuse albedo). The bake and evaluate both shade with it.
std::array<float, 3> diffuseFactor(const ScenePrimitive& prim);

// The diffuse albedo ρ at barycentric (b1, b2) of triangle `triangle` of
// `prim` (the point (1-b1-b2) v0 + b1 v1 + b2 v2): diffuseFactor() times the
// base colour texture (bilinearly filtered, linear RGB). Alpha is ignored.
std::array<float, 3> albedoAt(const Scene& scene, const ScenePrimitive& prim, std::uint32_t triangle, float b1, float b2);

// The bilinearly filtered RGB of `tex` at glTF UV (u, v) (origin at the
// image's top left corner; texel centres at half-integers), its wrap modes
// applied; white for an empty or non-finite lookup.
std::array<double, 3> sampleTexture(const SceneTexture& tex, double u, double v);

// glTF texture `texture` of `gm` decoded as the scene's textures are (its
// image, its sampler's wrap modes): `srgb` undoes the sRGB transfer
// function, else the codes' linear values; `alpha`: the image's alpha
// channel (1 where it has none) in all three of rgb. False, with the cause
// in `why`, for an index out of range or an image that cannot be decoded.
bool decodeSceneTexture(const GltfModel& gm, int texture, bool srgb, bool alpha, SceneTexture& out, std::string& why);

// An upper bound of every channel albedoAt() can return on `prim`
// (its factors times its texture's largest texel value).
float maxAlbedo(const Scene& scene, const ScenePrimitive& prim);

}  // namespace shbake
