// End-to-end tests of `shbake evaluate`: the binary runs in a child process
// and its images are read back with OpenImageIO. Golden images (the cases of
// tests/golden/cases.txt) with the thresholds written next to them, a 10°
// light rotation that must fail the same comparison, determinism across runs
// and --threads, meshes without normals or transfer, SH files as light,
// cameras, textures, turntables and the one-line errors.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include "process.h"
#include "test_util.h"
#include "fixtures.h"

namespace fs = std::filesystem;
using nlohmann::json;
using shbake::test::samplePath;
using shbake::test::tempDir;

namespace {

// ---------------------------------------------------------------------------
// Running the binary (process.h)

using Result = shbake::test::RunResult;
using shbake::test::readFile;
using shbake::test::writeFile;

Result run(const std::vector<std::string>& args, const std::map<std::string, std::string>& env = {}) {
    shbake::test::RunOptions options;
    for (const auto& [name, value] : env) options.env[name] = value;
    return shbake::test::runShbake(args, options);
}

bool isOneLine(const std::string& s) { return !s.empty() && s.back() == '\n' && std::count(s.begin(), s.end(), '\n') == 1; }

std::vector<std::string> words(const std::string& s) {
    std::istringstream in(s);
    std::vector<std::string> w;
    for (std::string x; in >> x;) w.push_back(x);
    return w;
}

// ---------------------------------------------------------------------------
// Images

struct Pixels {
    int width = 0, height = 0, channels = 0;
    std::vector<float> data;
    std::map<std::string, std::string> attributes;
    const float* at(int x, int y) const { return &data[(std::size_t(y) * width + x) * channels]; }
};

std::string attr(const Pixels& p, const std::string& name) {
    auto it = p.attributes.find(name);
    return it == p.attributes.end() ? "" : it->second;
}

Pixels readImage(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) throw std::runtime_error("cannot open " + path + ": " + OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    Pixels p;
    p.width = spec.width, p.height = spec.height, p.channels = spec.nchannels;
    p.data.resize(std::size_t(p.width) * p.height * p.channels);
    if (!in->read_image(0, 0, 0, p.channels, OIIO::TypeFloat, p.data.data())) throw std::runtime_error("cannot read " + path);
    for (const auto& a : spec.extra_attribs)
        if (a.type() == OIIO::TypeString) p.attributes[a.name().string()] = a.get_string();
    return p;
}

// ---------------------------------------------------------------------------
// glTF files written here, independently of the library: one node per mesh,
// data-URI buffers.

using shbake::fixtures::base64;

struct Mesh {
    std::vector<float> positions, normals, uvs;  // 3, 3, 2 per vertex
    std::vector<std::uint32_t> indices;
    std::vector<std::vector<float>> prt;         // _PRT_k attributes, 4 floats per vertex each
    json prtExtras;                              // the primitive's extras
    std::optional<std::string> textureUri;       // base colour texture (an image file beside the glTF)
    std::array<float, 4> baseColor{1, 1, 1, 1};
    json camera;                                 // a "cameras" entry, placed on a second node
    json cameraNode;                             // that node's transform members
};

// Appends `data` to the buffer as a bufferView + accessor; returns the accessor.
int addAccessor(json& j, std::string& bin, const void* data, std::size_t bytes, std::size_t count, const char* type,
                int componentType, bool indices = false) {
    while (bin.size() % 4) bin += '\0';
    const std::size_t offset = bin.size();
    bin.append(static_cast<const char*>(data), bytes);
    json view = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}};
    view["target"] = indices ? 34963 : 34962;
    j["bufferViews"].push_back(view);
    j["accessors"].push_back({{"bufferView", j["bufferViews"].size() - 1}, {"componentType", componentType}, {"count", count}, {"type", type}});
    return int(j["accessors"].size() - 1);
}

