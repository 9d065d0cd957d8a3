// glTF loading and `info` summaries: real Draco input, generated meshes in
// every buffer layout, and hostile files that must each be one shbake::Error
// naming the file. Test files are generated in tempDir rather than committed.
#include "shbake/mesh/gltf.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <gtest/gtest.h>

#include "shbake/core/error.h"
#include "test_util.h"
#include "fixtures.h"

using namespace shbake;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

using Bytes = std::vector<unsigned char>;

const std::string kSuzanne = SHBAKE_SAMPLES "/suzanne-draco.glb";

Bytes readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeBytes(const std::string& path, const void* data, size_t size) {
    std::ofstream(path, std::ios::binary).write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
}

void writeText(const std::string& path, const std::string& text) { writeBytes(path, text.data(), text.size()); }

using shbake::fixtures::base64;

// A glTF document and the bytes of its one buffer.
struct Doc {
    json gltf;
    Bytes bin;
};

// One primitive of `vertices` VEC3 FLOAT positions, with UNSIGNED_SHORT
// indices unless `indices` is empty, in one buffer (positions, then indices).
Doc mesh(int vertices, const std::vector<uint16_t>& indices, int mode = 4) {
    Doc d;
    for (int i = 0; i < vertices; ++i) {
        const float p[3] = {float(i), float(i % 2), 0.0f};
        d.bin.insert(d.bin.end(), reinterpret_cast<const unsigned char*>(p), reinterpret_cast<const unsigned char*>(p + 3));
    }
    const size_t positionBytes = d.bin.size();
    d.bin.insert(d.bin.end(), reinterpret_cast<const unsigned char*>(indices.data()),
                 reinterpret_cast<const unsigned char*>(indices.data() + indices.size()));
    d.bin.resize((d.bin.size() + 3) / 4 * 4);
    json prim = {{"attributes", {{"POSITION", 0}}}, {"mode", mode}};
    d.gltf = {{"asset", {{"version", "2.0"}, {"generator", "shbake gltf_test"}}},
              {"buffers", {{{"byteLength", d.bin.size()}}}},
              {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", positionBytes}}}},
              {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", vertices}, {"type", "VEC3"}}}},
              {"meshes", {{{"name", "m"}, {"primitives", {prim}}}}},
              {"nodes", {{{"mesh", 0}}}},
              {"scenes", {{{"nodes", {0}}}}},
              {"scene", 0}};
    if (!indices.empty()) {
        d.gltf["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", positionBytes}, {"byteLength", 2 * indices.size()}});
        d.gltf["accessors"].push_back(
            {{"bufferView", 1}, {"componentType", 5123}, {"count", indices.size()}, {"type", "SCALAR"}});
        d.gltf["meshes"][0]["primitives"][0]["indices"] = 1;
    }
    return d;
}

Doc quad() { return mesh(4, {0, 1, 2, 0, 2, 3}); }

// Writes `d`'s JSON as dir/name.gltf with its buffer's uri set to `uri`.
// Returns the .gltf path.
std::string writeJson(const std::string& dir, const std::string& name, Doc d, const std::string& uri) {
    d.gltf["buffers"][0]["uri"] = uri;
    const std::string path = dir + "/" + name + ".gltf";
    writeText(path, d.gltf.dump());
    return path;
}

// Writes `d` as dir/name.gltf and its buffer as dir/file.
std::string writeGltf(const std::string& dir, const std::string& name, const Doc& d, const std::string& file) {
    writeBytes(dir + "/" + file, d.bin.data(), d.bin.size());
    return writeJson(dir, name, d, file);
}

