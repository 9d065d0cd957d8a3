// `shbake prt --per-texel` and `evaluate` of its output, end to end, on the
// low-poly box on a plane (texel_fixture.h): the bake validates (Khronos
// glTF validator, 0 errors), states its packing and quantisation, writes
// its EXR files; evaluate's render of it is closer to the dense per-vertex
// reference's render than the low-poly per-vertex render is; bad UVs and
// sizes are one-line errors with nothing written.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenImageIO/imageio.h>

#include "process.h"
#include "shbake/mesh/gltf.h"
#include "test_util.h"
#include "texel_fixture.h"

namespace fs = std::filesystem;
using nlohmann::json;
using shbake::test::RunResult;

namespace {

RunResult cli(const std::vector<std::string>& args) { return shbake::test::runShbake(args); }

// The Khronos validator (tests/validate.mjs) over `files`: 0 errors each.
void expectValid(const std::vector<std::string>& files) {
    std::vector<std::string> args{"node", SHBAKE_VALIDATE};
    args.insert(args.end(), files.begin(), files.end());
    shbake::test::RunOptions options;
    options.memoryCapMiB = 0;  // V8 reserves address space by the gigabyte
    const RunResult r = shbake::test::runProgram("/usr/bin/env", args, options);
    EXPECT_EQ(r.status, 0) << "glTF validator:\n" << r;
}

// The glTF JSON of a .glb.
json glbJson(const std::string& path) {
    const std::string bytes = shbake::test::readFile(path);
    std::uint32_t length = 0;
    std::memcpy(&length, bytes.data() + 12, 4);
    return json::parse(bytes.substr(20, length));
}

std::vector<float> readExr(const std::string& path, int& w, int& h) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) return {};
    const OIIO::ImageSpec& spec = in->spec();
    w = spec.width, h = spec.height;
    std::vector<float> px(std::size_t(w) * h * spec.nchannels);
    in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, px.data());
    return px;
}

// Mean absolute RGB difference of two renders, over all pixels.
double meanDifference(const std::string& a, const std::string& b) {
    int wa = 0, ha = 0, wb = 0, hb = 0;
    const std::vector<float> pa = readExr(a, wa, ha), pb = readExr(b, wb, hb);
    EXPECT_TRUE(!pa.empty() && pa.size() == pb.size()) << a << " " << b;
    if (pa.empty() || pa.size() != pb.size()) return INFINITY;
    double sum = 0;
    for (std::size_t i = 0; i < pa.size(); ++i)
        if (i % 4 != 3) sum += std::abs(double(pa[i]) - pb[i]);
    return sum / double(pa.size() / 4 * 3);
}

const std::vector<std::string> kBake = {"--lmax", "2", "--rays", "64"};

}  // namespace