std::string writeGltf(const std::string& path, const Mesh& m) {
    json j;
    j["asset"] = {{"version", "2.0"}};
    j["bufferViews"] = json::array();
    j["accessors"] = json::array();
    std::string bin;
    const std::size_t n = m.positions.size() / 3;
    json attributes;
    const int pos = addAccessor(j, bin, m.positions.data(), m.positions.size() * 4, n, "VEC3", 5126);
    float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
    for (std::size_t v = 0; v < n; ++v)
        for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], m.positions[3 * v + c]), hi[c] = std::max(hi[c], m.positions[3 * v + c]);
    j["accessors"][pos]["min"] = {lo[0], lo[1], lo[2]};
    j["accessors"][pos]["max"] = {hi[0], hi[1], hi[2]};
    attributes["POSITION"] = pos;
    if (!m.normals.empty()) attributes["NORMAL"] = addAccessor(j, bin, m.normals.data(), m.normals.size() * 4, n, "VEC3", 5126);
    if (!m.uvs.empty()) attributes["TEXCOORD_0"] = addAccessor(j, bin, m.uvs.data(), m.uvs.size() * 4, n, "VEC2", 5126);
    for (std::size_t k = 0; k < m.prt.size(); ++k)
        attributes["_PRT_" + std::to_string(k)] = addAccessor(j, bin, m.prt[k].data(), m.prt[k].size() * 4, n, "VEC4", 5126);
    const int idx = addAccessor(j, bin, m.indices.data(), m.indices.size() * 4, m.indices.size(), "SCALAR", 5125, true);
    json prim = {{"attributes", attributes}, {"indices", idx}, {"material", 0}};
    if (!m.prtExtras.is_null()) prim["extras"] = m.prtExtras;
    j["meshes"] = {{{"primitives", {prim}}}};
    // metallicFactor 0: glTF's default, 1, has no diffuse colour.
    json pbr = {{"baseColorFactor", {m.baseColor[0], m.baseColor[1], m.baseColor[2], m.baseColor[3]}}, {"metallicFactor", 0}};
    if (m.textureUri) {
        j["images"] = {{{"uri", *m.textureUri}}};
        j["samplers"] = {{{"magFilter", 9729}, {"minFilter", 9987}, {"wrapS", 33071}, {"wrapT", 33071}}};
        j["textures"] = {{{"source", 0}, {"sampler", 0}}};
        pbr["baseColorTexture"] = {{"index", 0}};
    }
    j["materials"] = {{{"pbrMetallicRoughness", pbr}}};
    j["nodes"] = {{{"mesh", 0}, {"name", "thing"}}};
    j["scenes"] = {{{"nodes", {0}}}};
    if (!m.camera.is_null()) {
        j["cameras"] = json::array({m.camera});
        json node = m.cameraNode;
        node["camera"] = 0;
        node["name"] = "eye-node";
        j["nodes"].push_back(node);
        j["scenes"][0]["nodes"].push_back(1);
    }
    j["scene"] = 0;
    j["buffers"] = {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}};
    writeFile(path, j.dump());
    return path;
}

// A closed octahedron of radius 1 (flat faces, no shared normals needed).
Mesh octahedron() {
    Mesh m;
    m.positions = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
    m.indices = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
    return m;
}

// A unit quad in the z = 0 plane facing +Z, with UVs (glTF: v down).
Mesh quad() {
    Mesh m;
    m.positions = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
    m.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
    m.uvs = {0, 1, 1, 1, 1, 0, 0, 0};
    m.indices = {0, 1, 2, 0, 2, 3};
    return m;
}

// A uniform lat-long probe of radiance `value` (E = π value everywhere).
std::string constantProbe(const std::string& path, float value, int width = 32, int height = 16) {
    return shbake::test::writeLatLongExr(path, width, height, [value](double, double, double, float rgb[3]) {
        rgb[0] = rgb[1] = rgb[2] = value;
    });
}

std::string sky() { return samplePath("sky.exr"); }
std::string studio() { return samplePath("studio.exr"); }
std::string suzanne() { return samplePath("suzanne-draco.glb"); }

// ---------------------------------------------------------------------------
// Golden images

struct Cases {
    std::vector<std::string> prt, common;
    struct Case {
        std::string name, mesh, light;
        std::vector<std::string> args;
    };
    std::vector<Case> cases;
};

Cases readCases() {
    Cases c;
    std::istringstream in(readFile(std::string(SHBAKE_GOLDEN) + "/cases.txt"));
    for (std::string line; std::getline(in, line);) {
        if (line.empty() || line[0] == '#') continue;
        if (line.rfind("prt: ", 0) == 0) c.prt = words(line.substr(5));
        else if (line.rfind("common: ", 0) == 0) c.common = words(line.substr(8));
        else {
            std::vector<std::string> w = words(line);
            if (w.size() < 3) continue;
            c.cases.push_back({w[0], w[1], w[2], std::vector<std::string>(w.begin() + 3, w.end())});
        }
    }
    return c;
}