std::string writeEmbedded(const std::string& dir, const std::string& name, Doc d) {
    d.gltf["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(d.bin);
    const std::string path = dir + "/" + name + ".gltf";
    writeText(path, d.gltf.dump());
    return path;
}

void writeGlb(const std::string& path, const json& gltf, const Bytes& bin) {
    std::string text = gltf.dump();
    text.resize((text.size() + 3) / 4 * 4, ' ');
    Bytes padded = bin;
    padded.resize((padded.size() + 3) / 4 * 4, 0);
    const uint32_t header[5] = {0x46546C67, 2, uint32_t(12 + 8 + text.size() + 8 + padded.size()), uint32_t(text.size()),
                                0x4E4F534A};
    const uint32_t binHeader[2] = {uint32_t(padded.size()), 0x004E4942};
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(header), sizeof header).write(text.data(), std::streamsize(text.size()));
    out.write(reinterpret_cast<const char*>(binHeader), sizeof binHeader);
    out.write(reinterpret_cast<const char*>(padded.data()), std::streamsize(padded.size()));
}

// The JSON and BIN chunks of a well-formed GLB (JSON chunk first).
Doc readGlb(const std::string& path) {
    const Bytes file = readBytes(path);
    uint32_t jsonLength, binLength;
    std::memcpy(&jsonLength, &file[12], 4);
    std::memcpy(&binLength, &file[20 + jsonLength], 4);
    const auto bin = file.begin() + 28 + jsonLength;
    return {json::parse(file.begin() + 20, file.begin() + 20 + jsonLength), Bytes(bin, bin + binLength)};
}

const json& primitive(const json& summary) { return summary["meshes"][0]["primitives"][0]; }

// gltfSummary(path) must throw one shbake::Error: one line, naming `path`,
// with `cause` in its message.
void expectError(const std::string& path, const std::string& cause, const GltfOptions& options = {}) {
    SCOPED_TRACE(path);
    try {
        gltfSummary(path, options);
        ADD_FAILURE() << "no error; expected: " << cause;
    } catch (const Error& e) {
        const std::string what = e.what();
        EXPECT_EQ(e.file(), path);
        EXPECT_EQ(what.rfind(path + ": ", 0), 0u) << what;
        EXPECT_NE(what.find(cause), std::string::npos) << what;
        EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
}

}  // namespace

// Counts from samples/README.md (7503 vertices, 14842 triangles).
TEST(Gltf, SuzanneDracoSummary) {
    const json s = gltfSummary(kSuzanne, {});
    EXPECT_EQ(s["path"], kSuzanne);
    EXPECT_EQ(s["format"], "glb");
    EXPECT_EQ(s["version"], "2.0");
    EXPECT_EQ(s["generator"], "glTF-Transform v3.4.0");
    EXPECT_EQ(s["extensionsUsed"], json({"KHR_draco_mesh_compression"}));
    EXPECT_EQ(s["extensionsRequired"], json({"KHR_draco_mesh_compression"}));
    EXPECT_EQ(s["scenes"], 1);
    EXPECT_EQ(s["defaultScene"], 0);
    EXPECT_EQ(s["nodes"], 1);
    EXPECT_EQ(s["materials"], 1);
    EXPECT_EQ(s["images"], 0);
    ASSERT_EQ(s["meshes"].size(), 1u);
    const json& p = primitive(s);
    EXPECT_EQ(p["mode"], "triangles");
    EXPECT_EQ(p["vertices"], 7503);
    EXPECT_EQ(p["triangles"], 14842);
    EXPECT_EQ(p["indexed"], true);
    EXPECT_EQ(p["draco"], true);
    EXPECT_EQ(p["material"], 0);
    EXPECT_EQ(p["attributes"], json({{"POSITION", "VEC3 FLOAT"}, {"NORMAL", "VEC3 FLOAT"}}));
    EXPECT_EQ(s["totals"], json({{"vertices", 7503}, {"triangles", 14842}, {"primitives", 1}}));
}

