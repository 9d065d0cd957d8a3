// `shbake volume` end to end: a grid in the sample scene (header, data file,
// round trip, --threads invariance, half precision), media from raw and
// OpenVDB files, and bad input (issue 17, item 6): missing and corrupt VDB,
// 10^9-voxel claims, bounds of zero volume, no geometry inside the bounds,
// bad usage. Few points and few rays: the bake's numbers are volume_test's.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenImageIO/imageio.h>

#include "shbake/lighting/coefficients.h"
#include "shbake/core/output.h"
#include "shbake/transfer/volume.h"
#include "shbake/mesh/volume_format.h"
#include "process.h"
#include "test_util.h"

namespace fs = std::filesystem;
using nlohmann::json;
using namespace shbake;

namespace {

using Result = test::RunResult;
using test::readFile;

Result cli(const std::vector<std::string>& args) { return test::runShbake(args); }

const std::string kSuzanne = SHBAKE_SAMPLES "/suzanne-draco.glb";

bool oneLine(const std::string& s) { return !s.empty() && s.back() == '\n' && std::count(s.begin(), s.end(), '\n') == 1; }

// An error: exit 1, one line naming `file`, nothing written into `dir`
// but the inputs there.
void expectError(const Result& r, const std::string& file, const std::string& cause, const std::string& dir,
                 std::size_t inputsInDir) {
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(oneLine(r.err)) << r;
    EXPECT_NE(r.err.find(file), std::string::npos) << r;
    EXPECT_NE(r.err.find(cause), std::string::npos) << r;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(std::size_t(std::distance(fs::directory_iterator(dir), fs::directory_iterator())), inputsInDir) << dir;
}

std::string writeRaw(const std::string& path, const std::vector<float>& v) {
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 4));
    return path;
}

}  // namespace

