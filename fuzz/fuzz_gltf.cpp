// libFuzzer harness for the glTF reader (gltf.h, scene.h): a .gltf or .glb
// (by its magic number) through what `info` does (gltfSummary), what `prt`
// and `evaluate` do (GltfDocument, loadScene with its textures, albedoAt at
// every triangle), and the writer (writeGltfWithAttributes, which rewrites
// Draco primitives uncompressed). Draco streams are decoded by the loader,
// so the Draco seeds fuzz Draco's decoder through shbake's checks. Every
// failure must be a shbake::Error.
#include <cstring>

#include "fuzz_common.h"
#include "shbake/core/error.h"
#include "shbake/mesh/gltf.h"
#include "shbake/mesh/scene.h"
#include "shbake/mesh/tangent_frame.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    shbake::fuzz::quietOpenImageIO();
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const bool glb = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
    const std::string path = shbake::fuzz::writeInput(glb ? "mesh.glb" : "mesh.gltf", data, size);
    try {
        (void)shbake::gltfSummary(path, {});
        const shbake::GltfDocument doc(path, {});
        const shbake::Scene scene = shbake::loadScene(doc, {.loadTextures = true});
        for (const shbake::ScenePrimitive& p : scene.primitives)
            for (std::uint32_t t = 0; t < p.triangles.size() / 3; ++t) (void)shbake::albedoAt(scene, p, t, 0.25f, 0.25f);
        for (const shbake::ScenePrimitive& p : scene.primitives)  // KHR_materials_anisotropy's tangent frames
            if (p.anisotropyStrength > 0) (void)shbake::vertexTangents(p, shbake::tangentSourceOf(p, path, "primitive"));
        shbake::writeGltfWithAttributes(doc, {}, nlohmann::json::object(), (shbake::fuzz::folder() / "out.glb").string());
    } catch (const shbake::Error&) {
    }
    return 0;
}