TEST(Gltf, ExternalDataUriAndGlbBuffersGiveTheSameSummary) {
    const std::string dir = test::tempDir("gltf-layouts");
    const Doc d = quad();
    writeBytes(dir + "/quad data.bin", d.bin.data(), d.bin.size());  // the URI is percent-encoded
    const json external = gltfSummary(writeJson(dir, "external", d, "quad%20data.bin"), {});
    const json embedded = gltfSummary(writeEmbedded(dir, "embedded", d), {});
    writeGlb(dir + "/binary.glb", d.gltf, d.bin);
    const json binary = gltfSummary(dir + "/binary.glb", {});
    EXPECT_EQ(external["format"], "gltf");
    EXPECT_EQ(binary["format"], "glb");
    EXPECT_EQ(primitive(external)["vertices"], 4);
    EXPECT_EQ(primitive(external)["triangles"], 2);
    EXPECT_EQ(primitive(external)["indexed"], true);
    EXPECT_EQ(primitive(external)["draco"], false);
    EXPECT_EQ(primitive(external)["material"], nullptr);
    for (const json* s : {&embedded, &binary}) {
        EXPECT_EQ((*s)["meshes"], external["meshes"]);
        EXPECT_EQ((*s)["totals"], external["totals"]);
    }
}

TEST(Gltf, GlbIsDetectedByMagicNotExtension) {
    const std::string dir = test::tempDir("gltf-magic");
    const Doc d = quad();
    writeGlb(dir + "/binary.gltf", d.gltf, d.bin);
    EXPECT_EQ(gltfSummary(dir + "/binary.gltf", {})["format"], "glb");

    Bytes file = readBytes(dir + "/binary.gltf");
    file[3] = 'X';
    writeBytes(dir + "/bad-magic.glb", file.data(), file.size());
    expectError(dir + "/bad-magic.glb", "does not start with \"glTF\"");
}

// Strips and fans have count - 2 triangles; points and lines have none.
TEST(Gltf, StripFanPointAndLineCounts) {
    const std::string dir = test::tempDir("gltf-modes");
    const json strip = primitive(gltfSummary(writeEmbedded(dir, "strip", mesh(5, {0, 1, 2, 3, 4}, 5)), {}));
    EXPECT_EQ(strip["mode"], "triangle_strip");
    EXPECT_EQ(strip["triangles"], 3);
    const json fan = primitive(gltfSummary(writeEmbedded(dir, "fan", mesh(6, {}, 6)), {}));
    EXPECT_EQ(fan["mode"], "triangle_fan");
    EXPECT_EQ(fan["triangles"], 4);
    EXPECT_EQ(fan["indexed"], false);
    const json points = primitive(gltfSummary(writeEmbedded(dir, "points", mesh(3, {}, 0)), {}));
    EXPECT_EQ(points["mode"], "points");
    EXPECT_EQ(points["triangles"], 0);
    const json lines = primitive(gltfSummary(writeEmbedded(dir, "lines", mesh(4, {0, 1, 2, 3}, 1)), {}));
    EXPECT_EQ(lines["mode"], "lines");
    EXPECT_EQ(lines["triangles"], 0);
}

TEST(Gltf, NonIndexedTriangles) {
    const std::string dir = test::tempDir("gltf-nonindexed");
    const json s = gltfSummary(writeGltf(dir, "soup", mesh(6, {}), "soup.bin"), {});
    EXPECT_EQ(primitive(s)["indexed"], false);
    EXPECT_EQ(primitive(s)["vertices"], 6);
    EXPECT_EQ(primitive(s)["triangles"], 2);
    EXPECT_EQ(s["totals"]["triangles"], 2);
}

// SPEC §4: URIs that leave the input's folder are refused unless allowed,
// before anything is read; URIs that stay inside after normalisation are fine.
TEST(Gltf, UrisLeavingTheFolderAreRefusedUnlessAllowed) {
    const std::string root = fs::absolute(test::tempDir("gltf-uris")).string();
    const std::string dir = root + "/in";
    fs::create_directories(dir + "/sub");
    const std::string outside = root + "/outside.bin";
    const Doc d = quad();
    writeBytes(outside, d.bin.data(), d.bin.size());
    const GltfOptions allow{.allowExternalUris = true};
    for (const std::string& uri : std::vector<std::string>{"../outside.bin", "%2E%2E/outside.bin",
                                                            "sub/../../outside.bin", outside, "file://" + outside}) {
        SCOPED_TRACE(uri);
        const std::string path = writeJson(dir, "escape", d, uri);
        expectError(path, "leaves the input's folder");
        EXPECT_EQ(gltfSummary(path, allow)["totals"]["triangles"], 2);
    }
    writeBytes(dir + "/inside.bin", d.bin.data(), d.bin.size());
    EXPECT_EQ(gltfSummary(writeJson(dir, "inside", d, "sub/../inside.bin"), {})["totals"]["triangles"], 2);
    expectError(writeJson(dir, "http", d, "http://example.com/quad.bin"), "unsupported URI");

    // Image URIs obey the same policy, though images are not read here.
    Doc images = quad();
    images.gltf["images"] = {{{"uri", "../texture.png"}}};
    expectError(writeEmbedded(dir, "image", images), "images[0]: URI \"../texture.png\" leaves the input's folder");
    images.gltf["images"] = {{{"uri", "texture.png"}}, {{"uri", "data:image/png;base64,iVBORw0KGgo="}}};
    EXPECT_EQ(gltfSummary(writeEmbedded(dir, "image", images), {})["images"], 2);
}

