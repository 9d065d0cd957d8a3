// Loading the default scene of glTF files as world-space triangles: node
// transforms and instancing, strips and fans, KHR_mesh_quantization,
// angle-weighted normals, degenerate triangles, skipped points and lines,
// base colour textures. Files are generated here (embedded buffers).
#include "shbake/mesh/scene.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include "shbake/core/error.h"
#include "test_util.h"
#include "fixtures.h"

using namespace shbake;
using nlohmann::json;

namespace {

using Bytes = std::vector<unsigned char>;

using shbake::fixtures::base64;

// A glTF document under construction, with one buffer.
struct Doc {
    json gltf = {{"asset", {{"version", "2.0"}}}, {"accessors", json::array()}, {"bufferViews", json::array()},
                 {"meshes", json::array()}, {"nodes", json::array()}, {"scenes", {{{"nodes", json::array()}}}}, {"scene", 0}};
    Bytes bin;

    template <class T>
    int accessor(const std::vector<T>& values, int componentType, const char* type, int count, bool normalized = false) {
        while (bin.size() % 4) bin.push_back(0);
        const size_t offset = bin.size();
        const auto* p = reinterpret_cast<const unsigned char*>(values.data());
        bin.insert(bin.end(), p, p + values.size() * sizeof(T));
        gltf["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", values.size() * sizeof(T)}});
        json a = {{"bufferView", gltf["bufferViews"].size() - 1}, {"componentType", componentType}, {"count", count}, {"type", type}};
        if (normalized) a["normalized"] = true;
        gltf["accessors"].push_back(a);
        return int(gltf["accessors"].size()) - 1;
    }
    int positions(const std::vector<float>& p) {
        int k = accessor(p, 5126, "VEC3", int(p.size() / 3));
        std::vector<float> lo(3, 1e30f), hi(3, -1e30f);
        for (size_t i = 0; i < p.size(); ++i) lo[i % 3] = std::min(lo[i % 3], p[i]), hi[i % 3] = std::max(hi[i % 3], p[i]);
        gltf["accessors"][k]["min"] = lo;
        gltf["accessors"][k]["max"] = hi;
        return k;
    }
    int mesh(json primitives) {
        gltf["meshes"].push_back({{"primitives", primitives}});
        return int(gltf["meshes"].size()) - 1;
    }
    int node(json n, bool root = true) {
        gltf["nodes"].push_back(n);
        const int i = int(gltf["nodes"].size()) - 1;
        if (root) gltf["scenes"][0]["nodes"].push_back(i);
        return i;
    }
    std::string write(const std::string& dir, const std::string& name) {
        json g = gltf;
        g["buffers"] = {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}};
        const std::string path = dir + "/" + name + ".gltf";
        std::ofstream(path) << g.dump();
        return path;
    }
};

void expectNear3(const Float3& a, std::array<double, 3> b, double tol, const std::string& what) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(a[c], b[c], tol) << what << " component " << c;
}

}  // namespace

// samples/README.md: 7503 vertices, 14842 triangles, with normals.
TEST(Scene, SuzanneDraco) {
    const Scene s = loadScene(test::samplePath("suzanne-draco.glb"), {});
    ASSERT_EQ(s.primitives.size(), 1u);
    const ScenePrimitive& p = s.primitives[0];
    EXPECT_EQ(p.positions.size(), 7503u);
    EXPECT_EQ(p.normals.size(), 7503u);
    EXPECT_EQ(p.triangles.size() / 3 + s.degenerateTriangles, 14842u);
    EXPECT_FALSE(p.normalsComputed);
    for (const Float3& n : p.normals) EXPECT_NEAR(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1.0, 1e-5);
    for (int c = 0; c < 3; ++c) EXPECT_LT(s.boundsMin[c], s.boundsMax[c]);
}