// The shadowed bake of the sample mesh: made by ctest's evaluate_bake
// fixture, or here when the file is missing (the test binary run alone;
// shbake prt writes atomically, so concurrent bakes are harmless).
const std::string& bakedSuzanne() {
    static const std::string path = [] {
        const std::string out = SHBAKE_EVALUATE_BAKE;
        if (fs::exists(out)) return out;
        fs::create_directories(fs::path(out).parent_path());
        std::vector<std::string> args{"-q", "prt", suzanne()};
        for (const std::string& a : readCases().prt) args.push_back(a);
        args.insert(args.end(), {"-o", out});
        const Result r = run(args);
        if (r.status != 0) throw std::runtime_error("shbake prt failed: " + r.err);
        return out;
    }();
    return path;
}

std::vector<std::string> caseArgs(const Cases& all, const Cases::Case& c, const std::string& out) {
    std::vector<std::string> args{"-q", "evaluate", c.mesh == "prt" ? bakedSuzanne() : suzanne(), "--light", samplePath(c.light)};
    args.insert(args.end(), all.common.begin(), all.common.end());
    args.insert(args.end(), c.args.begin(), c.args.end());
    args.insert(args.end(), {"-o", out});
    return args;
}

// The comparison, as idiff's -fail, -failpercent and -hardfail:
//  - kFail 0.004 per channel (absolute; the pixels are exit radiance of a
//    white surface, mostly 0.05 to 2): OpenImageIO's own test threshold, for
//    "very hard to make different platforms and compilers always match to
//    every last floating point bit". Same build, same llvmpipe: the images
//    are bit-identical (Evaluate.RenderingTwiceIsBitIdentical); another
//    Mesa/LLVM or CPU may order float operations differently (~1e-6
//    relative, 1e-5 absolute on the brightest studio pixels) and resample
//    the probe background with other rounding.
//  - kFailFraction 0.3% of the pixels (49 of 128²) may exceed it: edge
//    pixels whose coverage another rasteriser version counts one sample
//    differently (a quarter of the local contrast).
//  - kHardFail 0.35: the most one such edge pixel can change (a quarter of a
//    contrast up to ~1.4 between mesh and background); anything above is a
//    real difference.
// A 10° turn of the lighting changes most of the mesh's pixels by more than
// 0.004 (Evaluate.TenDegreeLightRotationFailsTheGoldenComparison).
constexpr float kFail = 0.004f;
constexpr double kFailFraction = 0.003;
constexpr float kHardFail = 0.35f;

struct Comparison {
    OIIO::ImageBufAlgo::CompareResults r;
    std::size_t pixels = 0;
    bool pass() const { return !r.error && double(r.nfail) <= kFailFraction * pixels && r.maxerror <= kHardFail; }
};

Comparison compareImages(const std::string& a, const std::string& b) {
    OIIO::ImageBuf A(a), B(b);
    Comparison c;
    c.r = OIIO::ImageBufAlgo::compare(A, B, kFail, kFail);
    c.pixels = std::size_t(A.spec().width) * A.spec().height;
    if (A.spec().width != B.spec().width || A.spec().height != B.spec().height) c.r.error = true;
    return c;
}

std::ostream& operator<<(std::ostream& o, const Comparison& c) {
    return o << "mean error " << c.r.meanerror << ", RMS " << c.r.rms_error << ", max " << c.r.maxerror << " @ (" << c.r.maxx << ", "
             << c.r.maxy << ", channel " << c.r.maxc << "), " << c.r.nfail << " of " << c.pixels << " pixels over " << kFail;
}

TEST(Evaluate, GoldenImages) {
    const Cases all = readCases();
    ASSERT_GE(all.cases.size(), 5u);
    const std::string dir = tempDir("evaluate_golden-" + std::to_string(::getpid()));
    for (const Cases::Case& c : all.cases) {
        const std::string golden = std::string(SHBAKE_GOLDEN) + "/" + c.name + ".exr";
        ASSERT_TRUE(fs::exists(golden)) << golden << " is missing: run tests/golden/regenerate.sh";  // never skipped
        const std::string out = dir + "/" + c.name + ".exr";
        const Result r = run(caseArgs(all, c, out));
        ASSERT_EQ(r.status, 0) << c.name << ": " << r;
        const Comparison cmp = compareImages(out, golden);
        if (!cmp.pass()) {  // what a person needs to see why
            OIIO::ImageBuf diff = OIIO::ImageBufAlgo::absdiff(OIIO::ImageBuf(out), OIIO::ImageBuf(golden));
            diff.write(dir + "/" + c.name + ".diff.exr");
        }
        EXPECT_TRUE(cmp.pass()) << c.name << ": " << cmp << "\nrendered " << out << ", golden " << golden << ", difference "
                                << dir << "/" << c.name << ".diff.exr";
    }
}