TEST(VolumeCli, BakesAGridInTheSampleScene) {
    const std::string dir = test::tempDir("volume_cli_scene");
    const Result r = cli({"volume", kSuzanne, "--grid", "4x3x2", "--rays", "16", "-o", dir + "/g.json"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_EQ(r.out, "");
    EXPECT_TRUE(oneLine(r.err)) << r;  // the summary
    const VolumeGridData g = readVolumeGrid(dir + "/g.json");
    EXPECT_EQ(g.header["schema"], "shbake-prt/1");
    EXPECT_EQ(g.header["encoding"], "volume-grid");
    EXPECT_EQ(g.header["data"]["uri"], "g.bin");
    EXPECT_EQ(g.layout.size, (std::array<int, 3>{4, 3, 2}));
    EXPECT_EQ(g.layout.valuesPerPoint, 81);
    EXPECT_EQ(g.layout.textures(), 21);
    EXPECT_EQ(fs::file_size(dir + "/g.bin"), g.layout.byteLength());
    EXPECT_EQ(g.header["data"]["byteLength"], g.layout.byteLength());
    EXPECT_EQ(g.header["rays"], 16);
    // Auto bounds: the scene's.
    const Scene scene = loadScene(kSuzanne, {});
    for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(g.layout.boundsMin[a], scene.boundsMin[a]);
        EXPECT_EQ(g.layout.boundsMax[a], scene.boundsMax[a]);
    }
    // Every point has a value: valid or filled, never both.
    for (std::uint8_t f : g.flags) EXPECT_EQ(((f & kVolumeValid) != 0) + ((f & kVolumeFilled) != 0), 1) << int(f);
    // The same bake on 1 and 3 threads, as half floats: the data files are identical.
    const Result one = cli({"--threads", "1", "volume", kSuzanne, "--grid", "4x3x2", "--rays", "16", "--precision", "half",
                            "-o", dir + "/one.json"});
    const Result three = cli({"--threads", "3", "volume", kSuzanne, "--grid", "4x3x2", "--rays", "16", "--precision", "half",
                              "-o", dir + "/three.json"});
    ASSERT_EQ(one.status, 0) << one;
    ASSERT_EQ(three.status, 0) << three;
    EXPECT_EQ(readFile(dir + "/one.bin"), readFile(dir + "/three.bin"));
    EXPECT_EQ(fs::file_size(dir + "/one.bin"), 24u * 21 * 4 * 2 + 24);
    // Half: the float bake's values to binary16 rounding (2^-11 relative, and 6e-8 absolute near 0).
    const VolumeGridData h = readVolumeGrid(dir + "/one.json");
    for (std::size_t k = 0; k < g.values.size(); ++k)
        ASSERT_NEAR(h.values[k], g.values[k], std::abs(g.values[k]) * 4.9e-4 + 6e-8) << k;
}

// A slab of constant density from a raw file and from an OpenVDB file: the
// same medium, so the same bake. Without self-shadowing t_0 would be Y00.
TEST(VolumeCli, MediumFromRawAndVdb) {
    const std::string dir = test::tempDir("volume_cli_medium");
    DensityGrid d;
    d.size = {2, 2, 2};
    d.boundsMin = {-1, -1, -1}, d.boundsMax = {1, 1, 1};
    d.density = {1, 2, 3, 4, 4, 3, 2, 1};
    writeRaw(dir + "/d.raw", d.density);
    writeVdbDensity(dir + "/d.vdb", d);
    const DensityGrid back = readVdbDensity(dir + "/d.vdb");
    EXPECT_EQ(back.size, d.size);
    EXPECT_EQ(back.density, d.density);
    for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(back.boundsMin[a], -1, 1e-6);  // float rounding of the transform
        EXPECT_NEAR(back.boundsMax[a], 1, 1e-6);
    }
    const Result raw = cli({"volume", "--density", dir + "/d.raw", "--density-grid", "2x2x2", "--bounds", "-1,-1,-1,1,1,1",
                            "--phase", "iso", "--grid", "2x2x2", "--rays", "32", "--sigma", "2", "-o", dir + "/raw.json"});
    ASSERT_EQ(raw.status, 0) << raw;
    const Result vdb = cli({"volume", "--density", dir + "/d.vdb", "--phase", "iso", "--grid", "2x2x2", "--rays", "32",
                            "--sigma", "2", "-o", dir + "/vdb.json"});
    ASSERT_EQ(vdb.status, 0) << vdb;
    const VolumeGridData a = readVolumeGrid(dir + "/raw.json"), b = readVolumeGrid(dir + "/vdb.json");
    EXPECT_EQ(a.layout.valuesPerPoint, 9);
    EXPECT_EQ(a.header["medium"]["phase"], "iso");
    ASSERT_EQ(a.values.size(), b.values.size());
    for (std::size_t k = 0; k < a.values.size(); ++k) EXPECT_NEAR(a.values[k], b.values[k], 1e-5) << k;  // bounds' float rounding
    const double y00 = 0.5 / std::sqrt(std::numbers::pi);
    for (std::size_t p = 0; p < 8; ++p) EXPECT_LT(a.values[p * 9], 0.8 * y00);
    // hg=G: a matrix per point.
    const Result hg = cli({"volume", "--density", dir + "/d.vdb", "--phase", "hg=0.5", "--grid", "1x1x1", "--rays", "8", "-o",
                           dir + "/hg.json"});
    ASSERT_EQ(hg.status, 0) << hg;
    EXPECT_EQ(readVolumeGrid(dir + "/hg.json").layout.valuesPerPoint, 81);
}