// A mesh drawn by two nodes is two instances; TRS and matrix transforms
// compose down the hierarchy (parent · child), normals follow the inverse
// transpose. Rotation: 90° about +Y (quaternion (0, sin 45°, 0, cos 45°))
// takes +X to −Z.
TEST(Scene, WorldTransformsAndInstances) {
    Doc d;
    const int pos = d.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
    const int nrm = d.accessor(std::vector<float>{0, 0, 1, 0, 0, 1, 0, 0, 1}, 5126, "VEC3", 3);
    const int m = d.mesh({{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}}}}});
    d.node({{"name", "moved"}, {"mesh", m}, {"translation", {1, 2, 3}}});
    const int child = d.node({{"name", "child"}, {"mesh", m}, {"scale", {2, 2, 2}}}, false);
    const double h = std::sqrt(0.5);
    d.node({{"name", "parent"}, {"rotation", {0, h, 0, h}}, {"children", {child}}});
    const Scene s = loadScene(d.write(test::tempDir("scene-transforms"), "t"), {});
    ASSERT_EQ(s.primitives.size(), 2u);
    EXPECT_EQ(s.primitives[0].nodeName, "moved");
    EXPECT_EQ(s.primitives[0].mesh, s.primitives[1].mesh);
    expectNear3(s.primitives[0].positions[1], {2, 2, 3}, 1e-6, "moved +x");
    expectNear3(s.primitives[0].normals[0], {0, 0, 1}, 1e-6, "moved normal");
    const ScenePrimitive& c = s.primitives[1];
    EXPECT_EQ(c.nodeName, "child");
    expectNear3(c.positions[1], {0, 0, -2}, 1e-6, "rotated, scaled +x");
    expectNear3(c.positions[2], {0, 2, 0}, 1e-6, "rotated, scaled +y");
    expectNear3(c.normals[0], {1, 0, 0}, 1e-6, "rotated +z normal");
    expectNear3(s.boundsMin, {0, 0, -2}, 1e-6, "bounds min");
    expectNear3(s.boundsMax, {2, 3, 3}, 1e-6, "bounds max");
}

// glTF 2.0 §3.7.2.1: strip triangle i is (v_i, v_(i+1+i%2), v_(i+2−i%2)),
// fan triangle i is (v_(i+1), v_(i+2), v_0); non-indexed lists use the
// vertices in order.
TEST(Scene, StripsFansAndNonIndexedLists) {
    Doc d;
    std::vector<float> p;
    for (int i = 0; i < 6; ++i) p.insert(p.end(), {float(i / 2), float(i % 2), float(i * i % 5) * 0.1f});
    const int pos = d.positions(p);
    const int idx = d.accessor(std::vector<uint16_t>{0, 1, 2, 3, 4, 5}, 5123, "SCALAR", 6);
    d.node({{"mesh", d.mesh({{{"attributes", {{"POSITION", pos}}}, {"indices", idx}, {"mode", 5}}})}});
    d.node({{"mesh", d.mesh({{{"attributes", {{"POSITION", pos}}}, {"mode", 6}}})}});
    d.node({{"mesh", d.mesh({{{"attributes", {{"POSITION", pos}}}, {"mode", 4}}})}});
    const Scene s = loadScene(d.write(test::tempDir("scene-modes"), "m"), {});
    ASSERT_EQ(s.primitives.size(), 3u);
    EXPECT_EQ(s.primitives[0].triangles, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2, 2, 3, 4, 3, 5, 4}));
    EXPECT_EQ(s.primitives[1].triangles, (std::vector<uint32_t>{1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0}));
    EXPECT_EQ(s.primitives[2].triangles, (std::vector<uint32_t>{0, 1, 2, 3, 4, 5}));
    EXPECT_TRUE(s.primitives[0].normalsComputed);
}