TEST(Gltf, MissingBufferFileIsNamed) {
    const std::string dir = test::tempDir("gltf-missing");
    const std::string path = writeJson(dir, "missing", quad(), "gone.bin");
    expectError(path, "missing buffer file " + dir + "/gone.bin");
}

TEST(Gltf, InvalidJson) {
    const std::string dir = test::tempDir("gltf-json");
    writeText(dir + "/cut.gltf", R"({"asset": {"version": "2.0"}, "buffers": [)");
    expectError(dir + "/cut.gltf", "invalid JSON: parse error");
    writeText(dir + "/array.gltf", "[1, 2, 3]");
    expectError(dir + "/array.gltf", "the JSON is not an object");
    writeText(dir + "/empty.gltf", "");
    expectError(dir + "/empty.gltf", "empty file");
}

// Cuts inside the header, the JSON chunk and the BIN chunk.
TEST(Gltf, TruncatedGlb) {
    const std::string dir = test::tempDir("gltf-truncated");
    const Bytes file = readBytes(kSuzanne);
    ASSERT_GT(file.size(), 1000u);
    for (size_t size : {size_t(4), size_t(11), size_t(12), size_t(19), size_t(20), size_t(500), file.size() / 2,
                        file.size() - 1}) {
        const std::string path = dir + "/cut-" + std::to_string(size) + ".glb";
        writeBytes(path, file.data(), size);
        expectError(path, "truncated GLB");
    }
    // A consistent header whose BIN chunk claims more than the file holds.
    Bytes cut(file.begin(), file.end() - 8);
    const uint32_t length = uint32_t(cut.size());
    std::memcpy(&cut[8], &length, 4);
    writeBytes(dir + "/short-bin.glb", cut.data(), cut.size());
    expectError(dir + "/short-bin.glb", "truncated GLB: the BIN chunk");
}

TEST(Gltf, AccessorOrBufferViewPastItsStorage) {
    const std::string dir = test::tempDir("gltf-bounds");
    Doc d = quad();
    d.gltf["accessors"][0]["count"] = 5;  // 60 bytes from a 48-byte bufferView
    expectError(writeEmbedded(dir, "count", d), "accessors[0] (5 elements from byte 0) runs past bufferView 0");
    d = quad();
    d.gltf["accessors"][0]["byteOffset"] = 4;
    expectError(writeEmbedded(dir, "offset", d), "accessors[0] (4 elements from byte 4) runs past bufferView 0");
    d = quad();
    d.gltf["bufferViews"][1]["byteLength"] = 100;
    expectError(writeEmbedded(dir, "view", d), "bufferViews[1] (byteOffset 48, byteLength 100) runs past buffer 0");
    d = quad();
    d.gltf["accessors"][1]["bufferView"] = 7;
    expectError(writeEmbedded(dir, "missing-view", d), "accessor[1] invalid bufferView");  // tinygltf's words
    d = quad();
    d.gltf["buffers"][0]["byteLength"] = 100;
    expectError(writeEmbedded(dir, "buffer", d), "buffers[0]: the data URI is not base64 data of byteLength (100) bytes");
    d = quad();
    d.gltf["buffers"][0]["byteLength"] = 100;
    expectError(writeGltf(dir, "file", d, "file.bin"), "file.bin has 60 bytes, byteLength says 100");
}