TEST(PrtPerTexel, BakesValidatesAndRendersCloserThanPerVertex) {
    const std::string dir = shbake::test::tempDir("texel_cli");
    const std::string low = shbake::fixtures::writeBoxOnPlane(dir + "/low.gltf", 1);
    const std::string dense = shbake::fixtures::writeBoxOnPlane(dir + "/dense.gltf", 16);
    auto bake = [&](const std::string& in, const std::string& out, std::vector<std::string> extra) {
        std::vector<std::string> args{"prt", in, "-o", out};
        args.insert(args.end(), kBake.begin(), kBake.end());
        args.insert(args.end(), extra.begin(), extra.end());
        const RunResult r = cli(args);
        EXPECT_EQ(r.status, 0) << r;
        return r;
    };
    const RunResult texel = bake(low, dir + "/texel.glb", {"--per-texel", "--texture-size", "64"});
    EXPECT_NE(texel.err.find("per-texel shadowed transfer, lmax 2"), std::string::npos) << texel.err;
    EXPECT_NE(texel.err.find("bytes of 16-bit PNG, max quantisation error"), std::string::npos) << texel.err;
    bake(low, dir + "/texel8.gltf", {"--per-texel", "--texture-size", "32", "--texel-bits", "8"});
    bake(low, dir + "/vertex.glb", {});
    bake(dense, dir + "/dense.glb", {});
    expectValid({dir + "/texel.glb", dir + "/texel8.gltf"});

    // The metadata: encoding, UV set (the highest, TEXCOORD_1), images, textures, EXR files.
    const json doc = glbJson(dir + "/texel.glb");
    for (int m = 0; m < 2; ++m) {
        const json& meta = doc["meshes"][m]["primitives"][0]["extras"]["shbake"];
        EXPECT_EQ(meta["schema"], "shbake-prt/1");
        EXPECT_EQ(meta["encoding"], "texels");
        EXPECT_FALSE(meta.contains("attributes"));
        EXPECT_EQ(meta["texels"]["uvSet"], 1);
        EXPECT_EQ(meta["texels"]["size"], 64);
        EXPECT_EQ(meta["texels"]["bits"], 16);
        ASSERT_EQ(meta["texels"]["images"].size(), 3u);  // 9 coefficients, mono: ⌈9/4⌉ images
        for (const json& img : meta["texels"]["images"]) {
            const int t = img["texture"].get<int>();
            ASSERT_LT(t, int(doc["textures"].size()));
            EXPECT_EQ(doc["images"][doc["textures"][t]["source"].get<int>()]["mimeType"], "image/png");
            EXPECT_TRUE(fs::exists(dir + "/" + img["exr"].get<std::string>())) << img["exr"];
        }
        // Quantisation within its bound: scale / (2 (2^16 − 1)) of the widest component.
        double bound = 0;
        for (const json& img : meta["texels"]["images"])
            for (const json& sc : img["scale"]) bound = std::max(bound, sc.get<double>() / (2.0 * 65535));
        EXPECT_LE(meta["texels"]["quantisation"]["maxError"].get<double>(), bound * (1 + 1e-9));
    }
    EXPECT_FALSE(doc["meshes"][0]["primitives"][0]["attributes"].contains("_PRT_0"));
    // info reads the bake without a stale-metadata warning.
    const RunResult info = cli({"info", dir + "/texel.glb"});
    EXPECT_EQ(info.status, 0) << info;
    EXPECT_EQ(info.err.find("stale"), std::string::npos) << info.err;

    // Renders from one camera: per-texel (the albedo applied per pixel),
    // low-poly per-vertex, dense per-vertex (the reference).
    for (const std::string& name : {"texel", "vertex", "dense"}) {
        const RunResult r = cli({"evaluate", dir + "/" + name + ".glb", "--light", shbake::test::samplePath("studio.exr"), "-o",
                                 dir + "/" + name + ".exr", "--size", "96x96", "--pitch", "35", "--yaw", "30", "--samples", "1"});
        ASSERT_EQ(r.status, 0) << r;
    }
    const double texelError = meanDifference(dir + "/texel.exr", dir + "/dense.exr");
    const double vertexError = meanDifference(dir + "/vertex.exr", dir + "/dense.exr");
    std::printf("mean |render - dense per-vertex render|: per-texel %.4f, low-poly per-vertex %.4f\n", texelError, vertexError);
    // Measured 0.029 against 0.111 (96², 64 rays): per-texel keeps the
    // box's shadow on the ground, which the ground's 4 vertices miss; the
    // rest is Monte Carlo noise of both bakes.
    EXPECT_LT(texelError, 0.5 * vertexError);
    // Negative control: a forward pipeline cannot resolve texels: an error, not a black image.
    const RunResult forward = cli({"evaluate", dir + "/texel.glb", "--light", shbake::test::samplePath("studio.exr"), "-o",
                                   dir + "/forward.exr", "--size", "16x16", "--pipeline", "forward"});
    EXPECT_EQ(forward.status, 1) << forward;
    EXPECT_NE(forward.err.find("visibility pipeline only"), std::string::npos) << forward.err;
}