// KHR_mesh_quantization: SHORT positions scaled back by the node, BYTE
// normalized normals (c/127, clamped at −1), UNSIGNED_SHORT normalized UVs
// (c/65535).
TEST(Scene, QuantizedAttributesAreDequantized) {
    Doc d;
    d.gltf["extensionsUsed"] = {"KHR_mesh_quantization"};
    d.gltf["extensionsRequired"] = {"KHR_mesh_quantization"};
    const int pos = d.accessor(std::vector<int16_t>{0, 0, 0, 0, 1000, 0, 0, 0, 0, 1000, 0, 0}, 5122, "VEC3", 3);
    d.gltf["accessors"][pos]["min"] = {0, 0, 0};
    d.gltf["accessors"][pos]["max"] = {1000, 1000, 0};
    // SHORT VEC3 elements are 6 bytes: vertex attributes need a 4-byte-aligned stride.
    d.gltf["bufferViews"][d.gltf["accessors"][pos]["bufferView"].get<int>()]["byteStride"] = 8;
    const int nrm = d.accessor(std::vector<int8_t>{0, 0, 127, 0, 0, 0, -128, 0, 0, 0, 127, 0}, 5120, "VEC3", 3, true);
    d.gltf["bufferViews"][d.gltf["accessors"][nrm]["bufferView"].get<int>()]["byteStride"] = 4;
    const int uv = d.accessor(std::vector<uint16_t>{0, 0, 65535, 0, 0, 32768}, 5123, "VEC2", 3, true);
    d.node({{"mesh", d.mesh({{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}}}})},
            {"scale", {0.001, 0.001, 0.001}}});
    const Scene s = loadScene(d.write(test::tempDir("scene-quantized"), "q"), {});
    ASSERT_EQ(s.primitives.size(), 1u);
    const ScenePrimitive& p = s.primitives[0];
    expectNear3(p.positions[1], {1, 0, 0}, 1e-6, "x");
    expectNear3(p.positions[2], {0, 1, 0}, 1e-6, "y");
    expectNear3(p.normals[0], {0, 0, 1}, 1e-6, "normal 127");
    expectNear3(p.normals[1], {0, 0, -1}, 1e-6, "normal -128 clamps to -1");
    ASSERT_EQ(p.uv0.size(), 3u);
    EXPECT_NEAR(p.uv0[1][0], 1.0, 1e-7);
    EXPECT_NEAR(p.uv0[2][1], 32768.0 / 65535.0, 1e-7);
}

// A cube corner whose three faces meet the vertex in 1, 2 and 3 triangles:
// every face contributes its 90° there, so the angle-weighted normal is the
// diagonal (1,1,1)/√3 (a per-triangle or area-weighted average would tilt
// toward the face split most).
TEST(Scene, ComputedNormalsAreAngleWeighted) {
    Doc d;
    // Corner at the origin of the cube [-1, 0]³; outward faces x = 0, y = 0, z = 0.
    std::vector<float> p = {0, 0, 0,                      // 0: the corner
                            0, -1, 0, 0, 0, -1,           // 1, 2: face x = 0 (one triangle)
                            -1, 0, 0, -1, 0, -1, 0, 0, -1,  // 3, 4, 5: face y = 0 (two)
                            0, -1, 0, -1, -1, 0, -1, -0.4f, 0, -1, 0, 0};  // 6..9: face z = 0 (three)
    const int pos = d.positions(p);
    std::vector<uint16_t> t = {0, 1, 2, 0, 3, 4, 0, 4, 5, 0, 6, 7, 0, 7, 8, 0, 8, 9};
    // Orient each triangle outward (its face's axis) whatever the list says.
    const int axis[6] = {0, 1, 1, 2, 2, 2};
    for (int k = 0; k < 6; ++k) {
        const float* a = &p[3 * t[3 * k]];
        const float* b = &p[3 * t[3 * k + 1]];
        const float* c = &p[3 * t[3 * k + 2]];
        const float e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        const float n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        if (n[axis[k]] < 0) std::swap(t[3 * k + 1], t[3 * k + 2]);
    }
    const int idx = d.accessor(t, 5123, "SCALAR", int(t.size()));
    d.node({{"mesh", d.mesh({{{"attributes", {{"POSITION", pos}}}, {"indices", idx}}})}});
    // The same corner mirrored in x: glTF flips the winding, the outward
    // normal becomes (−1, 1, 1)/√3.
    d.node({{"mesh", 0}, {"scale", {-1, 1, 1}}});
    const Scene s = loadScene(d.write(test::tempDir("scene-normals"), "n"), {});
    ASSERT_EQ(s.primitives.size(), 2u);
    const double r = 1 / std::sqrt(3.0);
    EXPECT_TRUE(s.primitives[0].normalsComputed);
    expectNear3(s.primitives[0].normals[0], {r, r, r}, 1e-6, "corner");
    expectNear3(s.primitives[0].normals[1], {1, 0, 0}, 1e-6, "on face x = 0 only");
    expectNear3(s.primitives[1].normals[0], {-r, r, r}, 1e-6, "mirrored corner");
}

