// Tests of textured glossy materials (lib/src/render/render_material.h):
// a glTF sphere with glossy transfer (M_p = I, "matrices": "identity") whose
// material's textures are read through the glTF, against the same sphere
// with the factors alone. What is compared is each vertex's exit radiance
// toward the eye (glossyVertexRadiance), which is what the renderer
// interpolates across the triangles (render_glossy.h).
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "fixtures.h"
#include "render/render_glossy.h"
#include "render/render_material.h"
#include "shbake/core/error.h"
#include "shbake/core/sh.h"
#include "shbake/mesh/gltf.h"
#include "shbake/mesh/scene.h"
#include "shbake/transfer/brdf_table.h"
#include "test_util.h"

namespace shbake {
namespace {

using json = nlohmann::json;
constexpr int kRings = 6, kSegments = 8, kLmax = 4;
constexpr const char* kWhere = "meshes[0].primitives[0]";

// sRGB code c (0..255) as linear (IEC 61966-2-1), as the test writes it.
double srgb(int c) {
    const double v = c / 255.0;
    return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

// A W×H 8-bit PNG of `channels` channels, codes given per pixel.
std::string writePng(const std::string& dir, const std::string& name, int w, int h, int channels, const std::vector<int>& codes) {
    std::vector<float> px(codes.size());
    for (std::size_t k = 0; k < codes.size(); ++k) px[k] = float(codes[k] / 255.0);
    fixtures::writeFloatImage(dir + "/" + name, w, h, channels, px.data(), "", OIIO::TypeUInt8);
    return name;
}

// A unit UV sphere (rings × segments, the seam and the poles duplicated so
// that TEXCOORD_0 = (j / segments, i / rings)) with `material`, `images`
// (uris) as textures 0, 1, ... with a CLAMP_TO_EDGE sampler, and glossy
// transfer conventions with --brdf material at lmax 4, as a .gltf in `dir`.
std::string sphereGltf(const std::string& dir, const std::string& name, const json& material,
                       const std::vector<std::string>& images = {}) {
    std::string bin;
    auto put = [&](const void* p, std::size_t n) { bin.append(static_cast<const char*>(p), n); };
    const int nv = (kRings + 1) * (kSegments + 1);
    for (int pass = 0; pass < 3; ++pass)
        for (int i = 0; i <= kRings; ++i)
            for (int j = 0; j <= kSegments; ++j) {
                const double th = std::numbers::pi * i / kRings, ph = 2 * std::numbers::pi * j / kSegments;
                const float p[3] = {float(std::sin(th) * std::cos(ph)), float(std::cos(th)), float(std::sin(th) * std::sin(ph))};
                const float uv[2] = {float(j) / kSegments, float(i) / kRings};
                if (pass < 2) put(p, sizeof p);  // positions, then normals (the same on a unit sphere)
                else put(uv, sizeof uv);
            }
    std::vector<std::uint16_t> tri;
    for (int i = 0; i < kRings; ++i)
        for (int j = 0; j < kSegments; ++j) {
            const auto at = [](int a, int b) { return std::uint16_t(a * (kSegments + 1) + b); };
            tri.insert(tri.end(), {at(i, j), at(i + 1, j), at(i, j + 1), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)});
        }
    const std::size_t pb = std::size_t(nv) * 12, ub = std::size_t(nv) * 8;
    put(tri.data(), tri.size() * 2);
    json doc = {{"asset", {{"version", "2.0"}}},
                {"scene", 0},
                {"scenes", {{{"nodes", {0}}}}},
                {"nodes", {{{"mesh", 0}}}},
                {"buffers", {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + fixtures::base64(bin)}}}},
                {"bufferViews",
                 {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", pb}},
                  {{"buffer", 0}, {"byteOffset", pb}, {"byteLength", pb}},
                  {{"buffer", 0}, {"byteOffset", 2 * pb}, {"byteLength", ub}},
                  {{"buffer", 0}, {"byteOffset", 2 * pb + ub}, {"byteLength", tri.size() * 2}}}},
                {"accessors",
                 {{{"bufferView", 0}, {"componentType", 5126}, {"count", nv}, {"type", "VEC3"}, {"min", {-1, -1, -1}}, {"max", {1, 1, 1}}},
                  {{"bufferView", 1}, {"componentType", 5126}, {"count", nv}, {"type", "VEC3"}},
                  {{"bufferView", 2}, {"componentType", 5126}, {"count", nv}, {"type", "VEC2"}},
                  {{"bufferView", 3}, {"componentType", 5123}, {"count", tri.size()}, {"type", "SCALAR"}}}},
                {"materials", json::array({material})},
                {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 2}}}, {"indices", 3}, {"material", 0}}}}}}},
                {"extensionsUsed", {"KHR_materials_specular", "KHR_materials_ior"}}};
    if (!images.empty()) {
        doc["samplers"] = {{{"wrapS", 33071}, {"wrapT", 33071}}};
        for (std::size_t k = 0; k < images.size(); ++k) {
            doc["images"].push_back({{"uri", images[k]}});
            doc["textures"].push_back({{"source", k}, {"sampler", 0}});
        }
    }
    const std::string path = dir + "/" + name;
    std::ofstream(path) << doc.dump();
    return path;
}

