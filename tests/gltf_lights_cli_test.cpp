// prt --ibl and --sun end to end (issue 18 item 5, issue 19's
// KHR_lights_punctual): Babylon.js's own glTF loader from npm reads
// EXT_lights_image_based (tests/babylon_ibl.mjs) and its harmonics give
// shbake's irradiance; glTF-Transform reads the KHR_lights_punctual light
// back (tests/punctual_lights.mjs) with the direction and irradiance
// `project --sun` gives; the Khronos validator reports no errors; bad input
// leaves no output.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "process.h"
#include "test_util.h"

using nlohmann::json;
using shbake::test::RunResult;

namespace {

const std::string kSuzanne = SHBAKE_SAMPLES "/suzanne-draco.glb";
const std::string kSky = SHBAKE_SAMPLES "/sky.exr";

RunResult cli(const std::vector<std::string>& args) { return shbake::test::runShbake(args); }

json node(const std::vector<std::string>& args) {
    shbake::test::RunOptions options;
    options.memoryCapMiB = 0;  // V8 reserves address space by the gigabyte
    std::vector<std::string> a{"node"};
    a.insert(a.end(), args.begin(), args.end());
    const RunResult r = shbake::test::runProgram("/usr/bin/env", a, options);
    if (r.status != 0) throw std::runtime_error(args[0] + ": " + r.err);
    return json::parse(r.out);
}

void expectValid(const std::string& file) {
    shbake::test::RunOptions options;
    options.memoryCapMiB = 0;
    const RunResult r = shbake::test::runProgram("/usr/bin/env", {"node", SHBAKE_VALIDATE, file}, options);
    EXPECT_EQ(r.status, 0) << r.out << r.err;
    EXPECT_NE(r.out.find(file + ": 0 errors"), std::string::npos) << r.out;
    std::printf("%s", r.out.c_str());
}

TEST(Ibl, BabylonLoadsItAndItsHarmonicsAreShbakes) {
    const std::string dir = shbake::test::tempDir("ibl-babylon");
    const std::string out = dir + "/suzanne-ibl.glb", sh = dir + "/sky.json";
    const RunResult bake = cli({"prt", kSuzanne, "--transfer", "unshadowed", "--lmax", "2", "--ibl", kSky, "--ibl-size", "16", "-o", out});
    ASSERT_EQ(bake.status, 0) << bake.err;
    ASSERT_EQ(cli({"-q", "project", kSky, "--lmax", "2", "-o", sh}).status, 0);
    const json b = node({SHBAKE_BABYLON_SCRIPT, SHBAKE_NPM, out, sh});
    std::printf("Babylon: %s\n", b.dump().c_str());
    // Doubles throughout (JSON keeps 17 digits; Babylon's Vector3 holds JS
    // numbers; its basis constants are Math.sqrt's): rounding only, ~1e-15.
    EXPECT_LT(b["shError"].get<double>(), 1e-9);
    // The controls: the root's mirror ignored, the harmonics convolved twice.
    EXPECT_GT(b["mirrorControl"].get<double>(), 0.05);
    EXPECT_GT(b["scaleControl"].get<double>(), 0.05);
    // 16^2 and 8^2 faces; lodGenerationScale (N - 1)/log2(S) = 1/4.
    EXPECT_DOUBLE_EQ(b["lodGenerationScale"].get<double>(), 0.25);
    ASSERT_EQ(b["mips"].size(), 2u);
    for (int m = 0; m < 2; ++m) {
        ASSERT_EQ(b["mips"][m].size(), 6u);
        for (const json& face : b["mips"][m]) EXPECT_EQ(face, json({16 >> m, 16 >> m, 8, 6}));  // 8-bit RGBA
    }
    expectValid(out);
}

TEST(Ibl, SunIsAPunctualLight) {
    const std::string dir = shbake::test::tempDir("ibl-sun");
    const std::string out = dir + "/suzanne-sun.glb", sh = dir + "/sky-sun.json";
    const RunResult bake = cli({"prt", kSuzanne, "--transfer", "unshadowed", "--lmax", "2", "--ibl", kSky, "--ibl-size", "8",
                                "--sun", "1", "-o", out});
    ASSERT_EQ(bake.status, 0) << bake.err;
    ASSERT_EQ(cli({"-q", "project", kSky, "--lmax", "2", "--sun", "1", "-o", sh}).status, 0);
    const json want = json::parse(shbake::test::readFile(sh))["lights"];
    const json got = node({SHBAKE_PUNCTUAL_SCRIPT, SHBAKE_NPM, out});
    std::printf("glTF-Transform: %s\nproject --sun 1: %s\n", got.dump().c_str(), want.dump().c_str());
    ASSERT_EQ(got.size(), 1u);
    ASSERT_EQ(want.size(), 1u);
    EXPECT_EQ(got[0]["type"], "directional");
    const double intensity = got[0]["intensity"].get<double>();
    for (int k = 0; k < 3; ++k) {
        // The node's rotation is stored as float32 by glTF-Transform's
        // reader (Float32Array matrices): 1e-6.
        EXPECT_NEAR(got[0]["direction"][k].get<double>(), want[0]["direction"][k].get<double>(), 1e-6);
        const double e = want[0]["irradiance"][k].get<double>();
        EXPECT_NEAR(got[0]["color"][k].get<double>() * intensity, e, 1e-6 * e) << k;  // float32 colour, 1e-6 relative
    }
    // The negative control: the direction the light travels (−toward) is not it.
    double dot = 0;
    for (int k = 0; k < 3; ++k) dot += got[0]["direction"][k].get<double>() * want[0]["direction"][k].get<double>();
    EXPECT_GT(dot, 0.999999);
    expectValid(out);
}

TEST(Ibl, BadInputWritesNothing) {
    const std::string dir = shbake::test::tempDir("ibl-bad");
    const std::string out = dir + "/out.glb", bad = dir + "/not-a-probe.exr";
    shbake::test::writeFile(bad, "not an EXR");
    RunResult r = cli({"prt", kSuzanne, "--transfer", "unshadowed", "--ibl", bad, "-o", out});
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out));
    r = cli({"prt", kSuzanne, "--transfer", "unshadowed", "--ibl", kSky, "--ibl-size", "24", "-o", out});
    EXPECT_EQ(r.status, 2) << r.err;
    r = cli({"prt", kSuzanne, "--transfer", "unshadowed", "--sun", "1", "-o", out});
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out));
    // An input that has EXT_lights_image_based already: refused, not merged.
    const std::string first = dir + "/first.glb", second = dir + "/second.glb";
    ASSERT_EQ(cli({"-q", "prt", kSuzanne, "--transfer", "unshadowed", "--lmax", "0", "--ibl", kSky, "--ibl-size", "8", "-o", first}).status, 0);
    r = cli({"-q", "prt", first, "--transfer", "unshadowed", "--lmax", "0", "--ibl", kSky, "--ibl-size", "8", "-o", second});
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("already has EXT_lights_image_based"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(second));
}

}  // namespace