// Repeated indices and zero-area triangles are skipped and counted; points
// and lines are skipped with a warning; zero normals are replaced.
TEST(Scene, DegenerateTrianglesPointsAndLines) {
    Doc d;
    const int pos = d.positions({0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0});
    const int nrm = d.accessor(std::vector<float>{0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 1}, 5126, "VEC3", 4);
    // Good, repeated index, collinear (0, 1, 3 on the x axis).
    const int idx = d.accessor(std::vector<uint16_t>{0, 1, 2, 0, 0, 2, 0, 1, 3}, 5123, "SCALAR", 9);
    d.node({{"name", "tri"},
            {"mesh", d.mesh({{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}}}, {"indices", idx}},
                             {{"attributes", {{"POSITION", pos}}}, {"mode", 0}},
                             {{"attributes", {{"POSITION", pos}}}, {"mode", 1}}})}});
    const std::string path = d.write(test::tempDir("scene-degenerate"), "d");
    const Scene s = loadScene(path, {});
    ASSERT_EQ(s.primitives.size(), 1u);
    EXPECT_EQ(s.primitives[0].triangles, (std::vector<uint32_t>{0, 1, 2}));
    EXPECT_EQ(s.degenerateTriangles, 2);
    EXPECT_EQ(s.skippedPrimitives, 2);
    ASSERT_EQ(s.warnings.size(), 2u);
    EXPECT_NE(s.warnings[0].find("points"), std::string::npos) << s.warnings[0];
    EXPECT_NE(s.warnings[1].find("lines"), std::string::npos) << s.warnings[1];
    EXPECT_EQ(s.zeroNormals, 1);
    expectNear3(s.primitives[0].normals[1], {0, 0, 1}, 1e-6, "replaced zero normal");
}

// Base colour = factor × texture, the texture's sRGB values decoded to
// linear (IEC 61966-2-1), bilinear between texel centres.
TEST(Scene, AlbedoFromFactorAndSrgbTexture) {
    const std::string dir = test::tempDir("scene-albedo");
    const unsigned char px[2 * 2 * 3] = {255, 0, 0, 0, 255, 0, 0, 0, 255, 188, 188, 188};  // 188 ≈ 0.5 linear
    auto out = OIIO::ImageOutput::create(dir + "/tex.png");
    ASSERT_TRUE(out && out->open(dir + "/tex.png", OIIO::ImageSpec(2, 2, 3, OIIO::TypeUInt8)) &&
                out->write_image(OIIO::TypeUInt8, px) && out->close());
    Doc d;
    const int pos = d.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
    const int uv = d.accessor(std::vector<float>{0.75f, 0.75f, 0.75f, 0.75f, 0.75f, 0.75f}, 5126, "VEC2", 3);
    d.gltf["images"] = {{{"uri", "tex.png"}}};
    d.gltf["samplers"] = {{{"wrapS", 33071}, {"wrapT", 33071}}};
    d.gltf["textures"] = {{{"source", 0}, {"sampler", 0}}};
    // metallicFactor 0: glTF's default, 1, would leave no diffuse colour
    // (Scene.DiffuseAlbedoIsBaseColourTimesOneMinusMetallic).
    d.gltf["materials"] = {{{"pbrMetallicRoughness",
                             {{"baseColorFactor", {0.5, 1, 1, 1}}, {"metallicFactor", 0}, {"baseColorTexture", {{"index", 0}}}}}}};
    d.node({{"mesh", d.mesh({{{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv}}}, {"material", 0}}})}});
    const std::string path = d.write(dir, "a");
    const Scene s = loadScene(GltfDocument(path, {}), {.loadTextures = true});
    ASSERT_EQ(s.textures.size(), 1u);
    ASSERT_EQ(s.textures[0].width, 2) << (s.warnings.empty() ? "" : s.warnings[0]);
    const std::array<float, 3> rho = albedoAt(s, s.primitives[0], 0, 0.3f, 0.3f);
    const double grey = std::pow((188 / 255.0 + 0.055) / 1.055, 2.4);  // texel (1, 1), the bottom right
    EXPECT_NEAR(rho[0], 0.5 * grey, 1e-5);
    EXPECT_NEAR(rho[1], grey, 1e-5);
    EXPECT_NEAR(rho[2], grey, 1e-5);
    // Without textures decoded, the factor alone.
    const Scene plain = loadScene(path, {});
    EXPECT_EQ(albedoAt(plain, plain.primitives[0], 0, 0.3f, 0.3f), (std::array<float, 3>{0.5f, 1, 1}));
}