json glossyConventions() {
    return {{"schema", "shbake-prt/1"}, {"encoding", "glossy-matrices"}, {"lmax", kLmax}, {"mode", "unshadowed"},
            {"matrices", "identity"}, {"brdf", {{"model", "material"}}}};
}

struct Loaded {
    std::shared_ptr<const GlossyPrimitive> glossy;
    std::vector<float> radiance;  // 4 per vertex, toward kEye
};
constexpr std::array<double, 4> kEye{1.2, 2.0, 3.1, 1};

Loaded load(const std::string& path, BrdfMatrixCache& cache) {
    const GltfDocument doc(path, GltfOptions{});
    const Scene scene = loadScene(doc, {.loadTextures = true});
    Loaded l;
    l.glossy = gltfGlossyTransfer(doc.model(), glossyConventions(), scene.primitives.at(0), path, kWhere, &cache);
    l.radiance.assign(4 * l.glossy->vertices, 0.0f);
    glossyVertexRadiance(*l.glossy, test::testLighting(kLmax), kEye, l.radiance.data());
    return l;
}

// Every vertex of `a` for which `use(v)` holds equals `b`'s, relative to
// b's largest value; returns how many were compared.
int expectSameRadiance(const Loaded& a, const Loaded& b, double tol, const std::function<bool(int)>& use) {
    float largest = 0;
    for (float x : b.radiance) largest = std::max(largest, std::abs(x));
    int compared = 0;
    for (std::size_t v = 0; v < a.glossy->vertices; ++v) {
        if (!use(int(v))) continue;
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(a.radiance[4 * v + c], b.radiance[4 * v + c], tol * largest) << "vertex " << v << " channel " << c;
        ++compared;
    }
    return compared;
}