TEST(VolumeCli, BadInput) {
    const std::string dir = test::tempDir("volume_cli_bad");
    const std::string out = dir + "/out";
    fs::create_directory(out);
    const std::string o = out + "/g.json";
    // A missing and a corrupt VDB; a truncated one.
    expectError(cli({"volume", "--density", dir + "/missing.vdb", "--phase", "iso", "-o", o}), "missing.vdb", "no such file", out, 0);
    std::ofstream(dir + "/garbage.vdb") << "this is not an OpenVDB file, only text long enough to look like a header";
    expectError(cli({"volume", "--density", dir + "/garbage.vdb", "--phase", "iso", "-o", o}), "garbage.vdb",
                "not a readable OpenVDB file", out, 0);
    DensityGrid d;
    d.size = {4, 4, 4};
    d.boundsMax = {1, 1, 1};
    d.density.assign(64, 1.0f);
    writeVdbDensity(dir + "/good.vdb", d);
    const std::string good = readFile(dir + "/good.vdb");
    std::ofstream(dir + "/truncated.vdb", std::ios::binary) << good.substr(0, good.size() / 2);
    const Result t = cli({"volume", "--density", dir + "/truncated.vdb", "--phase", "iso", "-o", o});
    expectError(t, "truncated.vdb", "", out, 0);
    // Grids claiming 10^9 points or voxels: refused before allocating.
    const Result huge = cli({"volume", kSuzanne, "--grid", "1000x1000x1000", "-o", o});
    EXPECT_EQ(huge.status, 2) << huge;
    EXPECT_NE(huge.err.find("1000000000 points"), std::string::npos) << huge;
    const Result hugeRaw = cli({"volume", "--density", writeRaw(dir + "/small.raw", {1, 2}), "--density-grid",
                                "1000x1000x1000", "--bounds", "0,0,0,1,1,1", "--phase", "iso", "-o", o});
    EXPECT_EQ(hugeRaw.status, 2) << hugeRaw;
    // A raw file of the wrong size, a negative density.
    expectError(cli({"volume", "--density", dir + "/small.raw", "--density-grid", "2x2x2", "--bounds", "0,0,0,1,1,1", "--phase",
                     "iso", "-o", o}),
                "small.raw", "holds 8 bytes", out, 0);
    writeRaw(dir + "/negative.raw", {1, -1});
    expectError(cli({"volume", "--density", dir + "/negative.raw", "--density-grid", "2x1x1", "--bounds", "0,0,0,1,1,1",
                     "--phase", "iso", "-o", o}),
                "negative.raw", "not a finite value >= 0", out, 0);
    // Bounds of zero volume.
    expectError(cli({"volume", kSuzanne, "--bounds", "0,0,0,0,1,1", "-o", o}), "suzanne-draco.glb", "zero volume", out, 0);
    // No geometry inside the bounds: a warning, and the open sky (M = I) everywhere.
    const Result open = cli({"volume", kSuzanne, "--bounds", "100,100,100,101,101,101", "--grid", "2x2x2", "--rays", "8", "-o", o});
    ASSERT_EQ(open.status, 0) << open;
    EXPECT_NE(open.err.find("no triangle of the scene is inside the bounds"), std::string::npos) << open;
    EXPECT_NE(open.err.find("suzanne-draco.glb"), std::string::npos) << open;
    fs::remove(o), fs::remove(out + "/g.bin");
    // Usage.
    for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
             {"volume", "-o", o},                                      // neither a scene nor a medium
             {"volume", kSuzanne},                                     // no -o
             {"volume", kSuzanne, "-o", out + "/g.bin"},               // not .json
             {"volume", kSuzanne, "--phase", "iso", "-o", o},          // a phase without a medium
             {"volume", "--density", dir + "/good.vdb", "-o", o},      // a medium without a phase
             {"volume", "--density", dir + "/small.raw", "--phase", "iso", "--bounds", "0,0,0,1,1,1", "-o", o},  // no --density-grid
             {"volume", kSuzanne, "--phase", "hg=1", "-o", o},
             {"volume", kSuzanne, "--bounds", "0,0,0,1,1", "-o", o},
             {"volume", kSuzanne, "--lmax", "5", "-o", o},
         }) {
        const Result r = cli(args);
        EXPECT_EQ(r.status, 2) << r;
        EXPECT_TRUE(oneLine(r.err)) << r;
    }
    EXPECT_TRUE(fs::is_empty(out));
    // The output may not be an input.
    const Result over = cli({"volume", "--density", dir + "/good.vdb", "--phase", "iso", "-o", dir + "/good.json"});
    ASSERT_EQ(over.status, 0) << over;  // good.bin is not good.vdb
    writeRaw(dir + "/w.bin", std::vector<float>(8, 1.0f));
    const Result self = cli({"volume", "--density", dir + "/w.bin", "--density-grid", "2x2x2", "--bounds", "0,0,0,1,1,1",
                             "--phase", "iso", "-o", dir + "/w.json"});
    EXPECT_EQ(self.status, 1) << self;  // w.json's data would be w.bin, the input
    EXPECT_FALSE(fs::exists(dir + "/w.json"));
}