TEST(PrtPerTexel, OverlappingUvSetWarnsWithItsCount) {
    const std::string dir = shbake::test::tempDir("texel_overlap");
    const std::string low = shbake::fixtures::writeBoxOnPlane(dir + "/low.gltf", 1);
    const RunResult r = cli({"prt", low, "-o", dir + "/out.glb", "--per-texel", "--uv", "0", "--texture-size", "16", "--transfer",
                             "unshadowed", "--lmax", "1"});
    EXPECT_EQ(r.status, 0) << r;
    // TEXCOORD_0 maps all six box faces onto [0, 1]²: every texel centre off
    // the diagonal of the faces' two triangles, 16² − 16.
    EXPECT_NE(r.err.find("meshes[1].primitives[0] (node 1): 240 texel(s) of TEXCOORD_0 lie inside overlapping UV triangles"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("meshes[0].primitives[0] (node 0): "), std::string::npos) << r.err;  // the ground does not overlap
}

// One line naming the file and cause, exit 1, nothing written.
TEST(PrtPerTexel, BadUvsAndSizesAreOneLineErrors) {
    const std::string dir = shbake::test::tempDir("texel_bad");
    struct BadCase {
        std::string name;
        shbake::fixtures::BoxOnPlaneFaults faults;
        std::vector<std::string> args;
        std::string cause;
    };
    const std::vector<BadCase> cases = {
        {"nouv", {.noUvs = true}, {}, "meshes[0].primitives[0] (node 0) has no TEXCOORD_n for a per-texel bake"},
        {"nouv5", {}, {"--uv", "5"}, "meshes[0].primitives[0] (node 0) has no TEXCOORD_5 for a per-texel bake"},
        {"outside", {.uvScale = 1.5}, {}, "TEXCOORD_1 of vertex 0 is (0.000000, 1.500000), outside [0, 1] (a per-texel bake does not wrap UVs)"},
        {"nan", {.nanUv = true}, {}, "TEXCOORD_1 of vertex 0 is (nan, 1.000000), outside [0, 1]"},
        {"huge", {}, {"--texture-size", "16384", "--lmax", "4"}, "MiB, over the limit of 4096 MiB"},
    };
    for (const BadCase& c : cases) {
        const std::string in = shbake::fixtures::writeBoxOnPlane(dir + "/" + c.name + ".gltf", 1, c.faults);
        const std::string out = dir + "/" + c.name + ".glb";
        std::vector<std::string> args{"prt", in, "-o", out, "--per-texel", "--rays", "4"};
        args.insert(args.end(), c.args.begin(), c.args.end());
        const RunResult r = cli(args);
        EXPECT_EQ(r.status, 1) << c.name << "\n" << r;
        EXPECT_EQ(r.err, "shbake prt: error: " + in + ": " + r.err.substr(r.err.find(in) + in.size() + 2)) << c.name;
        EXPECT_NE(r.err.find(c.cause), std::string::npos) << c.name << ": " << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.name << ": " << r.err;
        EXPECT_LT(r.maxRssKiB, 512 * 1024) << c.name;  // refused before allocating
        EXPECT_FALSE(fs::exists(out)) << c.name;
        EXPECT_FALSE(fs::exists(dir + "/" + c.name + "_n0_m0_p0_0.exr")) << c.name;
    }
    // Usage errors (exit 2): a size out of range, texel options without --per-texel.
    const std::string good = shbake::fixtures::writeBoxOnPlane(dir + "/good.gltf", 1);
    for (const std::vector<std::string>& extra :
         {std::vector<std::string>{"--per-texel", "--texture-size", "0"}, {"--per-texel", "--texture-size", "16385"},
          {"--texture-size", "64"}, {"--uv", "1"}, {"--per-texel", "--texel-bits", "12"}}) {
        std::vector<std::string> args{"prt", good, "-o", dir + "/usage.glb"};
        args.insert(args.end(), extra.begin(), extra.end());
        const RunResult r = cli(args);
        EXPECT_EQ(r.status, 2) << r;
        EXPECT_FALSE(fs::exists(dir + "/usage.glb"));
    }
}

// The same bake for any thread count, byte for byte (glTF and EXR files).
TEST(PrtPerTexel, BitIdenticalForAnyThreadCount) {
    const std::string dir = shbake::test::tempDir("texel_threads");
    const std::string low = shbake::fixtures::writeBoxOnPlane(dir + "/low.gltf", 1);
    for (const char* threads : {"1", "2"}) {
        fs::create_directories(dir + "/" + threads);
        const RunResult r = cli({"--threads", threads, "prt", low, "-o", dir + "/" + threads + "/t.glb", "--per-texel", "--texture-size",
                                 "32", "--lmax", "2", "--rays", "32"});
        ASSERT_EQ(r.status, 0) << r;
    }
    EXPECT_EQ(shbake::test::readFile(dir + "/1/t.glb"), shbake::test::readFile(dir + "/2/t.glb"));
    EXPECT_EQ(shbake::test::readFile(dir + "/1/t_n1_m1_p0_2.exr"), shbake::test::readFile(dir + "/2/t_n1_m1_p0_2.exr"));
}