// The comparison can fail: the first case with the lighting turned by 10°
// about +Y (the transfer unchanged) differs on most of the mesh.
TEST(Evaluate, TenDegreeLightRotationFailsTheGoldenComparison) {
    const Cases all = readCases();
    const std::string dir = tempDir("evaluate_golden_turned-" + std::to_string(::getpid()));
    for (const Cases::Case& c : all.cases) {
        if (c.name != "suzanne_prt_sky" && c.name != "suzanne_matrix_studio") continue;
        std::vector<std::string> args = caseArgs(all, c, dir + "/" + c.name + ".exr");
        args.insert(args.end() - 2, {"--light-rotate", "10"});
        const Result r = run(args);
        ASSERT_EQ(r.status, 0) << r;
        const Comparison cmp = compareImages(dir + "/" + c.name + ".exr", std::string(SHBAKE_GOLDEN) + "/" + c.name + ".exr");
        EXPECT_FALSE(cmp.pass()) << c.name << " turned by 10 degrees: " << cmp;
        // Not a few stray pixels: a large part of the mesh (it covers ~18% of the image).
        EXPECT_GT(double(cmp.r.nfail), 0.05 * cmp.pixels) << c.name << ": " << cmp;
    }
}

// One name for the lighting's turn across commands: --rotate YAW,PITCH,ROLL
// and --rotate-y DEG (as in project, matrix and irradiance) give the same
// pixels as the older --light-rotate, and a turn changes them.
TEST(Evaluate, RotateRotateYAndLightRotateAreOneTurn) {
    const std::string dir = tempDir("evaluate_rotate-" + std::to_string(::getpid()));
    const std::vector<std::string> common{"evaluate", bakedSuzanne(), "--light", sky(), "--size", "48x48", "--background", "probe"};
    auto render = [&](const std::string& name, const std::vector<std::string>& turn) {
        std::vector<std::string> args = common;
        args.insert(args.end(), turn.begin(), turn.end());
        args.insert(args.end(), {"-o", dir + "/" + name + ".exr"});
        const Result r = run(args);
        EXPECT_EQ(r.status, 0) << r;
        return readImage(dir + "/" + name + ".exr").data;
    };
    const auto y = render("y", {"--rotate-y", "40"});
    EXPECT_EQ(render("rotate", {"--rotate", "40,0,0"}), y);
    EXPECT_EQ(render("light", {"--light-rotate", "40"}), y);
    EXPECT_NE(render("none", {}), y);
    EXPECT_EQ(render("full", {"--rotate", "40,25,-10"}), render("light_full", {"--light-rotate", "40,25,-10"}));
}

// ---------------------------------------------------------------------------
// Determinism

TEST(Evaluate, RenderingTwiceIsBitIdenticalAndThreadsDoNotChangePixels) {
    const std::string dir = tempDir("evaluate_determinism-" + std::to_string(::getpid()));
    const std::vector<std::string> common{"evaluate", bakedSuzanne(), "--light", sky(), "--size", "64x48", "--background", "probe"};
    std::vector<Pixels> images;
    const std::vector<std::vector<std::string>> variants{{}, {}, {"--threads", "1"}, {"--threads", "2"}};
    for (std::size_t k = 0; k < variants.size(); ++k) {
        std::vector<std::string> args = variants[k];
        args.insert(args.end(), common.begin(), common.end());
        args.insert(args.end(), {"-o", dir + "/" + std::to_string(k) + ".exr"});
        const Result r = run(args);
        ASSERT_EQ(r.status, 0) << r;
        images.push_back(readImage(dir + "/" + std::to_string(k) + ".exr"));
    }
    // Tolerance 0: llvmpipe bins triangles into tiles and rasterises each
    // tile alone, whatever the thread count, and every CPU sum has a fixed
    // order (SPEC §4: bit-identical for any --threads).
    for (std::size_t k = 1; k < images.size(); ++k) EXPECT_EQ(images[k].data, images[0].data) << "variant " << k;
    // The visibility pipeline is deterministic too, and matches the forward
    // one within 1/255 (the bar): the mesh to float round-off
    // (~1e-5), the probe background to llvmpipe's 8-bit filter weights (up to
    // 1/256 of the difference between neighbouring texels per axis; measured
    // 6e-4 on sky.exr) against the CPU pipeline's exact ones.
    std::vector<Pixels> vis;
    for (const char* threads : {"1", "2"}) {
        const std::string out = dir + "/vis" + threads + ".exr";
        std::vector<std::string> args{"--threads", threads};
        args.insert(args.end(), common.begin(), common.end());
        args.insert(args.end(), {"--pipeline", "visibility", "-o", out});
        const Result r = run(args);
        ASSERT_EQ(r.status, 0) << r;
        vis.push_back(readImage(out));
    }
    EXPECT_EQ(vis[0].data, vis[1].data);
    float worst = 0;
    for (std::size_t i = 0; i < vis[0].data.size(); ++i) worst = std::max(worst, std::abs(vis[0].data[i] - images[0].data[i]));
    EXPECT_LE(worst, 1.0f / 255);
}