// A constant metallicRoughness (G roughness × 0.5, B metallic × 1), base
// colour, specular (alpha) and specular colour texture equals the material
// whose factors are those products: the roughness 0.5 is a table node, so
// both use the same lobe matrices and differ by float rounding alone
// (weights and entries in float32, summed per vertex rather than folded
// into S_c first: 1e-5 of the largest value is ~100 float ulps).
TEST(GlossyMaterial, ConstantTexturesEqualTheFactorsAtThoseValues) {
    const std::string dir = test::tempDir("glossy-material-constant");
    const std::vector<int> mr(4 * 3, 0), base{200, 150, 100}, spec{0, 0, 0, 128}, specColour{188, 255, 100};
    std::vector<int> mrCodes, baseCodes, specCodes, colourCodes;
    for (int k = 0; k < 4; ++k) {
        mrCodes.insert(mrCodes.end(), {0, 255, 153});  // G = 1, B = 0.6 (153/255)
        baseCodes.insert(baseCodes.end(), base.begin(), base.end());
        specCodes.insert(specCodes.end(), spec.begin(), spec.end());
        colourCodes.insert(colourCodes.end(), specColour.begin(), specColour.end());
    }
    const std::vector<std::string> images{writePng(dir, "mr.png", 2, 2, 3, mrCodes), writePng(dir, "base.png", 2, 2, 3, baseCodes),
                                          writePng(dir, "spec.png", 2, 2, 4, specCodes), writePng(dir, "colour.png", 2, 2, 3, colourCodes)};
    const json textured = {
        {"pbrMetallicRoughness",
         {{"baseColorFactor", {0.9, 0.7, 0.5, 1}}, {"metallicFactor", 1}, {"roughnessFactor", 0.5},
          {"metallicRoughnessTexture", {{"index", 0}}}, {"baseColorTexture", {{"index", 1}}}}},
        {"extensions",
         {{"KHR_materials_ior", {{"ior", 1.4}}},
          {"KHR_materials_specular",
           {{"specularFactor", 0.8}, {"specularTexture", {{"index", 2}}}, {"specularColorFactor", {1, 0.9, 0.8}},
            {"specularColorTexture", {{"index", 3}}}}}}}};
    const json factors = {
        {"pbrMetallicRoughness",
         {{"baseColorFactor", {0.9 * srgb(200), 0.7 * srgb(150), 0.5 * srgb(100), 1}}, {"metallicFactor", 0.6}, {"roughnessFactor", 0.5}}},
        {"extensions",
         {{"KHR_materials_ior", {{"ior", 1.4}}},
          {"KHR_materials_specular",
           {{"specularFactor", 0.8 * 128 / 255.0}, {"specularColorFactor", {srgb(188), 0.9 * srgb(255), 0.8 * srgb(100)}}}}}}};
    BrdfMatrixCache cache;  // the factors' lobes are the table node's: computed once
    const Loaded a = load(sphereGltf(dir, "textured.gltf", textured, images), cache);
    const Loaded b = load(sphereGltf(dir, "factors.gltf", factors), cache);
    ASSERT_TRUE(a.glossy->vertexLobes);
    ASSERT_FALSE(b.glossy->vertexLobes);
    EXPECT_TRUE(a.glossy->warnings.empty());
    EXPECT_EQ(expectSameRadiance(a, b, 1e-5, [](int) { return true; }), (kRings + 1) * (kSegments + 1));
}

// A two-region metallicRoughness texture, 4 × 1 texels: u < 0.5 rough metal
// (G 1 × roughnessFactor 0.75, B 1), u > 0.5 shiny dielectric (G 1/3 → 0.25,
// B 0), clamped at the edges. The vertices at u = j/8 sample one region
// alone except at u = 1/2 (the seam: half of each, roughness 0.5, metallic
// 0.5); each region's vertices equal the constant material of that region.
// Roughness 0.25, 0.5 and 0.75 are table nodes: the same rounding-only
// tolerance as above.
TEST(GlossyMaterial, TwoRegionTextureRendersEachRegionAsItsConstantMaterial) {
    const std::string dir = test::tempDir("glossy-material-regions");
    const std::vector<std::string> images{writePng(dir, "mr.png", 4, 1, 3, {0, 255, 255, 0, 255, 255, 0, 85, 0, 0, 85, 0})};
    const json textured = {{"pbrMetallicRoughness",
                            {{"baseColorFactor", {0.9, 0.8, 0.6, 1}}, {"metallicFactor", 1}, {"roughnessFactor", 0.75},
                             {"metallicRoughnessTexture", {{"index", 0}}}}}};
    auto constant = [](double roughness, double metallic) {
        return json{{"pbrMetallicRoughness",
                     {{"baseColorFactor", {0.9, 0.8, 0.6, 1}}, {"metallicFactor", metallic}, {"roughnessFactor", roughness}}}};
    };
    BrdfMatrixCache cache;  // the constant materials' lobes are the table nodes': computed once
    const Loaded t = load(sphereGltf(dir, "regions.gltf", textured, images), cache);
    const Loaded rough = load(sphereGltf(dir, "rough.gltf", constant(0.75, 1)), cache);
    const Loaded shiny = load(sphereGltf(dir, "shiny.gltf", constant(0.25, 0)), cache);
    ASSERT_TRUE(t.glossy->vertexLobes);
    const auto column = [](int v) { return v % (kSegments + 1); };
    EXPECT_EQ(expectSameRadiance(t, rough, 1e-5, [&](int v) { return column(v) < kSegments / 2; }), (kRings + 1) * 4);
    EXPECT_EQ(expectSameRadiance(t, shiny, 1e-5, [&](int v) { return column(v) > kSegments / 2; }), (kRings + 1) * 4);
    // The regions differ (the comparison could fail): the rough metal's
    // radiance is not the shiny dielectric's at any compared vertex.
    int differ = 0;
    for (std::size_t v = 0; v < t.glossy->vertices; ++v)
        differ += std::abs(rough.radiance[4 * v] - shiny.radiance[4 * v]) > 0.05 * std::abs(rough.radiance[4 * v]);
    EXPECT_GT(differ, int(t.glossy->vertices) / 2);
}