// glTF 2.0 Appendix B: the diffuse colour is baseColor × (1 − metallic);
// metallicFactor defaults to 1, and so does the default material of a
// primitive without one (§3.9.6), which is single-sided. With
// warnMaterials (the bakes that use albedoAt), one warning line each for
// the default material and for an unread metallicRoughnessTexture.
TEST(Scene, DiffuseAlbedoIsBaseColourTimesOneMinusMetallic) {
    Doc d;
    const int pos = d.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
    d.gltf["textures"] = {{{"source", 0}}};
    d.gltf["images"] = {{{"uri", "missing.png"}}};
    d.gltf["materials"] = {
        {{"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.4, 0.2, 1}}, {"metallicFactor", 0.25}}}, {"doubleSided", true}},
        {{"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.4, 0.2, 1}}}}},
        {{"pbrMetallicRoughness", {{"metallicFactor", 0.5}, {"metallicRoughnessTexture", {{"index", 0}}}}}}};
    const json attributes = {{"POSITION", pos}};
    d.node({{"mesh", d.mesh({{{"attributes", attributes}, {"material", 0}},
                             {{"attributes", attributes}, {"material", 1}},
                             {{"attributes", attributes}, {"material", 2}},
                             {{"attributes", attributes}}})}});
    const std::string path = d.write(test::tempDir("scene-metallic"), "m");
    const Scene s = loadScene(GltfDocument(path, {}), {.loadTextures = true, .warnMaterials = true});
    ASSERT_EQ(s.primitives.size(), 4u);
    const std::array<float, 3> partly = albedoAt(s, s.primitives[0], 0, 0.3f, 0.3f);
    EXPECT_NEAR(partly[0], 0.6, 1e-6);
    EXPECT_NEAR(partly[1], 0.3, 1e-6);
    EXPECT_NEAR(partly[2], 0.15, 1e-6);
    EXPECT_NEAR(maxAlbedo(s, s.primitives[0]), 0.6, 1e-6);
    EXPECT_TRUE(s.primitives[0].doubleSided);
    EXPECT_EQ(s.primitives[1].metallicFactor, 1.0f);  // the factor's default
    EXPECT_EQ(albedoAt(s, s.primitives[1], 0, 0.3f, 0.3f), (std::array<float, 3>{0, 0, 0}));
    EXPECT_NEAR(albedoAt(s, s.primitives[2], 0, 0.3f, 0.3f)[0], 0.5, 1e-6);  // metallicFactor alone
    EXPECT_EQ(s.primitives[3].material, -1);
    EXPECT_EQ(s.primitives[3].metallicFactor, 1.0f);
    EXPECT_FALSE(s.primitives[3].doubleSided);
    EXPECT_EQ(maxAlbedo(s, s.primitives[3]), 0.0f);
    int defaults = 0, textures = 0;
    for (const std::string& w : s.warnings) {
        defaults += w.find("1 primitive instance(s) have no material: glTF's default material is metallic") != std::string::npos;
        textures += w.find("1 primitive instance(s) have a metallicRoughnessTexture, which is not read for the diffuse albedo") != std::string::npos;
    }
    EXPECT_EQ(defaults, 1);
    EXPECT_EQ(textures, 1);
    // Without warnMaterials (evaluate, shadowed bakes): the same albedo, no warning.
    const Scene plain = loadScene(GltfDocument(path, {}), {.loadTextures = true});
    EXPECT_TRUE(plain.warnings.empty()) << plain.warnings[0];
    EXPECT_EQ(albedoAt(plain, plain.primitives[0], 0, 0.3f, 0.3f), partly);
}

TEST(Scene, NodeCycleIsAnError) {
    Doc d;
    const int pos = d.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
    d.node({{"mesh", d.mesh({{{"attributes", {{"POSITION", pos}}}}})}, {"children", {1}}});
    d.node({{"children", {0}}}, false);
    const std::string path = d.write(test::tempDir("scene-cycle"), "c");
    try {
        loadScene(path, {});
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.file(), path);
    }
}