// ---------------------------------------------------------------------------
// What renders

TEST(Evaluate, MeshWithoutTransferRendersWithTheMatricesAndSaysSo) {
    const std::string dir = tempDir("evaluate_plain-" + std::to_string(::getpid()));
    const Result r = run({"evaluate", suzanne(), "--light", studio(), "--size", "64x64", "-o", dir + "/out.exr"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_NE(r.err.find("irradiance matrices on 1 primitive(s)"), std::string::npos) << r;
    const Pixels img = readImage(dir + "/out.exr");
    ASSERT_EQ(img.width, 64);
    ASSERT_EQ(img.channels, 4);
    EXPECT_NE(attr(img, "shbake:shading").find("irradiance matrices"), std::string::npos);
    EXPECT_EQ(attr(img, "shbake:frame"), "glTF world: right-handed, +Y up");
    EXPECT_EQ(img.at(32, 32)[3], 1.0f);  // the mesh covers the centre
    EXPECT_GT(img.at(32, 32)[0], 0.0f);
}

// A constant probe of radiance 1 on a white octahedron: E = π for every
// normal, so every wholly covered pixel is E/π = 1. Tolerance 1e-4: the
// projection takes Y at each pixel's centre times its exact solid angle, a
// midpoint rule in θ whose error puts ~(π/H)²/8 ≈ 8e-5 (H = 128 rows) into
// L_20 of a constant; the shader's float round-off is ~1e-7. The file has no
// normals: shbake computes them (flat faces here).
TEST(Evaluate, MeshWithoutNormalsRenders) {
    const std::string dir = tempDir("evaluate_no_normals-" + std::to_string(::getpid()));
    const std::string mesh = writeGltf(dir + "/octahedron.gltf", octahedron());
    const std::string probe = constantProbe(dir + "/constant.exr", 1.0f, 256, 128);
    const Result r = run({"evaluate", mesh, "--light", probe, "--size", "48x48", "--samples", "1", "--background", "transparent",
                          "-o", dir + "/out.exr"});
    ASSERT_EQ(r.status, 0) << r;
    const Pixels img = readImage(dir + "/out.exr");
    int covered = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
            if (img.at(x, y)[3] == 1.0f) {
                ++covered;
                for (int c = 0; c < 3; ++c) EXPECT_NEAR(img.at(x, y)[c], 1.0f, 1e-4f) << x << "," << y;
            } else {
                EXPECT_EQ(img.at(x, y)[3], 0.0f);
            }
    EXPECT_GT(covered, 300);
}

// The same with PRT: unshadowed transfer of a face with normal n has
// T_00 = Â_0 Y_00 / π = Y_00 and, under constant radiance L_00 = 2√π · 1
// (= 1 / Y_00), B = 1 whatever the other coefficients. Mono transfer at
// lmax 1 packs 4 coefficients into one _PRT_ attribute.
TEST(Evaluate, TransferAttributesRenderByPrt) {
    const std::string dir = tempDir("evaluate_prt-" + std::to_string(::getpid()));
    Mesh m = quad();
    m.prt = {std::vector<float>()};
    const float y00 = 0.282094791773878f;
    for (int v = 0; v < 4; ++v) m.prt[0].insert(m.prt[0].end(), {y00, 0.2f, 0.3f, -0.1f});
    m.prtExtras = {{"shbake", {{"schema", "shbake-prt/1"}, {"lmax", 1}, {"channels", {"mono"}}, {"mode", "unshadowed"}}}};
    m.baseColor = {0.5f, 0.25f, 1.0f, 1.0f};
    const std::string mesh = writeGltf(dir + "/quad.gltf", m);
    const std::string probe = constantProbe(dir + "/constant.exr", 1.0f);
    const Result r = run({"evaluate", mesh, "--light", probe, "--size", "32x32", "--pitch", "0", "--shading", "prt", "-o", dir + "/out.exr"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_NE(r.err.find("PRT (unshadowed, lmax 1)"), std::string::npos) << r;
    const Pixels img = readImage(dir + "/out.exr");
    // The projected constant probe has L_1m ~ 1e-8 (quadrature of a
    // constant), so B = ρ (1 + O(1e-8)); 1e-5 covers float round-off.
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(img.at(16, 16)[c], m.baseColor[c], 1e-5f);
}

TEST(Evaluate, ShFileAsLightRendersWithATransparentBackground) {
    const std::string dir = tempDir("evaluate_shjson-" + std::to_string(::getpid()));
    const std::string sh = dir + "/sky_sh.json";
    ASSERT_EQ(run({"-q", "project", "--lmax", "4", "-o", sh, sky()}).status, 0);
    const Result fromSh = run({"evaluate", bakedSuzanne(), "--light", sh, "--size", "64x64", "-o", dir + "/sh.exr"});
    ASSERT_EQ(fromSh.status, 0) << fromSh;
    const Result fromProbe =
        run({"evaluate", bakedSuzanne(), "--light", sky(), "--size", "64x64", "--background", "transparent", "-o", dir + "/probe.exr"});
    ASSERT_EQ(fromProbe.status, 0) << fromProbe;
    const Pixels a = readImage(dir + "/sh.exr"), b = readImage(dir + "/probe.exr");
    EXPECT_EQ(a.at(0, 0)[3], 0.0f);  // transparent by default for an SH file
    // The JSON holds the probe's coefficients printed with 17 digits: the
    // same lighting, so the same image up to float round-off.
    for (std::size_t i = 0; i < a.data.size(); ++i) ASSERT_NEAR(a.data[i], b.data[i], 1e-5f) << i;
}

TEST(Evaluate, FlatBackgroundAndPngThroughTheDisplayTransform) {
    const std::string dir = tempDir("evaluate_png-" + std::to_string(::getpid()));
    const std::vector<std::string> args{"evaluate", suzanne(), "--light", sky(), "--size", "40x40", "--background", "0.5,0.25,0"};
    std::vector<std::string> exr = args, png = args;
    exr.insert(exr.end(), {"-o", dir + "/out.exr"});
    png.insert(png.end(), {"-o", dir + "/out.png"});
    ASSERT_EQ(run(exr).status, 0);
    ASSERT_EQ(run(png).status, 0);
    const Pixels e = readImage(dir + "/out.exr"), p = readImage(dir + "/out.png");
    EXPECT_EQ(e.at(0, 0)[0], 0.5f);
    EXPECT_EQ(e.at(0, 0)[1], 0.25f);
    EXPECT_EQ(e.at(0, 0)[3], 1.0f);
    // sRGB encoding (IEC 61966-2-1) of the linear values, within one 8-bit step.
    auto srgb = [](float v) { return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1 / 2.4f) - 0.055f; };
    for (int y = 0; y < 40; y += 3)
        for (int x = 0; x < 40; x += 3)
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(p.at(x, y)[c], srgb(std::clamp(e.at(x, y)[c], 0.0f, 1.0f)), 1.0f / 255) << x << "," << y << "," << c;
}

// An 8×8 texture in four 4×4 quarters (red, green / blue, white) on a quad
// facing the camera: each quarter shows its colour times the base colour
// factor (linear: the PNG's sRGB values decoded; 255 and 0 are exact).
// Pixels well inside a quarter see only its texels through bilinear
// filtering; 0.02 covers llvmpipe's 8-bit filter weights.
TEST(Evaluate, BaseColourTextureTimesFactor) {
    const std::string dir = tempDir("evaluate_texture-" + std::to_string(::getpid()));
    {
        std::vector<unsigned char> px;
        for (int y = 0; y < 8; ++y)
            for (int x = 0; x < 8; ++x) {
                const int q = (y >= 4) * 2 + (x >= 4);
                const unsigned char colours[4][3] = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {255, 255, 255}};
                px.insert(px.end(), colours[q], colours[q] + 3);
            }
        auto out = OIIO::ImageOutput::create(dir + "/tex.png");
        OIIO::ImageSpec spec(8, 8, 3, OIIO::TypeUInt8);
        ASSERT_TRUE(out && out->open(dir + "/tex.png", spec) && out->write_image(OIIO::TypeUInt8, px.data()) && out->close());
    }
    Mesh m = quad();
    m.textureUri = "tex.png";
    m.baseColor = {0.5f, 0.5f, 0.5f, 1};
    const std::string mesh = writeGltf(dir + "/quad.gltf", m);
    const std::string probe = constantProbe(dir + "/constant.exr", 1.0f);
    const Result r = run({"evaluate", mesh, "--light", probe, "--size", "64x64", "--pitch", "0", "--fov", "30", "-o", dir + "/out.exr"});
    ASSERT_EQ(r.status, 0) << r;
    const Pixels img = readImage(dir + "/out.exr");
    // Quarter centres, away from the bilinear blend between texels.
    const float expected[4][3] = {{0.5f, 0, 0}, {0, 0.5f, 0}, {0, 0, 0.5f}, {0.5f, 0.5f, 0.5f}};
    const int at[4][2] = {{24, 24}, {39, 24}, {24, 39}, {39, 39}};
    for (int q = 0; q < 4; ++q)
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(img.at(at[q][0], at[q][1])[c], expected[q][c], 0.02f) << "quarter " << q << " channel " << c;
}

// A glTF camera 3 units along +X looking at the origin (turned 90° about
// +Y): the octahedron is in the middle of the image, by name and by index.
TEST(Evaluate, GltfCameraByNameAndIndex) {
    const std::string dir = tempDir("evaluate_camera-" + std::to_string(::getpid()));
    Mesh m = octahedron();
    m.camera = {{"type", "perspective"}, {"name", "side"}, {"perspective", {{"yfov", 0.7}, {"znear", 0.1}, {"aspectRatio", 2.0}}}};
    const double s = std::sqrt(0.5);
    m.cameraNode = {{"translation", {3, 0, 0}}, {"rotation", {0, s, 0, s}}};
    const std::string mesh = writeGltf(dir + "/cam.gltf", m);
    const std::string probe = constantProbe(dir + "/constant.exr", 1.0f);
    for (const char* which : {"side", "0"}) {
        const std::string out = dir + "/cam_" + which + ".exr";
        const Result r = run({"evaluate", mesh, "--light", probe, "--camera", which, "--background", "transparent", "-o", out});
        ASSERT_EQ(r.status, 0) << r;
        const Pixels img = readImage(out);
        EXPECT_EQ(img.width, 512);
        EXPECT_EQ(img.height, 256);  // the camera's aspect ratio
        EXPECT_EQ(img.at(256, 128)[3], 1.0f);
        EXPECT_EQ(img.at(5, 5)[3], 0.0f);
        EXPECT_EQ(attr(img, "shbake:camera"), "side");
    }
    const Result missing = run({"evaluate", mesh, "--light", probe, "--camera", "front", "-o", dir + "/x.exr"});
    EXPECT_EQ(missing.status, 1) << missing;
    EXPECT_TRUE(isOneLine(missing.err)) << missing;
    EXPECT_NE(missing.err.find("0 'side'"), std::string::npos) << missing;
}

// ---------------------------------------------------------------------------
// Turntables

TEST(Evaluate, FramesAreWrittenAndTimed) {
    const std::string dir = tempDir("evaluate_frames-" + std::to_string(::getpid()));
    const Result r = run({"evaluate", bakedSuzanne(), "--light", sky(), "--size", "48x48", "--frames", "4", "--stats",
                          dir + "/stats.json", "-o", dir + "/f_%03d.png"});
    ASSERT_EQ(r.status, 0) << r;
    for (int k = 0; k < 4; ++k) EXPECT_TRUE(fs::exists(dir + "/f_00" + std::to_string(k) + ".png")) << k;
    EXPECT_FALSE(fs::exists(dir + "/f_004.png"));
    EXPECT_NE(r.err.find(" fps (median frame "), std::string::npos) << r;
    const json stats = json::parse(readFile(dir + "/stats.json"));
    EXPECT_EQ(stats["schema"], "shbake-evaluate-stats/1");
    EXPECT_EQ(stats["frames"], 4);
    EXPECT_EQ(stats["pipeline"], "visibility");  // a light turntable
    EXPECT_EQ(stats["frame_ms"].size(), 4u);
    EXPECT_GT(stats["fps_median"].get<double>(), 0);
    // Frames differ (the light turns) but frame 0 is the still image.
    const Pixels f0 = readImage(dir + "/f_000.png"), f1 = readImage(dir + "/f_001.png");
    EXPECT_NE(f0.data, f1.data);
    const Result still = run({"evaluate", bakedSuzanne(), "--light", sky(), "--size", "48x48", "-o", dir + "/still.png"});
    ASSERT_EQ(still.status, 0) << still;
    const Pixels s = readImage(dir + "/still.png");
    // Within one 8-bit step: the pipelines differ by less than 1/255 in
    // linear values, which can still fall on either side of a rounding step.
    for (std::size_t i = 0; i < s.data.size(); ++i) ASSERT_NEAR(s.data[i], f0.data[i], 1.5f / 255) << i;

    // Camera turn, timing only: nothing written.
    const Result camera = run({"evaluate", suzanne(), "--light", sky(), "--size", "32x32", "--frames", "3", "--turn", "camera"});
    ASSERT_EQ(camera.status, 0) << camera;
    EXPECT_NE(camera.err.find("camera turn, forward pipeline"), std::string::npos) << camera;
}

// ---------------------------------------------------------------------------
// Errors: one line, the right exit status, nothing written

// Run with -q: warnings about the probe (negative pixels) would come first.
void expectError(const Result& r, int status, const std::string& fragment) {
    EXPECT_EQ(r.status, status) << r;
    EXPECT_TRUE(isOneLine(r.err)) << r;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << "expected '" << fragment << "' in:\n" << r;
    EXPECT_EQ(r.out, "");
}

TEST(Evaluate, NoEglDriverIsAOneLineError) {
    const std::string dir = tempDir("evaluate_no_driver-" + std::to_string(::getpid()));
    // Mesa finds no swrast driver in an empty folder, so the display cannot
    // be initialised.
    const Result r = run({"-q", "evaluate", suzanne(), "--light", sky(), "-o", dir + "/out.exr"}, {{"LIBGL_DRIVERS_PATH", dir}});
    expectError(r, 1, "shbake evaluate: error: OpenGL: ");
    EXPECT_FALSE(fs::exists(dir + "/out.exr"));
}

TEST(Evaluate, BadInputsAndUsage) {
    const std::string dir = tempDir("evaluate_errors-" + std::to_string(::getpid()));
    const std::string out = dir + "/out.exr";
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "--shading", "prt", "-o", out}), 1, "has no transfer");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "--samples", "3", "-o", out}), 1, "offered: 1, 4");
    expectError(run({"-q", "evaluate", suzanne(), "-o", out}), 2, "a light is needed");
    expectError(run({"-q", "evaluate", "--light", sky(), "-o", out}), 2, "a mesh is needed");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky()}), 2, "an output is needed");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "--frames", "3", "-o", dir + "/frame.png"}), 2, "%04d");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "--size", "0x10", "-o", out}), 2, "--size");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "--background", "blue", "-o", out}), 2, "--background");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "--stats", dir + "/s.json", "-o", out}), 2, "--frames");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "--rotate", "10,0,0", "--rotate-y", "5", "-o", out}), 2,
                "not both");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "--rotate-y", "5", "--light-rotate", "5", "-o", out}), 2,
                "not two of them");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "--rotate", "10,0", "-o", out}), 2, "--rotate");
    // Absurd sizes are refused before any framebuffer is allocated.
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "--size", "16384x16384", "-o", out}), 1, "MiB of framebuffers");
    expectError(run({"-q", "evaluate", dir + "/missing.glb", "--light", sky(), "-o", out}), 1, "missing.glb");
    expectError(run({"-q", "evaluate", suzanne(), "--light", dir + "/missing.exr", "-o", out}), 1, "missing.exr");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "-o", dir + "/out.txt"}), 1, "out.txt");
    expectError(run({"-q", "evaluate", suzanne(), "--light", sky(), "-o", sky()}), 1, "sky.exr");
    EXPECT_FALSE(fs::exists(out));
    // Transfer attributes without their conventions.
    Mesh m = quad();
    m.prt = {std::vector<float>(16, 0.1f)};
    expectError(run({"-q", "evaluate", writeGltf(dir + "/bare.gltf", m), "--light", sky(), "-o", out}), 1, "shbake-prt/1");
}

}  // namespace