// Textures the glossy path cannot honour are named in a one-line warning and
// not applied; an index outside the file's textures or an image that
// cannot be decoded is an error naming the material.
TEST(GlossyMaterial, UnhonouredTexturesWarnAndBadOnesAreErrors) {
    const std::string dir = test::tempDir("glossy-material-bad");
    const std::vector<std::string> images{writePng(dir, "mr.png", 2, 1, 3, {0, 255, 255, 0, 85, 0})};
    std::ofstream(dir + "/garbage.png") << "not an image at all";
    auto prepare = [&](const std::string& name, const json& material, const std::vector<std::string>& imgs) {
        const std::string path = sphereGltf(dir, name, material, imgs);
        auto doc = std::make_shared<GltfDocument>(path, GltfOptions{});
        return std::pair{doc, loadScene(*doc, {.loadTextures = true})};
    };
    auto lobes = [&](const std::pair<std::shared_ptr<GltfDocument>, Scene>& d, std::vector<std::string>& warnings) {
        return glossyVertexLobes(d.first->model(), d.second.primitives.at(0), parseBrdf("material"), 0.5, {}, kLmax, "x.gltf", kWhere,
                                 warnings);
    };
    {  // TEXCOORD_1 absent, and a KHR_texture_transform: neither applies, each warned once
        const auto d = prepare("uv1.gltf",
                               {{"name", "paint"},
                                {"pbrMetallicRoughness",
                                 {{"metallicRoughnessTexture", {{"index", 0}, {"texCoord", 1}}},
                                  {"baseColorTexture", {{"index", 0}, {"extensions", {{"KHR_texture_transform", {{"scale", {2, 2}}}}}}}}}}},
                               images);
        std::vector<std::string> warnings;
        EXPECT_FALSE(lobes(d, warnings));
        ASSERT_EQ(warnings.size(), 2u);
        EXPECT_NE(warnings[0].find("materials[0] 'paint'"), std::string::npos) << warnings[0];
        EXPECT_NE(warnings[0].find("KHR_texture_transform"), std::string::npos) << warnings[0];
        EXPECT_NE(warnings[1].find("metallicRoughnessTexture uses TEXCOORD_1, which the glossy samples do not have"), std::string::npos)
            << warnings[1];
    }
    {
        const auto d = prepare("range.gltf", {{"pbrMetallicRoughness", {{"metallicRoughnessTexture", {{"index", 5}}}}}}, images);
        std::vector<std::string> warnings;
        try {
            lobes(d, warnings);
            ADD_FAILURE() << "no error";
        } catch (const Error& e) {
            EXPECT_EQ(e.file(), "x.gltf");
            EXPECT_NE(e.cause().find("materials[0]): its pbrMetallicRoughness.metallicRoughnessTexture names texture 5, outside the "
                                     "file's 1 textures"),
                      std::string::npos)
                << e.cause();
        }
    }
    {
        const auto d = prepare("garbage.gltf",
                               {{"extensions", {{"KHR_materials_specular", {{"specularTexture", {{"index", 0}}}}}}}},
                               {"garbage.png"});
        std::vector<std::string> warnings;
        try {
            lobes(d, warnings);
            ADD_FAILURE() << "no error";
        } catch (const Error& e) {
            EXPECT_NE(e.cause().find("KHR_materials_specular.specularTexture: textures[0]: cannot decode"), std::string::npos) << e.cause();
        }
    }
}

}  // namespace
}  // namespace shbake