TEST(Gltf, OutOfRangeIndex) {
    const std::string dir = test::tempDir("gltf-index");
    expectError(writeEmbedded(dir, "index", mesh(4, {0, 1, 2, 0, 2, 4})),
                "meshes[0].primitives[0]: index 4 (element 5 of accessors[1]) is out of range for 4 vertices");
    Doc d = quad();
    d.gltf["meshes"][0]["primitives"][0]["indices"] = 9;
    expectError(writeEmbedded(dir, "accessor", d), "indices accessor out of bounds");  // tinygltf's words
}

// The Draco stream is the first bufferView of Suzanne's BIN chunk.
TEST(Gltf, CorruptDracoStreamIsAnError) {
    const std::string dir = test::tempDir("gltf-draco");
    const Doc suzanne = readGlb(kSuzanne);
    Doc d = suzanne;
    std::memcpy(d.bin.data(), "NOTDRACO", 8);
    writeGlb(dir + "/magic.glb", d.gltf, d.bin);
    expectError(dir + "/magic.glb", "meshes[0].primitives[0]: corrupt Draco data");

    d = suzanne;
    d.gltf["bufferViews"][0]["byteLength"] = 2000;
    writeGlb(dir + "/short.glb", d.gltf, d.bin);
    expectError(dir + "/short.glb", "corrupt Draco data");

    d = suzanne;
    d.gltf["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["attributes"]["POSITION"] = 7;
    writeGlb(dir + "/id.glb", d.gltf, d.bin);
    expectError(dir + "/id.glb", "the Draco data has no attribute with id 7 (POSITION)");

    d = suzanne;
    d.gltf["accessors"][2]["type"] = "VEC4";
    writeGlb(dir + "/components.glb", d.gltf, d.bin);
    expectError(dir + "/components.glb", "Draco attribute NORMAL does not match accessors[2]'s type and componentType");

    d = suzanne;
    d.gltf["accessors"][0]["componentType"] = 5121;  // 7503 vertices in byte indices
    writeGlb(dir + "/index-type.glb", d.gltf, d.bin);
    expectError(dir + "/index-type.glb", "vertices do not fit accessors[0]'s index type");
}

// tinygltf decodes a Draco bufferView shared by two primitives only once and
// says nothing; the second primitive's own attribute accessors are left
// without data (NORMAL, accessors[4], is checked first).
TEST(Gltf, UndecodedDracoAccessorsAreAnError) {
    const std::string dir = test::tempDir("gltf-draco-shared");
    Doc d = readGlb(kSuzanne);
    json& accessors = d.gltf["accessors"];
    for (int k = 1; k < 3; ++k) accessors.push_back(accessors[k]);
    json second = d.gltf["meshes"][0]["primitives"][0];
    second["attributes"] = {{"POSITION", 3}, {"NORMAL", 4}};
    d.gltf["meshes"][0]["primitives"].push_back(second);
    writeGlb(dir + "/shared.glb", d.gltf, d.bin);
    expectError(dir + "/shared.glb", "meshes[0].primitives[1]: Draco data was not decoded into accessors[4]");
}

// Byte flips across the Draco stream: each load either succeeds or throws
// shbake::Error (run under ASan/UBSan to catch memory errors too).
TEST(Gltf, DracoByteFlipsNeverCrash) {
    const std::string dir = test::tempDir("gltf-draco-flips");
    const Doc suzanne = readGlb(kSuzanne);
    const size_t streamBytes = suzanne.gltf["bufferViews"][0]["byteLength"];
    for (size_t i = 0; i < 64; ++i) {
        Doc d = suzanne;
        const size_t at = (i * 7919) % streamBytes;  // a prime stride spreads the flips
        d.bin[at] ^= 0xA5;
        const std::string path = dir + "/flip.glb";
        writeGlb(path, d.gltf, d.bin);
        try {
            gltfSummary(path, {});
        } catch (const Error& e) {
            EXPECT_EQ(e.file(), path);
        }
    }
}