namespace {

// An EXR's RGBA floats (OpenImageIO).
std::vector<float> readPixels(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) return {};
    const OIIO::ImageSpec& spec = in->spec();
    std::vector<float> px(std::size_t(spec.width) * spec.height * spec.nchannels);
    in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeFloat, px.data());
    return px;
}

}  // namespace

// evaluate --grid: per vertex (grid_light.h; the numbers: volume_test's
// GridLight). A grid in the open (M = I) lights the mesh as distant
// lighting does through unshadowed transfer, also with the light turned:
// the image of `prt --transfer unshadowed` (R L through z_v = T_v, up to
// float rounding). In the sample scene's grid the image differs from the
// plain one. With --shading matrix (and for glossy and per-texel
// primitives) the grid lights the mesh at --at only: L' = M(at) L, the same
// image, bit for bit, as from an SH file holding L'.
TEST(VolumeCli, EvaluateLightsAMeshByTheGrid) {
    const std::string dir = test::tempDir("volume_cli_evaluate");
    ASSERT_EQ(cli({"project", SHBAKE_SAMPLES "/studio.exr", "--lmax", "2", "-o", dir + "/L.json"}).status, 0);
    const Result bake = cli({"volume", kSuzanne, "--grid", "4x4x4", "--rays", "64", "-o", dir + "/g.json"});
    ASSERT_EQ(bake.status, 0) << bake;
    const VolumeGridData g = readVolumeGrid(dir + "/g.json");
    const Float3 at{0.1f, -0.2f, 0.3f};
    SHCoefficients L = readCoefficientsJson(dir + "/L.json");
    SHCoefficients Lp = L;
    Lp.rgb = incidentRadianceAt(g, L.rgb, at);
    writeOutput(dir + "/Lp.json", toJson(Lp, minIrradiance(Lp, 64)));
    const std::vector<std::string> common{"--size", "32x32", "--samples", "1"};
    auto evaluate = [&](std::vector<std::string> args, const std::string& out) {
        args.insert(args.begin(), {"evaluate", kSuzanne});
        args.insert(args.end(), common.begin(), common.end());
        args.insert(args.end(), {"-o", dir + "/" + out});
        const Result r = cli(args);
        EXPECT_EQ(r.status, 0) << r;
        return readPixels(dir + "/" + out);
    };
    const auto viaGrid = evaluate({"--light", dir + "/L.json", "--grid", dir + "/g.json", "--at", "0.1,-0.2,0.3", "--shading",
                                   "matrix"},
                                  "grid.exr");
    const auto viaSh = evaluate({"--light", dir + "/L.json", "--shading", "matrix"}, "plain-matrix.exr");
    ASSERT_FALSE(viaGrid.empty());
    EXPECT_EQ(viaGrid, evaluate({"--light", dir + "/Lp.json", "--shading", "matrix"}, "lp.exr"));
    EXPECT_NE(viaGrid, viaSh);  // the scene's shadowing changes the light at that point
    const auto perVertex = evaluate({"--light", dir + "/L.json", "--grid", dir + "/g.json"}, "vertex.exr");
    ASSERT_EQ(perVertex.size(), viaSh.size());
    EXPECT_NE(perVertex, viaSh);
    // --bounces: a matrix per colour channel (3n² values), the header's
    // interreflection entry; evaluate lights the mesh by it as
    // incidentRadianceAt says (the numbers: volume_test's floor).
    const Result bounced = cli({"volume", kSuzanne, "--grid", "2x2x2", "--rays", "32", "--bounces", "2", "-o", dir + "/b.json"});
    ASSERT_EQ(bounced.status, 0) << bounced;
    EXPECT_NE(bounced.err.find("bounce rays"), std::string::npos) << bounced;
    const VolumeGridData gb = readVolumeGrid(dir + "/b.json");
    EXPECT_EQ(gb.layout.valuesPerPoint, 3 * 81);
    EXPECT_EQ(gb.header["interreflection"]["maxBounces"].get<int>(), 2);
    EXPECT_GT(gb.header["interreflection"]["bounceRays"].get<int>(), 0);
    Lp.rgb = incidentRadianceAt(gb, L.rgb, at);
    writeOutput(dir + "/Lb.json", toJson(Lp, minIrradiance(Lp, 64)));
    EXPECT_EQ(evaluate({"--light", dir + "/L.json", "--grid", dir + "/b.json", "--at", "0.1,-0.2,0.3", "--shading", "matrix"},
                       "b.exr"),
              evaluate({"--light", dir + "/Lb.json", "--shading", "matrix"}, "lb.exr"));
    EXPECT_EQ(cli({"volume", "--density", dir + "/L.json", "--bounces", "1", "--phase", "iso", "--bounds", "0,0,0,1,1,1",
                   "--density-grid", "1x1x1", "-o", dir + "/x.json"}).status,
              2);  // a medium: usage
    // The open sky: a grid far from the mesh, sampled inside it.
    ASSERT_EQ(cli({"volume", kSuzanne, "--bounds", "100,100,100,101,101,101", "--grid", "2x2x2", "--rays", "8", "-o",
                   dir + "/open.json"}).status,
              0);
    const auto open = evaluate({"--light", dir + "/L.json", "--grid", dir + "/open.json", "--at", "100.5,100.5,100.5",
                                "--rotate-y", "70"},
                               "open.exr");
    ASSERT_EQ(cli({"prt", kSuzanne, "--transfer", "unshadowed", "--lmax", "2", "-o", dir + "/unshadowed.glb"}).status, 0);
    const auto turned = [&] {
        std::vector<std::string> args{"evaluate", dir + "/unshadowed.glb", "--light", dir + "/L.json", "--rotate-y", "70",
                                      "-o", dir + "/turned.exr"};
        args.insert(args.end(), common.begin(), common.end());
        EXPECT_EQ(cli(args).status, 0);
        return readPixels(dir + "/turned.exr");
    }();
    ASSERT_EQ(open.size(), turned.size());
    double worst = 0;
    for (std::size_t k = 0; k < open.size(); ++k) worst = std::max(worst, double(std::abs(open[k] - turned[k])));
    EXPECT_LT(worst, 1e-5);  // z_v = T_v in float, the sums in another order: rounding only
    // Usage: --at without --grid.
    EXPECT_EQ(cli({"evaluate", kSuzanne, "--light", dir + "/L.json", "--at", "0,0,0", "-o", dir + "/x.exr"}).status, 2);
}

