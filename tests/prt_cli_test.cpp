// `shbake prt` end to end: the sample Draco Suzanne bakes, round-trips and
// validates; outputs are bit-identical for any --threads; instancing, node
// selection, preserved content, the URI policy and bad usage. Every glTF
// this file writes is checked with the Khronos glTF validator
// (tests/validate.mjs, npm gltf-validator): 0 errors.
#include <cmath>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenImageIO/imageio.h>

#include "shbake/mesh/gltf.h"
#include "shbake/render/render.h"
#include "shbake/core/sampling.h"
#include "shbake/mesh/transfer_format.h"
#include "shbake/mesh/scene.h"
#include "process.h"
#include "test_util.h"
#include "fixtures.h"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace shbake;

namespace {

// Running the binary and the validator (process.h).
using Result = shbake::test::RunResult;
using shbake::test::readFile;

Result cli(const std::vector<std::string>& args) { return shbake::test::runShbake(args); }

// The Khronos validator over `files`: every one must have 0 errors.
void expectValid(const std::vector<std::string>& files) {
    std::vector<std::string> args{"node", SHBAKE_VALIDATE};
    args.insert(args.end(), files.begin(), files.end());
    shbake::test::RunOptions options;
    options.memoryCapMiB = 0;  // V8 reserves address space by the gigabyte
    const Result r = shbake::test::runProgram("/usr/bin/env", args, options);
    EXPECT_EQ(r.status, 0) << "glTF validator:\n" << r;
}

const std::string kSuzanne = SHBAKE_SAMPLES "/suzanne-draco.glb";

using shbake::fixtures::base64;

// A scene for instancing and selection: a ground quad (node "ground"), and
// one box mesh drawn by two nodes ("box.a" over the ground, "box.b" beside
// it), a textured material (external PNG), an animation of box.b, an
// external .bin buffer. Returns the .gltf path.
std::string writeBoxScene(const std::string& dir) {
    std::vector<float> f;
    std::vector<uint16_t> idx;
    // Ground: y = 0, [-4, 4]², 3×3 vertices, normal +y.
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) f.insert(f.end(), {-4.0f + 4 * j, 0, -4.0f + 4 * i});
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
            const uint16_t a = uint16_t(i * 3 + j), b = uint16_t(a + 1), c = uint16_t(a + 3), d = uint16_t(a + 4);
            idx.insert(idx.end(), {a, c, b, b, c, d});  // counter-clockwise seen from +y
        }
    const size_t groundVerts = 9, groundIdx = idx.size();
    // Box: unit cube [-0.5, 0.5]³, 8 shared corners (normals computed).
    for (int k = 0; k < 8; ++k) f.insert(f.end(), {k & 1 ? 0.5f : -0.5f, k & 2 ? 0.5f : -0.5f, k & 4 ? 0.5f : -0.5f});
    const uint16_t faces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                   {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
    for (auto& t : faces) idx.insert(idx.end(), {t[0], t[1], t[2]});
    std::vector<float> uv;
    for (size_t v = 0; v < groundVerts + 8; ++v) uv.insert(uv.end(), {0.25f * (v % 4), 0.25f * (v / 4 % 4)});
    const std::vector<float> times = {0, 1}, moves = {3, 0.5f, 0, 3, 1.5f, 0};

    std::vector<unsigned char> bin;
    auto add = [&](const void* p, size_t n) {
        while (bin.size() % 4) bin.push_back(0);
        const size_t at = bin.size();
        bin.insert(bin.end(), static_cast<const unsigned char*>(p), static_cast<const unsigned char*>(p) + n);
        return at;
    };
    const size_t oPos = add(f.data(), f.size() * 4), oIdx = add(idx.data(), idx.size() * 2), oUv = add(uv.data(), uv.size() * 4),
                 oT = add(times.data(), 8), oM = add(moves.data(), 24);
    while (bin.size() % 4) bin.push_back(0);
    std::ofstream(dir + "/box.bin", std::ios::binary).write(reinterpret_cast<const char*>(bin.data()), std::streamsize(bin.size()));

    const unsigned char px[2 * 2 * 3] = {200, 40, 40, 40, 200, 40, 40, 40, 200, 200, 200, 200};
    auto out = OIIO::ImageOutput::create(dir + "/albedo.png");
    if (!out || !out->open(dir + "/albedo.png", OIIO::ImageSpec(2, 2, 3, OIIO::TypeUInt8)) ||
        !out->write_image(OIIO::TypeUInt8, px) || !out->close())
        throw std::runtime_error("cannot write albedo.png");

    auto primitive = [](int position, int indices, int uvs) {
        json p;
        p["attributes"] = {{"POSITION", position}, {"TEXCOORD_0", uvs}};
        p["indices"] = indices;
        p["material"] = 0;
        return p;
    };
    json meshes = json::array();
    meshes.push_back({{"name", "ground"}, {"primitives", json::array({primitive(0, 2, 4)})}});
    meshes.push_back({{"name", "box"}, {"primitives", json::array({primitive(1, 3, 5)})}});
    json g = {
        {"asset", {{"version", "2.0"}, {"generator", "shbake prt_cli_test"}, {"extras", {{"keep", "me"}}}}},
        {"buffers", {{{"byteLength", bin.size()}, {"uri", "box.bin"}}}},
        {"bufferViews",
         {{{"buffer", 0}, {"byteOffset", oPos}, {"byteLength", f.size() * 4}, {"byteStride", 12}, {"target", 34962}},
          {{"buffer", 0}, {"byteOffset", oIdx}, {"byteLength", idx.size() * 2}, {"target", 34963}},
          {{"buffer", 0}, {"byteOffset", oUv}, {"byteLength", uv.size() * 4}, {"byteStride", 8}, {"target", 34962}},
          {{"buffer", 0}, {"byteOffset", oT}, {"byteLength", 8}},
          {{"buffer", 0}, {"byteOffset", oM}, {"byteLength", 24}}}},
        {"accessors",
         {{{"bufferView", 0}, {"componentType", 5126}, {"count", groundVerts}, {"type", "VEC3"}, {"min", {-4, 0, -4}}, {"max", {4, 0, 4}}},
          {{"bufferView", 0}, {"byteOffset", groundVerts * 12}, {"componentType", 5126}, {"count", 8}, {"type", "VEC3"},
           {"min", {-0.5, -0.5, -0.5}}, {"max", {0.5, 0.5, 0.5}}},
          {{"bufferView", 1}, {"componentType", 5123}, {"count", groundIdx}, {"type", "SCALAR"}},
          {{"bufferView", 1}, {"byteOffset", groundIdx * 2}, {"componentType", 5123}, {"count", 36}, {"type", "SCALAR"}},
          {{"bufferView", 2}, {"componentType", 5126}, {"count", groundVerts}, {"type", "VEC2"}},
          {{"bufferView", 2}, {"byteOffset", groundVerts * 8}, {"componentType", 5126}, {"count", 8}, {"type", "VEC2"}},
          {{"bufferView", 3}, {"componentType", 5126}, {"count", 2}, {"type", "SCALAR"}, {"min", {0}}, {"max", {1}}},
          {{"bufferView", 4}, {"componentType", 5126}, {"count", 2}, {"type", "VEC3"}}}},
        {"images", {{{"uri", "albedo.png"}}}},
        {"textures", {{{"source", 0}}}},
        {"materials", {{{"name", "painted"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"metallicFactor", 0}}}}}},
        {"meshes", meshes},
        {"nodes",
         {{{"name", "ground"}, {"mesh", 0}},
          {{"name", "box.a"}, {"mesh", 1}, {"translation", {0, 0.5, 0}}},
          {{"name", "box.b"}, {"mesh", 1}, {"translation", {3, 0.5, 0}}}}},
        {"animations", {{{"channels", {{{"sampler", 0}, {"target", {{"node", 2}, {"path", "translation"}}}}}},
                         {"samplers", {{{"input", 6}, {"output", 7}}}}}}},
        {"scenes", {{{"nodes", {0, 1, 2}}}}},
        {"scene", 0}};
    std::ofstream(dir + "/box.gltf") << g.dump(1);
    return dir + "/box.gltf";
}

