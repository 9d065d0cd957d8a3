// EXT_meshopt_compression input (gltf.cpp): a GLB compressed with
// libmeshoptimizer's encoders (tests/meshopt_fixture.h) decodes to the
// numbers that were encoded, in every mode and the octahedral filter; the
// writer puts them out uncompressed (or, with GltfCompression::Meshopt,
// compressed again, losslessly); every member of the extension is
// checked, and each hostile edit is one Error naming the file and the
// extension's member. A required extension shbake cannot read is refused by
// name.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>

#include <gtest/gtest.h>

#include "meshopt_fixture.h"
#include "shbake/core/error.h"
#include "shbake/mesh/gltf.h"
#include "shbake/mesh/scene.h"
#include "test_util.h"

using namespace shbake;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string tempDir() {
    const fs::path dir = fs::path(SHBAKE_TEST_TMP) / "meshopt";
    fs::create_directories(dir);
    return dir.string();
}

std::string save(const std::string& name, const fixtures::MeshoptGlb& m) {
    const std::string path = tempDir() + "/" + name;
    const std::string bytes = fixtures::glbBytes(m.doc, m.bin);
    std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
    return path;
}

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The message of the Error that loading `path` throws ("" if none).
std::string loadError(const std::string& path) {
    try {
        loadScene(path, GltfOptions{});
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

TEST(Meshopt, DecodesTrianglesIndicesAndTheOctahedralFilter) {
    const fixtures::MeshoptGlb m = fixtures::meshoptSphere();
    const Scene scene = loadScene(save("sphere.glb", m), GltfOptions{});
    ASSERT_EQ(scene.primitives.size(), 2u);
    // meshopt_encodeIndexBuffer keeps the order of triangles and their
    // winding but may rotate a triangle's vertices: compare each triangle
    // from its smallest index (mode TRIANGLES); mode INDICES keeps them all.
    auto rotated = [](std::vector<std::uint32_t> t) {
        for (std::size_t i = 0; i < t.size(); i += 3)
            while (t[i] > t[i + 1] || t[i] > t[i + 2]) std::rotate(t.begin() + std::ptrdiff_t(i), t.begin() + std::ptrdiff_t(i) + 1, t.begin() + std::ptrdiff_t(i) + 3);
        return t;
    };
    const std::vector<std::uint32_t> encoded(m.triangles.begin(), m.triangles.end());
    EXPECT_EQ(rotated(scene.primitives[0].triangles), rotated(encoded));
    EXPECT_EQ(scene.primitives[1].triangles, encoded);
    for (const ScenePrimitive& p : scene.primitives) {
        ASSERT_EQ(p.positions.size() * 3, m.positions.size());
        for (std::size_t v = 0; v < p.positions.size(); ++v)
            for (int c = 0; c < 3; ++c) {
                EXPECT_EQ(p.positions[v][c], m.positions[3 * v + c]) << "vertex " << v;  // the vertex codec is lossless
                // 8-bit octahedral normals: each of the two octahedral
                // coordinates is off by at most 1/254 of its range of 2,
                // which moves a unit normal by less than 0.02.
                EXPECT_NEAR(p.normals[v][c], m.normals[3 * v + c], 0.02) << "vertex " << v;
            }
    }
}

// The writer (prt's output) holds the decoded streams, uncompressed, with
// the extension gone; read here from its JSON and BIN chunk directly.
TEST(Meshopt, TheWriterWritesTheDecodedDataWithoutTheExtension) {
    const fixtures::MeshoptGlb m = fixtures::meshoptSphere();
    const GltfDocument doc(save("sphere-write.glb", m), GltfOptions{});
    const std::string out = tempDir() + "/sphere-written.glb";
    writeGltfWithAttributes(doc, {}, json::object(), out);
    const std::string glb = slurp(out);
    std::uint32_t jsonLength = 0;
    std::memcpy(&jsonLength, glb.data() + 12, 4);
    const json j = json::parse(glb.substr(20, jsonLength));
    const std::string bin = glb.substr(20 + jsonLength + 8);
    EXPECT_EQ(j["extensionsRequired"], json({"KHR_mesh_quantization"}));
    EXPECT_EQ(j["buffers"].size(), 1u);
    for (const json& v : j["bufferViews"]) EXPECT_FALSE(v.contains("extensions")) << v;
    const json& a = j["accessors"][j["meshes"][0]["primitives"][0]["attributes"]["_CUSTOM"].get<int>()];
    const json& view = j["bufferViews"][a["bufferView"].get<int>()];
    const std::size_t stride = view.value("byteStride", 16), at = view.value("byteOffset", std::size_t(0));
    ASSERT_EQ(a["count"].get<std::size_t>() * 4, m.custom.size());
    for (std::size_t v = 0; v < m.custom.size() / 4; ++v) {
        float f[4];
        std::memcpy(f, bin.data() + at + v * stride, 16);
        for (int c = 0; c < 4; ++c) EXPECT_EQ(f[c], m.custom[4 * v + c]) << "vertex " << v;
    }
}

// --compress meshopt: the writer compresses again; what it writes reads
// back to exactly the bytes of the uncompressed output (the codecs are
// lossless), every vertex and index bufferView compressed into buffers[0],
// decoded into the fallback buffers[1].
TEST(Meshopt, TheWriterCompressesLosslessly) {
    const fixtures::MeshoptGlb m = fixtures::meshoptSphere();
    const GltfDocument doc(save("sphere-recompress.glb", m), GltfOptions{});
    const std::string plain = tempDir() + "/sphere-plain.glb", packed = tempDir() + "/sphere-packed.glb";
    writeGltfWithAttributes(doc, {}, json::object(), plain);
    writeGltfWithAttributes(doc, {}, json::object(), packed, GltfCompression::Meshopt);
    const std::string glb = slurp(packed);
    std::uint32_t jsonLength = 0;
    std::memcpy(&jsonLength, glb.data() + 12, 4);
    const json j = json::parse(glb.substr(20, jsonLength));
    EXPECT_NE(std::find(j["extensionsRequired"].begin(), j["extensionsRequired"].end(), "EXT_meshopt_compression"),
              j["extensionsRequired"].end());
    ASSERT_EQ(j["buffers"].size(), 2u);
    EXPECT_EQ(j["buffers"][1]["extensions"]["EXT_meshopt_compression"]["fallback"], true);
    int compressed = 0;
    for (const json& v : j["bufferViews"]) compressed += v.contains("extensions");
    EXPECT_EQ(compressed, int(j["bufferViews"].size())) << j["bufferViews"];  // positions, normals, _CUSTOM, two index views
    // Read back and written uncompressed, it is the uncompressed output,
    // byte for byte.
    const std::string again = tempDir() + "/sphere-again.glb";
    writeGltfWithAttributes(GltfDocument(packed, GltfOptions{}), {}, json::object(), again);
    EXPECT_EQ(slurp(again), slurp(plain));
    EXPECT_LT(glb.size(), slurp(plain).size());
    std::printf("meshopt: %zu bytes, uncompressed %zu\n", glb.size(), slurp(plain).size());
}

struct BadCase {
    const char* what;
    std::function<void(fixtures::MeshoptGlb&)> edit;
    std::vector<std::string> words;  // the message has each
};

json& ext(fixtures::MeshoptGlb& m, int view) { return m.doc["bufferViews"][view]["extensions"]["EXT_meshopt_compression"]; }

TEST(Meshopt, EveryMemberIsChecked) {
    const std::vector<BadCase> cases = {
        {"unknown mode", [](fixtures::MeshoptGlb& m) { ext(m, 0)["mode"] = "LINES"; }, {"bufferViews[0]", "EXT_meshopt_compression", "mode", "LINES"}},
        {"no mode", [](fixtures::MeshoptGlb& m) { ext(m, 0).erase("mode"); }, {"bufferViews[0]", "mode is missing"}},
        {"stride 6", [](fixtures::MeshoptGlb& m) { ext(m, 0)["byteStride"] = 6; }, {"byteStride 6", "ATTRIBUTES"}},
        {"stride 260", [](fixtures::MeshoptGlb& m) { ext(m, 0)["byteStride"] = 260; }, {"byteStride 260"}},
        {"index stride 1", [](fixtures::MeshoptGlb& m) { ext(m, 3)["byteStride"] = 1; }, {"bufferViews[3]", "byteStride 1", "TRIANGLES"}},
        {"triangles count", [](fixtures::MeshoptGlb& m) { ext(m, 3)["count"] = ext(m, 3)["count"].get<int>() - 1; }, {"multiple of 3"}},
        {"count mismatch", [](fixtures::MeshoptGlb& m) { ext(m, 2)["count"] = ext(m, 2)["count"].get<int>() - 1; }, {"count", "byteLength"}},
        {"unknown filter", [](fixtures::MeshoptGlb& m) { ext(m, 1)["filter"] = "COLOR"; }, {"filter", "COLOR"}},
        {"filter on indices", [](fixtures::MeshoptGlb& m) { ext(m, 3)["filter"] = "OCTAHEDRAL"; }, {"filter OCTAHEDRAL", "ATTRIBUTES"}},
        {"octahedral stride 12", [](fixtures::MeshoptGlb& m) { ext(m, 0)["filter"] = "OCTAHEDRAL"; }, {"byteStride 12", "OCTAHEDRAL"}},
        {"quaternion stride 4", [](fixtures::MeshoptGlb& m) { ext(m, 1)["filter"] = "QUATERNION"; }, {"byteStride 4", "QUATERNION"}},
        {"source past its buffer", [](fixtures::MeshoptGlb& m) { ext(m, 2)["byteOffset"] = m.bin.size(); }, {"runs past buffers[0]"}},
        {"source is the fallback", [](fixtures::MeshoptGlb& m) { ext(m, 2)["buffer"] = 1; }, {"fallback buffer without data"}},
        {"source buffer missing", [](fixtures::MeshoptGlb& m) { ext(m, 2)["buffer"] = 7; }, {"buffer", "not a valid index"}},
        {"zero vertices",
         [](fixtures::MeshoptGlb& m) {
             ext(m, 0)["count"] = 0;
             m.doc["bufferViews"][0]["byteLength"] = 0;
         },
         {"bufferViews[0].byteLength is 0"}},
        {"not an object", [](fixtures::MeshoptGlb& m) { ext(m, 2) = 3; }, {"EXT_meshopt_compression is not an object"}},
        {"view past the fallback", [](fixtures::MeshoptGlb& m) { m.doc["buffers"][1]["byteLength"] = 64; }, {"runs past buffer 1"}},
        {"fallback claims more", [](fixtures::MeshoptGlb& m) { m.doc["buffers"][1]["byteLength"] = std::uint64_t(1) << 40; },
         {"fallback buffer", "more than its compressed bufferViews decode to"}},
        {"plain view in the fallback",
         [](fixtures::MeshoptGlb& m) { m.doc["bufferViews"][2].erase("extensions"); },
         {"bufferViews[2] is not compressed", "fallback buffer without data"}},
        {"more than 64:1",
         [](fixtures::MeshoptGlb& m) {
             ext(m, 2)["byteLength"] = 16;
             ext(m, 2)["count"] = 1000;
             m.doc["bufferViews"][2]["byteLength"] = 16000;
         },
         {"64:1"}},
        {"vertex header byte", [](fixtures::MeshoptGlb& m) { m.bin[ext(m, 0)["byteOffset"].get<std::size_t>()] = char(0xa1); },
         {"bufferViews[0]", "corrupt EXT_meshopt_compression data", "header byte 161"}},
        {"truncated index stream", [](fixtures::MeshoptGlb& m) { ext(m, 3)["byteLength"] = 8; }, {"bufferViews[3]", "corrupt"}},
        {"more vertices than --max-vertices",
         [](fixtures::MeshoptGlb& m) {
             ext(m, 0)["count"] = std::uint64_t(1) << 25;
             m.doc["bufferViews"][0]["byteLength"] = (std::uint64_t(1) << 25) * 12;
         },
         {"more than --max-vertices"}},
        {"required extension shbake cannot read",
         [](fixtures::MeshoptGlb& m) { m.doc["extensionsRequired"].push_back("KHR_texture_basisu"); },
         {"requires the extension KHR_texture_basisu", "cannot read", "EXT_meshopt_compression"}},
        {"KHR_meshopt_compression", [](fixtures::MeshoptGlb& m) { m.doc["extensionsRequired"][0] = "KHR_meshopt_compression"; },
         {"requires the extension KHR_meshopt_compression"}},
    };
    for (const BadCase& c : cases) {
        fixtures::MeshoptGlb m = fixtures::meshoptSphere();
        c.edit(m);
        const std::string path = save("bad.glb", m);
        const std::string message = loadError(path);
        ASSERT_FALSE(message.empty()) << c.what << ": loaded";
        EXPECT_EQ(message.find('\n'), std::string::npos) << c.what << ": " << message;
        EXPECT_NE(message.find(path), std::string::npos) << c.what << ": " << message;
        for (const std::string& w : c.words) EXPECT_NE(message.find(w), std::string::npos) << c.what << ": " << message;
    }
}

// The negative control of the decoding test: one flipped byte inside the
// position stream changes what is decoded (or is refused), so the exact
// comparison above would see a decoder that ignored the data.
TEST(Meshopt, AFlippedPayloadByteChangesTheDecodedPositions) {
    fixtures::MeshoptGlb m = fixtures::meshoptSphere();
    const std::size_t at = ext(m, 0)["byteOffset"].get<std::size_t>() + ext(m, 0)["byteLength"].get<std::size_t>() / 2;
    m.bin[at] = char(m.bin[at] ^ 0x5a);
    const std::string path = save("flipped.glb", m);
    if (!loadError(path).empty()) return;  // refused: as good
    const Scene scene = loadScene(path, GltfOptions{});
    bool differs = false;
    for (std::size_t v = 0; v < scene.primitives[0].positions.size(); ++v)
        for (int c = 0; c < 3; ++c) differs |= scene.primitives[0].positions[v][c] != m.positions[3 * v + c];
    EXPECT_TRUE(differs);
}

}  // namespace