// evaluate --medium, no mesh: the camera frames the grid; with no light the
// centre pixel (on the axis, --pitch 0) is the background times
// exp(−σ ρ 2) (the box's depth 2); the march once per view and per frame
// give the same image; a scene's grid is refused. (The march's numbers are
// volume_medium_test's.)
TEST(VolumeCli, EvaluateRayMarchesAMedium) {
    const std::string dir = test::tempDir("volume_cli_medium");
    const std::vector<float> density(64, 2.0f);
    std::ofstream(dir + "/d.raw", std::ios::binary).write(reinterpret_cast<const char*>(density.data()), 256);
    const Result bake = cli({"volume", "--density", dir + "/d.raw", "--density-grid", "4x4x4", "--bounds", "-1,-1,-1,1,1,1",
                             "--sigma", "0.5", "--phase", "iso", "--grid", "4x4x4", "--rays", "16", "-o", dir + "/m.json"});
    ASSERT_EQ(bake.status, 0) << bake;
    ASSERT_EQ(cli({"project", SHBAKE_SAMPLES "/studio.exr", "--lmax", "2", "-o", dir + "/L.json"}).status, 0);
    SHCoefficients dark = readCoefficientsJson(dir + "/L.json");
    for (auto& c : dark.rgb) c = {0, 0, 0};
    writeOutput(dir + "/dark.json", toJson(dark, minIrradiance(dark, 64)));
    auto evaluate = [&](std::vector<std::string> args, const std::string& out) {
        args.insert(args.begin(), {"evaluate", "--medium", dir + "/m.json", "--size", "33x33", "--samples", "1", "--pitch", "0"});
        args.insert(args.end(), {"-o", dir + "/" + out});
        const Result r = cli(args);
        EXPECT_EQ(r.status, 0) << r;
        return readPixels(dir + "/" + out);
    };
    const auto dim = evaluate({"--light", dir + "/dark.json", "--background", "0.2,0.5,1"}, "dark.exr");
    ASSERT_EQ(dim.size(), 33u * 33 * 4);
    const std::size_t centre = (16 * 33 + 16) * 4;
    EXPECT_NEAR(dim[centre + 2], std::exp(-2.0), 1e-6);  // float pixels: rounding only
    EXPECT_NEAR(dim[centre + 0], 0.2 * std::exp(-2.0), 1e-6);
    EXPECT_NEAR(dim[centre + 3], 1.0, 1e-6);
    EXPECT_NEAR(dim[2], 1.0, 1e-6);  // a corner misses the box: the background
    const auto lit = evaluate({"--light", dir + "/L.json", "--background", "0.2,0.5,1", "--pipeline", "forward"}, "f.exr");
    const auto view = evaluate({"--light", dir + "/L.json", "--background", "0.2,0.5,1", "--pipeline", "visibility"}, "v.exr");
    ASSERT_EQ(lit.size(), view.size());
    double worst = 0;
    for (std::size_t k = 0; k < lit.size(); ++k) worst = std::max(worst, double(std::abs(lit[k] - view[k])));
    EXPECT_LT(worst, 2e-5);  // the same sums in another order (volume_medium_test)
    EXPECT_GT(std::abs(lit[centre] - dim[centre]), 1e-3);  // the light scatters toward the eye
    // Multiple scattering passes: in the header, with how fast they converged
    // (their numbers: volume_medium_test).
    const Result ms = cli({"volume", "--density", dir + "/d.raw", "--density-grid", "4x4x4", "--bounds", "-1,-1,-1,1,1,1",
                           "--sigma", "0.5", "--phase", "iso", "--grid", "4x4x4", "--rays", "16", "--scatter-passes", "3",
                           "-o", dir + "/ms.json"});
    ASSERT_EQ(ms.status, 0) << ms;
    const json header = json::parse(readFile(dir + "/ms.json"));
    EXPECT_EQ(header["medium"]["scatterPassChange"].size(), 3u);
    EXPECT_LT(header["medium"]["scatterPassChange"][2].get<double>(), header["medium"]["scatterPassChange"][0].get<double>());
    // Henyey-Greenstein too (its numbers: volume_medium_test); a scene grid
    // has no medium to scatter in.
    const Result hg = cli({"volume", "--density", dir + "/d.raw", "--density-grid", "4x4x4", "--bounds", "-1,-1,-1,1,1,1",
                           "--phase", "hg=0.3", "--grid", "3x3x3", "--rays", "16", "--scatter-passes", "2", "-o",
                           dir + "/hg.json"});
    ASSERT_EQ(hg.status, 0) << hg;
    const json hgHeader = json::parse(readFile(dir + "/hg.json"));
    EXPECT_EQ(hgHeader["medium"]["scatterPassChange"].size(), 2u);
    EXPECT_NE(hgHeader["quantity"].get<std::string>().find("multiple-scattering"), std::string::npos);
    EXPECT_EQ(cli({"volume", kSuzanne, "--grid", "2x2x2", "--rays", "8", "--scatter-passes", "2", "-o", dir + "/s.json"}).status,
              2);
    // A scene's grid has no medium.
    ASSERT_EQ(cli({"volume", kSuzanne, "--bounds", "100,100,100,101,101,101", "--grid", "2x2x2", "--rays", "8", "-o",
                   dir + "/scene.json"}).status,
              0);
    const Result r = cli({"evaluate", "--medium", dir + "/scene.json", "--light", dir + "/L.json", "-o", dir + "/x.exr"});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(oneLine(r.err)) << r;
    EXPECT_NE(r.err.find("scene's grid"), std::string::npos) << r;
    EXPECT_FALSE(fs::exists(dir + "/x.exr"));
    // Neither a mesh nor a medium: usage.
    EXPECT_EQ(cli({"evaluate", "--light", dir + "/L.json", "-o", dir + "/y.exr"}).status, 2);
}