// _PRT_* attribute names of each mesh primitive of a summary.
std::vector<std::set<std::string>> prtAttributes(const json& summary) {
    std::vector<std::set<std::string>> out;
    for (const json& m : summary["meshes"])
        for (const json& p : m["primitives"]) {
            std::set<std::string> names;
            for (const auto& [k, v] : p["attributes"].items())
                if (k.starts_with("_PRT_")) {
                    names.insert(k);
                    EXPECT_EQ(v, "VEC4 FLOAT") << k;
                }
            out.push_back(names);
        }
    return out;
}

}  // namespace

// The issue's acceptance test: the Draco Suzanne from samples/ bakes (lmax 4:
// 7 VEC4 attributes), loses its Draco extension, keeps its geometry exactly
// (the decoded positions are written as they are), and validates.
TEST(PrtCli, DracoSuzanneBakesRoundTripsAndValidates) {
    const std::string dir = test::tempDir("prt-suzanne");
    const Result r = cli({"prt", kSuzanne, "-o", dir + "/suzanne.glb", "--rays", "64"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_TRUE(r.out.empty()) << r;
    EXPECT_NE(r.err.find("shadowed transfer, lmax 4"), std::string::npos) << r;
    const json s = gltfSummary(dir + "/suzanne.glb", {});
    EXPECT_EQ(s["extensionsUsed"], json::array());
    EXPECT_EQ(s["extensionsRequired"], json::array());
    const json& p = s["meshes"][0]["primitives"][0];
    EXPECT_EQ(p["draco"], false);
    EXPECT_EQ(p["vertices"], 7503);
    EXPECT_EQ(p["triangles"], 14842);
    EXPECT_EQ(prtAttributes(s)[0].size(), 7u);
    EXPECT_EQ(s["shbake"]["mode"], "shadowed");
    EXPECT_EQ(s["shbake"]["includesOneOverPi"], true);
    EXPECT_EQ(s["shbake"]["includesAlbedo"], false);
    EXPECT_EQ(s["shbake"]["rays"], 64);
    EXPECT_EQ(p["transfer"]["settings"]["lmax"], 4);
    const Scene in = loadScene(kSuzanne, {}), out = loadScene(dir + "/suzanne.glb", {});
    ASSERT_EQ(out.primitives.size(), 1u);
    EXPECT_EQ(out.primitives[0].positions, in.primitives[0].positions);
    EXPECT_EQ(out.primitives[0].normals, in.primitives[0].normals);
    EXPECT_EQ(out.primitives[0].triangles, in.primitives[0].triangles);

    // info shows the transfer attributes and settings.
    const Result info = cli({"info", dir + "/suzanne.glb"});
    ASSERT_EQ(info.status, 0) << info;
    EXPECT_NE(info.out.find("_PRT_6: VEC4 FLOAT"), std::string::npos) << info;
    EXPECT_NE(info.out.find("includesOneOverPi: true"), std::string::npos) << info;

    // .gltf output, interreflected (RGB: 21 attributes), unshadowed at lmax 8
    // (81 coefficients: 21 attributes).
    ASSERT_EQ(cli({"-q", "prt", kSuzanne, "-o", dir + "/rgb.gltf", "--transfer", "interreflected", "--rays", "32"}).status, 0);
    EXPECT_EQ(prtAttributes(gltfSummary(dir + "/rgb.gltf", {}))[0].size(), 21u);
    ASSERT_EQ(cli({"-q", "prt", kSuzanne, "-o", dir + "/l8.glb", "--transfer", "unshadowed", "--lmax", "8"}).status, 0);
    EXPECT_EQ(prtAttributes(gltfSummary(dir + "/l8.glb", {}))[0].size(), 21u);
    // Baking a baked file replaces its transfer.
    ASSERT_EQ(cli({"-q", "prt", dir + "/rgb.gltf", "-o", dir + "/rebaked.glb", "--lmax", "2", "--rays", "16"}).status, 0);
    EXPECT_EQ(prtAttributes(gltfSummary(dir + "/rebaked.glb", {}))[0].size(), 3u);
    expectValid({dir + "/suzanne.glb", dir + "/rgb.gltf", dir + "/l8.glb", dir + "/rebaked.glb"});
}

// SPEC §4: the same inputs and options give the same bytes for any --threads.
TEST(PrtCli, BitIdenticalOutputForAnyThreadCount) {
    const std::string dir = test::tempDir("prt-threads");
    for (const std::string mode : {"shadowed", "interreflected"}) {
        std::vector<std::string> files;
        for (const std::string threads : {"1", "2", "8"}) {
            files.push_back(dir + "/" + mode + "-" + threads + ".glb");
            const Result r = cli({"--threads", threads, "-q", "prt", kSuzanne, "-o", files.back(), "--transfer", mode,
                                     "--rays", "48", "--lmax", "2"});
            ASSERT_EQ(r.status, 0) << r;
        }
        const std::string first = readFile(files[0]);
        ASSERT_GT(first.size(), 100000u);
        EXPECT_TRUE(readFile(files[1]) == first) << mode << ": --threads 2 differs from --threads 1";
        EXPECT_TRUE(readFile(files[2]) == first) << mode << ": --threads 8 differs from --threads 1";
    }
}

// One box mesh drawn by two nodes gets one copy per node, with different
// transfer (box.a stands on the ground, box.b beside it); everything else
// survives: materials, textures (the external PNG embedded), UVs, the
// animation, asset extras; the external buffer becomes the GLB's BIN chunk.
TEST(PrtCli, InstancesGetTheirOwnMeshAndEverythingElseIsKept) {
    const std::string dir = test::tempDir("prt-instances");
    const std::string in = writeBoxScene(dir);
    expectValid({in});
    for (const std::string& out : std::vector<std::string>{dir + "/out.glb", dir + "/out.gltf"}) {
        const Result r = cli({"prt", in, "-o", out, "--transfer", "interreflected", "--rays", "64", "--lmax", "2"});
        ASSERT_EQ(r.status, 0) << r;
        EXPECT_NE(r.err.find("bounce 1: added energy"), std::string::npos) << r;
        const json s = gltfSummary(out, {});
        ASSERT_EQ(s["meshes"].size(), 3u);
        EXPECT_EQ(s["animations"], 1);
        EXPECT_EQ(s["materials"], 1);
        EXPECT_EQ(s["images"], 1);
        for (const auto& names : prtAttributes(s)) EXPECT_EQ(names.size(), 9u);  // RGB, 3 VEC4 per channel
        const json doc = json::parse(out.ends_with(".gltf") ? readFile(out) : [&] {
            const std::string b = readFile(out);
            uint32_t n;
            std::memcpy(&n, b.data() + 12, 4);
            return b.substr(20, n);
        }());
        EXPECT_EQ(doc["nodes"][1]["mesh"], 1);
        EXPECT_EQ(doc["nodes"][2]["mesh"], 2);
        EXPECT_EQ(doc["meshes"][2]["name"], "box");
        EXPECT_EQ(doc["asset"]["extras"]["keep"], "me");
        EXPECT_EQ(doc["buffers"].size(), 1u);
        EXPECT_FALSE(doc["images"][0].contains("uri") && !doc["images"][0]["uri"].get<std::string>().starts_with("data:"));
        // The two boxes' transfer differs: box.a's bottom touches the ground.
        const json& a = doc["meshes"][1]["primitives"][0]["attributes"];
        const json& b = doc["meshes"][2]["primitives"][0]["attributes"];
        EXPECT_NE(a["_PRT_0"], b["_PRT_0"]);
        EXPECT_EQ(a["POSITION"], b["POSITION"]);  // shared accessors
    }
    // The output stands alone: moved elsewhere it still loads and validates.
    fs::create_directories(dir + "/elsewhere");
    fs::copy_file(dir + "/out.gltf", dir + "/elsewhere/out.gltf");
    EXPECT_NO_THROW(loadScene(dir + "/elsewhere/out.gltf", {}));
    expectValid({dir + "/out.glb", dir + "/out.gltf", dir + "/elsewhere/out.gltf"});
}

// --receivers chooses who gets transfer, --blockers who casts shadows: with
// the ground the only blocker, nothing occludes the ground's own upward
// hemisphere, so its T00 is Y00 exactly (every cosine-weighted ray escapes,
// and the estimator is then the mean of Y00 over the rays).
TEST(PrtCli, ReceiversAndBlockersSelectNodes) {
    const std::string dir = test::tempDir("prt-select");
    const std::string in = writeBoxScene(dir);
    ASSERT_EQ(cli({"-q", "prt", in, "-o", dir + "/ground.glb", "--receivers", "ground", "--lmax", "2"}).status, 0);
    json s = gltfSummary(dir + "/ground.glb", {});
    std::vector<std::set<std::string>> attrs = prtAttributes(s);
    ASSERT_EQ(attrs.size(), 2u);  // one box mesh, not baked: no copy
    EXPECT_EQ(attrs[0].size(), 3u);
    EXPECT_EQ(attrs[1].size(), 0u);
    ASSERT_EQ(cli({"-q", "prt", in, "-o", dir + "/boxes.glb", "--receivers", "box.*", "--lmax", "2"}).status, 0);
    attrs = prtAttributes(gltfSummary(dir + "/boxes.glb", {}));
    ASSERT_EQ(attrs.size(), 3u);
    EXPECT_EQ(attrs[0].size(), 0u);
    EXPECT_EQ(attrs[1].size(), 3u);
    EXPECT_EQ(attrs[2].size(), 3u);

    ASSERT_EQ(cli({"-q", "prt", in, "-o", dir + "/open.glb", "--receivers", "ground", "--blockers", "ground", "--lmax", "0"}).status, 0);
    const Scene open = loadScene(dir + "/open.glb", {});
    ASSERT_EQ(cli({"-q", "prt", in, "-o", dir + "/shadow.glb", "--receivers", "ground", "--lmax", "0"}).status, 0);
    // Read back the ground's _PRT_0 x component through the summary's accessor.
    auto t00 = [&](const std::string& file) {
        const GltfDocument d(file, {});
        std::vector<float> out;
        const std::string b = readFile(file);
        uint32_t n;
        std::memcpy(&n, b.data() + 12, 4);
        const json doc = json::parse(b.substr(20, n));
        const json& acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["_PRT_0"].get<int>()];
        const json& view = doc["bufferViews"][acc["bufferView"].get<int>()];
        const size_t bin = 20 + n + 8 + view.value("byteOffset", size_t(0));
        for (int v = 0; v < acc["count"].get<int>(); ++v) {
            float x;
            std::memcpy(&x, b.data() + bin + v * 16, 4);
            out.push_back(x);
        }
        return out;
    };
    const std::vector<float> unblocked = t00(dir + "/open.glb"), blocked = t00(dir + "/shadow.glb");
    ASSERT_EQ(unblocked.size(), 9u);
    for (float x : unblocked) EXPECT_NEAR(x, 0.282094791773878, 1e-6);
    // The centre vertex is under box.a: most of its sky is gone.
    EXPECT_LT(blocked[4], 0.2 * 0.282094791773878);
    expectValid({dir + "/ground.glb", dir + "/boxes.glb", dir + "/open.glb", dir + "/shadow.glb"});
}

// SPEC §4: one-line errors naming the file, exit 1, and no output; usage
// errors exit 2.
TEST(PrtCli, BadInputAndUsage) {
    const std::string dir = test::tempDir("prt-errors");
    Result r = cli({"prt", kSuzanne});
    EXPECT_EQ(r.status, 2) << r;
    r = cli({"prt", kSuzanne, "-o", dir + "/out.obj"});
    EXPECT_EQ(r.status, 2) << r;
    r = cli({"prt", kSuzanne, "-o", dir + "/x.glb", "--lmax", "9"});
    EXPECT_EQ(r.status, 2) << r;
    r = cli({"prt", kSuzanne, "-o", dir + "/x.glb", "--transfer", "glossy"});
    EXPECT_EQ(r.status, 2) << r;
    // N|auto options, fractions and names (not the enums' numbers): a
    // one-line usage error, nothing written.
    for (const std::vector<std::string>& bad : std::vector<std::vector<std::string>>{
             {"--rays", "abc"}, {"--rays", "0"}, {"--rays", "auto5"}, {"--lmax", "Auto"}, {"--lmax", "-1"},
             {"--tolerance", "-1"}, {"--max-error", "two"}, {"--transfer", "2"}, {"--sequence", "0"}}) {
        std::vector<std::string> args = {"prt", kSuzanne, "-o", dir + "/x.glb"};
        args.insert(args.end(), bad.begin(), bad.end());
        r = cli(args);
        EXPECT_EQ(r.status, 2) << bad[0] << " " << bad[1] << "\n" << r;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r;
        EXPECT_NE(r.err.find(bad[0] + ": "), std::string::npos) << r;
    }
    EXPECT_FALSE(fs::exists(dir + "/x.glb"));

    fs::copy_file(kSuzanne, dir + "/in.glb");
    const std::string before = readFile(dir + "/in.glb");
    r = cli({"prt", dir + "/in.glb", "-o", dir + "/in.glb"});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_EQ(readFile(dir + "/in.glb"), before);

    std::string cut = before.substr(0, before.size() / 2);
    std::ofstream(dir + "/cut.glb", std::ios::binary) << cut;
    r = cli({"prt", dir + "/cut.glb", "-o", dir + "/out.glb"});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r;
    EXPECT_NE(r.err.find(dir + "/cut.glb: truncated GLB"), std::string::npos) << r;
    EXPECT_FALSE(fs::exists(dir + "/out.glb"));

    r = cli({"prt", kSuzanne, "-o", dir + "/nodes.glb", "--receivers", "nothing-is-called-this"});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_FALSE(fs::exists(dir + "/nodes.glb"));

    // URIs leaving the input's folder.
    const std::string box = writeBoxScene(dir);
    fs::create_directories(dir + "/sub");
    std::string text = readFile(box);
    text.replace(text.find("\"box.bin\""), 9, "\"../box.bin\"");
    std::ofstream(dir + "/sub/escape.gltf") << text;
    std::filesystem::copy_file(dir + "/albedo.png", dir + "/sub/albedo.png");
    r = cli({"prt", dir + "/sub/escape.gltf", "-o", dir + "/escape.glb"});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_NE(r.err.find("leaves the input's folder"), std::string::npos) << r;
    r = cli({"-q", "prt", dir + "/sub/escape.gltf", "-o", dir + "/escape.glb", "--allow-external-uris"});
    EXPECT_EQ(r.status, 0) << r;
    expectValid({dir + "/escape.glb"});
}

// ---------------------------------------------------------------------------
// --rays auto, --lmax auto, --max-error (issue 6)

namespace {

// The one receiving primitive's transfer as the file stores it.
PrimitiveTransfer bakedTransfer(const std::string& file) {
    const GltfDocument doc(file, {});
    const std::vector<PrimitiveTransfer> t = gltfTransfer(doc, loadScene(doc, {}));
    if (t.size() != 1 || !t[0].present()) throw std::runtime_error(file + ": no transfer");
    return t[0];
}

// The relative standard error of bake `a` from a replicate `b`, computed
// here (not by the library): RMS of (a − b)/√2 over every value, divided by
// the RMS of a.
double replicateError(const std::vector<float>& a, const std::vector<float>& b) {
    EXPECT_EQ(a.size(), b.size());
    double d2 = 0, a2 = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        const double d = (double(a[i]) - b[i]) / std::sqrt(2.0);
        d2 += d * d, a2 += double(a[i]) * a[i];
    }
    return std::sqrt(d2 / a2);
}

// The truncation error at lmax L of lmax-`lmax` coefficients, computed
// here: √(Σ dropped² / Σ all²) over every vertex and channel.
double truncationError(const std::vector<float>& coeffs, int lmax, int L) {
    const std::size_t n = std::size_t((lmax + 1) * (lmax + 1)), kept = std::size_t((L + 1) * (L + 1));
    double dropped = 0, all = 0;
    for (std::size_t i = 0; i < coeffs.size(); ++i) {
        const double x2 = double(coeffs[i]) * coeffs[i];
        all += x2;
        if (i % n >= kept) dropped += x2;
    }
    return std::sqrt(dropped / all);
}

}  // namespace

// --rays auto picks the fewest of 16, 32, 64, … whose replicate standard
// error meets --tolerance. The choice is checked from independent runs with
// fixed --rays: the chosen count and its replicate seed (hashSeed(seed, 1),
// as the library's replicate) give a standard error, computed here, within
// the tolerance, and half the rays do not. At lmax 2 Suzanne needs 64 rays
// for 5% (16: ~12%, 32: ~7%, 64: ~3.6%): both sides are well clear of it.
TEST(PrtCli, RaysAutoMeetsTheToleranceAndHalfTheRaysDoNot) {
    const std::string dir = test::tempDir("prt-rays-auto");
    const double tolerance = 0.05;
    const Result r = cli({"prt", kSuzanne, "-o", dir + "/auto.glb", "--rays", "auto", "--tolerance", "5%", "--lmax", "2"});
    ASSERT_EQ(r.status, 0) << r;
    const json meta = gltfSummary(dir + "/auto.glb", {})["shbake"];
    ASSERT_EQ(meta["rays_auto"], true) << meta.dump(1);
    const int rays = meta["rays"].get<int>();
    const double recorded = meta["standard_error"].get<double>();
    EXPECT_NE(r.err.find("rays auto: " + std::to_string(rays) + " rays, standard error "), std::string::npos) << r;
    EXPECT_NE(r.err.find(" (tried 16: "), std::string::npos) << r;
    ASSERT_GE(rays, 32);  // else no cheaper count was tried
    const json& tried = meta["rays_tried"];
    ASSERT_GE(tried.size(), 2u);
    EXPECT_EQ(tried.back()["rays"], rays);
    EXPECT_EQ(tried.back()["standard_error"].get<double>(), recorded);
    EXPECT_EQ(tried[tried.size() - 2]["rays"], rays / 2);
    EXPECT_LE(recorded, tolerance);
    EXPECT_GT(tried[tried.size() - 2]["standard_error"].get<double>(), tolerance);

    auto bake = [&](int n, std::uint64_t seed) {
        const std::string out = dir + "/" + std::to_string(n) + "-" + std::to_string(seed) + ".glb";
        const Result b = cli({"-q", "prt", kSuzanne, "-o", out, "--rays", std::to_string(n), "--lmax", "2", "--seed", std::to_string(seed)});
        EXPECT_EQ(b.status, 0) << b;
        return bakedTransfer(out).coeffs;
    };
    const std::uint64_t replicateSeed = hashSeed(0, 1);
    const std::vector<float> chosen = bake(rays, 0);
    EXPECT_EQ(bakedTransfer(dir + "/auto.glb").coeffs, chosen);  // the auto bake is the fixed-count bake
    const double atChosen = replicateError(chosen, bake(rays, replicateSeed));
    const double atHalf = replicateError(bake(rays / 2, 0), bake(rays / 2, replicateSeed));
    std::printf("rays auto, tolerance 5%%: %d rays, standard error %.4g (recorded %.4g); %d rays: %.4g\n", rays, atChosen,
                recorded, rays / 2, atHalf);
    EXPECT_LE(atChosen, tolerance);
    EXPECT_GT(atHalf, tolerance);
    EXPECT_NEAR(atChosen, recorded, 1e-6 * recorded);  // the same estimator on the same bakes
}

// The gate both ways: --max-error below the bake's standard error exits 3
// with one line naming the measured error and the limit, and writes
// nothing; above it, exit 0, the file, and the error in its metadata.
// 64 rays at lmax 2 measure ~3.6% (see above). Unshadowed transfer has no
// Monte Carlo error and passes even --max-error 0.
TEST(PrtCli, MaxErrorGateExitsThreeAndWritesNothingOrPasses) {
    const std::string dir = test::tempDir("prt-max-error");
    const std::vector<std::string> bake = {"prt", kSuzanne, "--rays", "64", "--lmax", "2", "--max-error"};
    auto with = [&](std::vector<std::string> args, const std::string& limit, const std::string& out) {
        args.push_back(limit);
        args.insert(args.end(), {"-o", out});
        return cli(args);
    };
    Result r = with(bake, "1%", dir + "/strict.glb");
    EXPECT_EQ(r.status, 3) << r;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r;
    const std::regex failure(R"(^shbake prt: max-error: standard error ([0-9.]+)% > 1% \(.*\): FAILURE\n$)");
    std::smatch m;
    ASSERT_TRUE(std::regex_match(r.err, m, failure)) << r;
    const double measured = std::stod(m[1]) / 100;
    EXPECT_GT(measured, 0.01);
    EXPECT_FALSE(fs::exists(dir + "/strict.glb"));
    EXPECT_TRUE(fs::is_empty(dir)) << "a temporary file was left behind";

    r = with(bake, "0.2", dir + "/loose.glb");
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_NE(r.err.find("% <= 20% ("), std::string::npos) << r;
    EXPECT_NE(r.err.find("): PASS\n"), std::string::npos) << r;
    ASSERT_TRUE(fs::exists(dir + "/loose.glb"));
    const json meta = gltfSummary(dir + "/loose.glb", {})["shbake"];
    EXPECT_EQ(meta["max_error"], 0.2);
    EXPECT_NEAR(meta["standard_error"].get<double>(), measured, 1e-4);  // the same bake, printed to 3 digits
    EXPECT_FALSE(meta.contains("rays_auto"));
    std::printf("max-error: 64 rays at lmax 2 measure %.4g\n", meta["standard_error"].get<double>());

    r = cli({"prt", kSuzanne, "--transfer", "unshadowed", "--max-error", "0", "-o", dir + "/closed.glb"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_NE(r.err.find("max-error: standard error 0% <= 0% (relative RMS of the transfer, closed form"), std::string::npos) << r;
    EXPECT_EQ(gltfSummary(dir + "/closed.glb", {})["shbake"]["standard_error"], 0.0);
    expectValid({dir + "/loose.glb", dir + "/closed.glb"});
}

// --lmax auto on unshadowed transfer against the closed form: band l of
// (1/π) Â_l Y_lm(n) holds energy ∝ (2l+1) Â_l² at every normal, so the
// truncation error at L is √(Σ_{l>L} (2l+1) Â_l² / Σ_{l≤8}) with
// Â = π, 2π/3, π/4, 0, −π/24, 0, π/64, 0, −π/128: 79.0%, 35.3%, 8.63%,
// 8.63%, 3.98%, … Tolerance 10% keeps lmax 2 (lmax 1: 35.3%), 5% lmax 4
// (lmax 3: 8.63%). The file holds the lmax 8 closed form truncated.
TEST(PrtCli, LmaxAutoOnUnshadowedTransferIsTheClampedCosineTail) {
    const std::string dir = test::tempDir("prt-lmax-auto-closed");
    const double pi = 3.14159265358979323846;
    const double A[9] = {pi, 2 * pi / 3, pi / 4, 0, -pi / 24, 0, pi / 64, 0, -pi / 128};
    auto tail = [&](int L) {
        double t = 0, all = 0;
        for (int l = 0; l <= 8; ++l) all += (2 * l + 1) * A[l] * A[l], t += l > L ? (2 * l + 1) * A[l] * A[l] : 0;
        return std::sqrt(t / all);
    };
    ASSERT_EQ(cli({"-q", "prt", kSuzanne, "--transfer", "unshadowed", "--lmax", "8", "-o", dir + "/l8.glb"}).status, 0);
    const std::vector<float> full = bakedTransfer(dir + "/l8.glb").coeffs;
    for (const auto& [tolerance, expected] : std::vector<std::pair<std::string, int>>{{"0.1", 2}, {"5%", 4}}) {
        const std::string out = dir + "/auto-" + std::to_string(expected) + ".glb";
        const Result r = cli({"prt", kSuzanne, "--transfer", "unshadowed", "--lmax", "auto", "--tolerance", tolerance, "-o", out});
        ASSERT_EQ(r.status, 0) << r;
        const json meta = gltfSummary(out, {})["shbake"];
        const json& chosen = meta["lmax_auto"];  // the one lmax_auto shape of every output (quality.h)
        const int L = meta["lmax"].get<int>();
        EXPECT_EQ(chosen["lmax"], L);
        std::printf("lmax auto, unshadowed, tolerance %s: lmax %d, truncation error %.4g; lmax %d: %.4g\n", tolerance.c_str(), L,
                    chosen["error"].get<double>(), L - 1, tail(L - 1));
        EXPECT_EQ(L, expected) << r;
        EXPECT_NE(r.err.find("lmax auto: lmax " + std::to_string(L) + ", truncation error "), std::string::npos) << r;
        const double tol = tolerance.ends_with("%") ? std::stod(tolerance) / 100 : std::stod(tolerance);
        EXPECT_LE(tail(L), tol);
        EXPECT_GT(tail(L - 1), tol);
        ASSERT_EQ(chosen["tried"].size(), std::size_t(L + 1));
        for (int l = 0; l <= L; ++l) EXPECT_NEAR(chosen["tried"][l]["error"].get<double>(), tail(l), 1e-5) << l;  // float coefficients
        const PrimitiveTransfer t = bakedTransfer(out);
        ASSERT_EQ(t.lmax, L);
        const std::size_t n = std::size_t((L + 1) * (L + 1));
        ASSERT_EQ(t.coeffs.size() * 81, full.size() * n);
        for (std::size_t v = 0; v < t.coeffs.size() / n; ++v)
            for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(t.coeffs[v * n + i], full[v * 81 + i]) << v << " " << i;
    }
}

// --lmax auto on a shadowed bake: the choice is checked on an independent
// lmax 8 bake with the same rays and seed (the same directions), the
// truncation error computed here: the chosen L meets the tolerance and L − 1
// does not; and the auto file holds that bake's first (L+1)² coefficients:
// it was truncated, not baked again. Monte Carlo noise spreads over every
// band, so at 256 rays 19% keeps four bands.
TEST(PrtCli, LmaxAutoOnShadowedTransferMeetsTheToleranceAndOneLessDoesNot) {
    const std::string dir = test::tempDir("prt-lmax-auto");
    // Between lmax 3's 16.7% and lmax 2's 20.9% (seed 0): the choice is 3.
    const double tolerance = 0.19;
    ASSERT_EQ(cli({"-q", "prt", kSuzanne, "--rays", "256", "--lmax", "8", "-o", dir + "/l8.glb"}).status, 0);
    const Result r = cli({"prt", kSuzanne, "--rays", "256", "--lmax", "auto", "--tolerance", "0.19", "-o", dir + "/auto.glb"});
    ASSERT_EQ(r.status, 0) << r;
    const json meta = gltfSummary(dir + "/auto.glb", {})["shbake"];
    const int L = meta["lmax"].get<int>();
    EXPECT_EQ(meta["lmax_auto"]["lmax"], L);
    ASSERT_GE(L, 1);
    ASSERT_LT(L, 8);
    const std::vector<float> full = bakedTransfer(dir + "/l8.glb").coeffs;
    const double at = truncationError(full, 8, L), below = truncationError(full, 8, L - 1);
    std::printf("lmax auto, shadowed 256 rays, tolerance 19%%: lmax %d, truncation error %.4g; lmax %d: %.4g\n", L, at, L - 1, below);
    EXPECT_LE(at, tolerance);
    EXPECT_GT(below, tolerance);
    EXPECT_NEAR(meta["lmax_auto"]["error"].get<double>(), at, 1e-9);
    EXPECT_NE(r.err.find("lmax auto: lmax " + std::to_string(L) + ", truncation error "), std::string::npos) << r;
    const PrimitiveTransfer t = bakedTransfer(dir + "/auto.glb");
    ASSERT_EQ(t.lmax, L);
    const std::size_t n = std::size_t((L + 1) * (L + 1));
    ASSERT_EQ(t.coeffs.size() * 81, full.size() * n);
    for (std::size_t v = 0; v < t.coeffs.size() / n; ++v)
        for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(t.coeffs[v * n + i], full[v * 81 + i]) << v << " " << i;
    expectValid({dir + "/auto.glb"});
}

// Points and lines are skipped with a warning; degenerate triangles counted.
TEST(PrtCli, WarnsAboutSkippedPrimitivesAndDegenerateTriangles) {
    const std::string dir = test::tempDir("prt-warnings");
    std::vector<float> p = {0, 0, 0, 1, 0, 0, 0, 0, -1, 1, 0, 0};
    std::vector<uint16_t> idx = {0, 1, 2, 0, 1, 3};  // the second is degenerate (collinear)
    std::vector<unsigned char> bin(reinterpret_cast<unsigned char*>(p.data()), reinterpret_cast<unsigned char*>(p.data() + p.size()));
    bin.insert(bin.end(), reinterpret_cast<unsigned char*>(idx.data()), reinterpret_cast<unsigned char*>(idx.data() + idx.size()));
    json g = {{"asset", {{"version", "2.0"}}},
              {"buffers", {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}}},
              {"bufferViews", {{{"buffer", 0}, {"byteLength", 48}, {"target", 34962}}, {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 12}, {"target", 34963}}}},
              {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}, {"min", {0, 0, -1}}, {"max", {1, 0, 0}}},
                             {{"bufferView", 1}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}},
              {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}, {{"attributes", {{"POSITION", 0}}}, {"mode", 0}}}}}}},
              {"nodes", {{{"mesh", 0}}}},
              {"scenes", {{{"nodes", {0}}}}}};
    std::ofstream(dir + "/w.gltf") << g.dump();
    const Result r = cli({"prt", dir + "/w.gltf", "-o", dir + "/w.glb", "--rays", "16"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_NE(r.err.find("points, not triangles: skipped"), std::string::npos) << r;
    EXPECT_NE(r.err.find("skipped 1 degenerate triangles"), std::string::npos) << r;
    expectValid({dir + "/w.glb"});
}

// Every long option of `shbake prt --help` is documented with .Fl in
// shbake-prt(1)'s OPTIONS, and the page has EXIT STATUS, CONVENTIONS and
// EXAMPLES sections.
// A GLB's JSON and BIN chunks (glTF 2.0 §4.4), for reading what prt wrote.
struct Glb {
    json doc;
    std::string bin;
};
Glb readGlb(const std::string& path) {
    const std::string bytes = readFile(path);
    auto u32 = [&](std::size_t at) {
        std::uint32_t v;
        std::memcpy(&v, bytes.data() + at, 4);
        return v;
    };
    Glb g;
    const std::uint32_t jsonLength = u32(12);
    g.doc = json::parse(bytes.substr(20, jsonLength));
    if (20 + jsonLength + 8 <= bytes.size()) g.bin = bytes.substr(20 + jsonLength + 8, u32(20 + jsonLength));
    return g;
}

// The bytes of accessor `index` (tightly packed, as prt writes them).
std::string accessorBytes(const Glb& g, int index, std::size_t elementSize) {
    const json& a = g.doc["accessors"][index];
    const json& v = g.doc["bufferViews"][a["bufferView"].get<int>()];
    return g.bin.substr(v["byteOffset"].get<std::size_t>() + a.value("byteOffset", std::size_t(0)),
                        a["count"].get<std::size_t>() * elementSize);
}

// The sample Suzanne with its material's roughness and metallic factors set
// (its own material, roughness 1 and metallic 0, stays diffuse under
// --brdf material), written as a GLB in `dir`.
std::string suzanneWith(const std::string& dir, double roughness, double metallic) {
    Glb g = readGlb(kSuzanne);
    g.doc["materials"][0]["pbrMetallicRoughness"] = {{"roughnessFactor", roughness}, {"metallicFactor", metallic}};
    std::string j = g.doc.dump();
    while (j.size() % 4) j += ' ';
    auto u32 = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
    const std::string out = dir + "/suzanne-r" + std::to_string(roughness) + "-m" + std::to_string(metallic) + ".glb";
    std::ofstream(out, std::ios::binary) << "glTF" << u32(2) << u32(std::uint32_t(12 + 8 + j.size() + 8 + g.bin.size())) << u32(std::uint32_t(j.size()))
                                         << "JSON" << j << u32(std::uint32_t(g.bin.size())) << std::string("BIN\0", 4) << g.bin;
    return out;
}

// Issue 15, storage: --brdf material bakes an n×n matrix per vertex into a
// SCALAR accessor that extras.shbake.matrices names (float32, or binary16
// with --precision half), vertex-major and row-major; the metadata states
// the equation and the factors; the validator reports 0 errors. The half
// matrices are the float ones rounded: |Δ| ≤ 2^-11 |x| + 2^-24 (binary16's
// half-ulp and its smallest subnormal step).
TEST(PrtCli, GlossyMatricesInABufferValidateAndRoundTrip) {
    const std::string dir = test::tempDir("prt-glossy");
    const std::string metal = suzanneWith(dir, 0.5, 1.0);
    const Result r = cli({"prt", metal, "-o", dir + "/g.glb", "--brdf", "material", "--lmax", "2", "--rays", "32"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_NE(r.err.find("glossy shadowed transfer (--brdf material), lmax 2"), std::string::npos) << r;
    EXPECT_NE(r.err.find("9x9 matrices, " + std::to_string(7503 * 81 * 4) + " bytes"), std::string::npos) << r;
    ASSERT_EQ(cli({"-q", "prt", metal, "-o", dir + "/h.glb", "--brdf", "material", "--lmax", "2", "--rays", "32",
                   "--precision", "half"}).status, 0);
    ASSERT_EQ(cli({"-q", "prt", kSuzanne, "-o", dir + "/u.gltf", "--brdf", "phong=40", "--transfer", "unshadowed"}).status, 0);
    // Roughness 1 with metallic 0 (Suzanne's own material) stays diffuse transfer vectors: the lambert bake, byte for byte.
    const Result d = cli({"prt", kSuzanne, "-o", dir + "/d.glb", "--brdf", "material", "--lmax", "2", "--rays", "32"});
    ASSERT_EQ(d.status, 0) << d;
    EXPECT_NE(d.err.find("every receiver has roughness 1 and metallic 0"), std::string::npos) << d;
    ASSERT_EQ(cli({"-q", "prt", kSuzanne, "-o", dir + "/l.glb", "--lmax", "2", "--rays", "32"}).status, 0);
    EXPECT_EQ(readFile(dir + "/d.glb"), readFile(dir + "/l.glb"));
    const Glb g = readGlb(dir + "/g.glb"), h = readGlb(dir + "/h.glb");
    const json& c = g.doc["meshes"][0]["primitives"][0]["extras"]["shbake"];
    EXPECT_EQ(c["schema"], "shbake-prt/1");
    EXPECT_EQ(c["encoding"], "glossy-matrices");
    EXPECT_EQ(c["lmax"], 2);
    EXPECT_EQ(c["precision"], "float");
    EXPECT_EQ(c["includesAlbedo"], false);
    EXPECT_EQ(c["includesFresnel"], false);
    EXPECT_EQ(c["brdf"]["model"], "material");
    EXPECT_EQ(c["brdf"]["lobes"].size(), 3u);
    EXPECT_EQ(c["brdf"]["textures"]["roughnessTable"]["nodes"], 17);  // brdf_table.h: applied by evaluate
    EXPECT_NE(c["exitRadiance"].get<std::string>().find("R_p M_p L"), std::string::npos);
    const int ga = c["matrices"]["accessor"], ha = h.doc["meshes"][0]["primitives"][0]["extras"]["shbake"]["matrices"]["accessor"];
    EXPECT_EQ(g.doc["accessors"][ga]["componentType"], 5126);
    EXPECT_EQ(h.doc["accessors"][ha]["componentType"], 5123);
    EXPECT_EQ(g.doc["accessors"][ga]["count"], 7503 * 81);
    const std::string fb = accessorBytes(g, ga, 4), hb = accessorBytes(h, ha, 2);
    std::vector<float> f(7503 * 81);
    std::memcpy(f.data(), fb.data(), fb.size());
    int diagonalOnes = 0;
    for (std::size_t v = 0; v < 7503; ++v) {
        for (int i = 0; i < 9; ++i)
            for (int j = 0; j < i; ++j) ASSERT_EQ(f[v * 81 + i * 9 + j], f[v * 81 + j * 9 + i]) << "symmetric";
        diagonalOnes += f[v * 81] == 1.0f;
        ASSERT_LE(f[v * 81], 1.0f);  // M_00 = 1 - (blocked solid angle) / (4π)
        ASSERT_GE(f[v * 81], 0.5f);  // at most the hemisphere is blocked
    }
    EXPECT_GT(diagonalOnes, 100);  // vertices that see the whole sky
    EXPECT_LT(diagonalOnes, 7503);  // and vertices that do not
    std::vector<float> hf(f.size());
    GlossyLayout half{2, false, true};
    decodeGlossyMatrices(half, reinterpret_cast<const unsigned char*>(hb.data()), 7503, hf);
    for (std::size_t k = 0; k < f.size(); ++k) ASSERT_NEAR(hf[k], f[k], std::ldexp(std::abs(f[k]), -11) + std::ldexp(1.0, -24)) << k;
    const json u = json::parse(readFile(dir + "/u.gltf"));
    EXPECT_EQ(u["meshes"][0]["primitives"][0]["extras"]["shbake"]["matrices"], "identity");
    // Interreflected (a dielectric: its diffuse albedo bounces): three matrices a vertex, R, G, B.
    const Result ir = cli({"prt", suzanneWith(dir, 0.5, 0.0), "-o", dir + "/i.glb", "--brdf", "material", "--lmax", "2",
                           "--rays", "16", "--transfer", "interreflected"});
    ASSERT_EQ(ir.status, 0) << ir;
    EXPECT_NE(ir.err.find("glossy interreflected transfer"), std::string::npos) << ir;
    const Glb gi = readGlb(dir + "/i.glb");
    const json& ci = gi.doc["meshes"][0]["primitives"][0]["extras"]["shbake"];
    EXPECT_EQ(ci["channels"], json({"R", "G", "B"}));
    EXPECT_EQ(gi.doc["accessors"][ci["matrices"]["accessor"].get<int>()]["count"], 7503 * 3 * 81);
    expectValid({dir + "/g.glb", dir + "/h.glb", dir + "/u.gltf", dir + "/i.glb"});
    // The bakes render, and `info` finds nothing stale (glossy primitives have no _PRT_ attributes).
    for (const char* baked : {"/g.glb", "/u.gltf", "/i.glb"}) {
        const Result e = cli({"-q", "evaluate", dir + baked, "--light", test::samplePath("sky.exr"), "--size", "24x24", "-o", dir + "/e.exr"});
        EXPECT_EQ(e.status, 0) << e;
        const Result i = cli({"info", dir + baked, "--json"});
        ASSERT_EQ(i.status, 0) << i;
        EXPECT_EQ(json::parse(i.out)["warnings"], json::array()) << i.out;
    }

    // Bad usage: exit 2, nothing written.
    for (const std::vector<std::string>& bad :
         {std::vector<std::string>{"--brdf", "phong=-1"}, {"--brdf", "velvet"}, {"--precision", "half"},
          {"--brdf", "material", "--precision", "double"}}) {
        std::vector<std::string> args{"prt", metal, "-o", dir + "/bad.glb"};
        args.insert(args.end(), bad.begin(), bad.end());
        const Result b = cli(args);
        EXPECT_EQ(b.status, 2) << b;
        EXPECT_FALSE(fs::exists(dir + "/bad.glb"));
    }
}

// Glossy bakes take --transfer auto, --rays auto and --max-error
// (glossy_quality.h): what they chose goes in the metadata as for diffuse
// bakes; a failed gate exits 3 and writes nothing.
TEST(PrtCli, GlossyAutoChoicesAndQualityGate) {
    const std::string dir = test::tempDir("prt-glossy-auto");
    Result r = cli({"prt", kSuzanne, "-o", dir + "/a.glb", "--brdf", "phong=20", "--lmax", "1", "--transfer", "auto", "--rays", "auto",
                    "--tolerance", "0.05", "--max-error", "0.06"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_NE(r.err.find("auto: shadowed: shadowing changes the matrices by"), std::string::npos) << r;
    EXPECT_NE(r.err.find("max-error: standard error"), std::string::npos) << r;
    const json c = readGlb(dir + "/a.glb").doc["meshes"][0]["primitives"][0]["extras"]["shbake"];
    EXPECT_EQ(c["mode"], "shadowed");
    EXPECT_EQ(c["autoReason"].get<std::string>().rfind("shadowed: ", 0), 0u) << c.dump();
    EXPECT_EQ(c["rays_auto"], true);
    const json& tried = c["rays_tried"];
    ASSERT_GE(tried.size(), 1u);
    EXPECT_EQ(c["rays"], tried.back()["rays"]);
    EXPECT_LE(c["standard_error"].get<double>(), 0.05);
    EXPECT_EQ(c["standard_error"], tried.back()["standard_error"]);
    EXPECT_EQ(c["max_error"], 0.06);
    // A tolerance above the shadowing change: unshadowed, nothing stored.
    r = cli({"-q", "prt", kSuzanne, "-o", dir + "/u.glb", "--brdf", "phong=20", "--lmax", "1", "--transfer", "auto", "--rays", "16",
             "--tolerance", "0.9"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_EQ(readGlb(dir + "/u.glb").doc["meshes"][0]["primitives"][0]["extras"]["shbake"]["matrices"], "identity");
    r = cli({"prt", kSuzanne, "-o", dir + "/f.glb", "--brdf", "phong=20", "--lmax", "1", "--rays", "16", "--max-error", "0.001"});
    EXPECT_EQ(r.status, 3) << r;
    EXPECT_NE(r.err.find("FAILURE"), std::string::npos) << r;
    EXPECT_FALSE(fs::exists(dir + "/f.glb"));
}

TEST(PrtCli, ManPageListsEveryOption) {
    const Result help = cli({"prt", "--help"});
    ASSERT_EQ(help.status, 0) << help;
    const std::string page = readFile(SHBAKE_MAN "/shbake-prt.1");
    ASSERT_FALSE(page.empty());
    for (const char* section : {".Sh OPTIONS", ".Sh CONVENTIONS", ".Sh EXIT STATUS", ".Sh EXAMPLES"})
        EXPECT_NE(page.find(section), std::string::npos) << section;
    std::istringstream lines(help.out);
    int options = 0;
    for (std::string line; std::getline(lines, line);) {
        const size_t at = line.find("--");
        if (at == std::string::npos || line.find_first_not_of(' ') != line.find('-')) continue;
        size_t end = at + 2;
        while (end < line.size() && (std::isalnum(static_cast<unsigned char>(line[end])) || line[end] == '-')) ++end;
        const std::string name = line.substr(at + 2, end - at - 2);
        ++options;
        EXPECT_NE(page.find("Fl \\-" + name), std::string::npos) << "--" << name << " is not in shbake-prt.1";
    }
    EXPECT_GE(options, 10) << help.out;
}

// Baking a baked file replaces the earlier bake instead of keeping it beside
// the new one: the _PRT_ accessors, glossy matrices and per-texel images of
// the first bake leave with their bufferViews and bytes, so a bake of a bake
// is the size of a bake of the original (diffuse, glossy, per texel, and
// from one to another), and baking again changes nothing more. What the
// file still uses stays: the boxes' transfer when only the ground is baked
// again (box.a's and box.b's meshes still read it), the animation's
// accessors, the albedo texture. Every output validates.
TEST(PrtCli, RebakingDropsTheEarlierBake) {
    const std::string dir = test::tempDir("prt-rebake");
    const std::string box = writeBoxScene(dir);
    const std::vector<std::string> diffuse{"--lmax", "2", "--rays", "16"}, glossy{"--brdf", "phong=32", "--lmax", "2", "--rays", "16"},
        texels{"--per-texel", "--texture-size", "16", "--lmax", "1", "--rays", "16"};
    std::vector<std::string> outputs;
    auto bake = [&](const std::string& in, const std::string& out, const std::vector<std::string>& options) {
        std::vector<std::string> args{"-q", "prt", in.find('/') == std::string::npos ? dir + "/" + in : in, "-o", dir + "/" + out};
        args.insert(args.end(), options.begin(), options.end());
        const Result r = cli(args);
        EXPECT_EQ(r.status, 0) << r;
        outputs.push_back(dir + "/" + out);
        return readGlb(dir + "/" + out);
    };
    auto count = [](const Glb& g, const char* list) { return g.doc.contains(list) ? g.doc[list].size() : 0; };
    // The same objects and binary bytes; the JSON within the metadata's file
    // names and the renumbered indices' digits.
    auto expectSameSize = [&](const Glb& once, const Glb& again, const std::string& what) {
        EXPECT_EQ(again.bin.size(), once.bin.size()) << what;
        for (const char* list : {"accessors", "bufferViews", "images", "textures", "samplers", "meshes", "buffers"})
            EXPECT_EQ(count(again, list), count(once, list)) << what << ": " << list;
        EXPECT_NEAR(double(again.doc.dump().size()), double(once.doc.dump().size()), 64) << what;
    };
    for (const auto& [name, options] : std::vector<std::pair<std::string, std::vector<std::string>>>{
             {"d", diffuse}, {"g", glossy}, {"t", texels}}) {
        const Glb once = bake(box, name + "1.glb", options), twice = bake(name + "1.glb", name + "2.glb", options),
                  thrice = bake(name + "2.glb", name + "3.glb", options);
        expectSameSize(once, twice, name + ": baked twice");
        // A bake of a bake of a bake: the same bytes (the bake is deterministic).
        EXPECT_TRUE(thrice.bin == twice.bin) << name;
        EXPECT_EQ(readFile(dir + "/" + name + "3.glb").size(), readFile(dir + "/" + name + "2.glb").size()) << name;
    }
    const Glb d1 = readGlb(dir + "/d1.glb"), g1 = readGlb(dir + "/g1.glb"), t1 = readGlb(dir + "/t1.glb");
    ASSERT_GT(g1.bin.size(), d1.bin.size() + 17 * 81 * 4) << "the glossy bake holds its matrices";
    EXPECT_EQ(count(t1, "images"), 4u) << "albedo and one lmax 1 texel image per baked primitive";
    expectSameSize(d1, bake("g1.glb", "gd.glb", diffuse), "glossy, then diffuse");
    expectSameSize(g1, bake("d1.glb", "dg.glb", glossy), "diffuse, then glossy");
    expectSameSize(d1, bake("t1.glb", "td.glb", diffuse), "per texel, then per vertex");
    expectSameSize(t1, bake("d1.glb", "dt.glb", texels), "per vertex, then per texel");
    EXPECT_EQ(count(readGlb(dir + "/td.glb"), "samplers"), 0u) << "the texel images' sampler left with them";

    // Only the ground baked again: the boxes' meshes keep the first bake's
    // transfer, byte for byte.
    const Glb ground = bake("d1.glb", "ground.glb", {"--receivers", "ground", "--lmax", "2", "--rays", "16"});
    expectSameSize(d1, ground, "the ground baked again");
    for (int mesh = 1; mesh < 3; ++mesh)
        for (int k = 0; k < 3; ++k) {
            const std::string attribute = "_PRT_" + std::to_string(k);
            const json& was = d1.doc["meshes"][mesh]["primitives"][0]["attributes"];
            const json& is = ground.doc["meshes"][mesh]["primitives"][0]["attributes"];
            ASSERT_TRUE(is.contains(attribute)) << mesh;
            EXPECT_EQ(accessorBytes(ground, is[attribute].get<int>(), 16), accessorBytes(d1, was[attribute].get<int>(), 16))
                << "meshes[" << mesh << "]." << attribute;
        }
    EXPECT_EQ(ground.doc["animations"][0]["samplers"][0], d1.doc["animations"][0]["samplers"][0]);
    EXPECT_EQ(accessorBytes(ground, ground.doc["animations"][0]["samplers"][0]["output"].get<int>(), 12),
              accessorBytes(d1, d1.doc["animations"][0]["samplers"][0]["output"].get<int>(), 12));
    expectValid(outputs);
}
