// Determinism (SPEC §4, issue 7): the same inputs and options give
// bit-identical output files for --threads 1, 2 and 8 and across repeated
// runs. Compared byte for byte, whole files: metadata included, since a
// build system decides whether to rebuild by comparing files. When bytes
// differ the test also compares the pixels, so the message says whether the
// numbers or only the metadata (e.g. a time stamp) changed.
//
// evaluate renders through Mesa's rasteriser: repeated runs must match
// exactly; across --threads a difference of one 8-bit code value is
// tolerated (llvmpipe may bin and order work by its thread count; one code
// value is below what the PNG's quantisation can represent anyway).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include "process.h"

namespace fs = std::filesystem;
using shbake::test::readFile;
using shbake::test::tempDir;
using shbake::test::RunResult;

namespace {

const std::string kStudio = SHBAKE_SAMPLES "/studio.exr";
const std::string kSuzanne = SHBAKE_SAMPLES "/suzanne-draco.glb";
const std::vector<int> kThreads = {1, 2, 8};

bool hasCommand(const std::string& name) { return shbake::test::runShbake({"help", name}).status == 0; }

struct Pixels {
    int width = 0, height = 0, channels = 0;
    std::vector<float> values;
};

Pixels readPixels(const std::string& path) {
    Pixels p;
    auto in = OIIO::ImageInput::open(path);
    if (!in) return p;
    const OIIO::ImageSpec& spec = in->spec();
    p.width = spec.width, p.height = spec.height, p.channels = spec.nchannels;
    p.values.resize(std::size_t(p.width) * p.height * p.channels);
    if (!in->read_image(0, 0, 0, p.channels, OIIO::TypeFloat, p.values.data())) p.values.clear();
    return p;
}

bool isImage(const std::string& path) {
    const std::string e = fs::path(path).extension().string();
    return e == ".exr" || e == ".hdr" || e == ".png";
}

// The largest per-value difference, for the failure message.
double maxDifference(const Pixels& a, const Pixels& b) {
    if (a.values.size() != b.values.size()) return INFINITY;
    double d = 0;
    for (std::size_t i = 0; i < a.values.size(); ++i) d = std::max(d, double(std::abs(a.values[i] - b.values[i])));
    return d;
}

// What changed between two outputs of the same bake.
std::string difference(const std::string& a, const std::string& b) {
    if (!isImage(a)) return "the files differ";
    const Pixels pa = readPixels(a), pb = readPixels(b);
    const double d = maxDifference(pa, pb);
    if (d == 0) return "the pixels are identical: only metadata differs (iinfo -v both files)";
    return "pixels differ by up to " + std::to_string(d);
}

// Runs `args` (with {out}) once per thread count and once more with the
// first, and expects every output file byte-identical to the first.
// `tolerance` > 0 allows pixel differences up to it across thread counts
// (not across repeated runs).
void expectDeterministic(const std::string& name, const std::vector<std::string>& args, const std::string& outputName,
                         double tolerance = 0) {
    SCOPED_TRACE(name);
    const std::string dir = tempDir("determinism-" + name);
    std::vector<std::string> outputs;
    std::vector<int> runs = kThreads;
    runs.push_back(kThreads.front());  // a repeated run
    for (std::size_t i = 0; i < runs.size(); ++i) {
        const std::string out = dir + "/" + std::to_string(i) + "-threads" + std::to_string(runs[i]) + "-" + outputName;
        std::vector<std::string> a = {"-q", "--threads", std::to_string(runs[i])};
        for (const std::string& s : args) a.push_back(s == "{out}" ? out : s);
        shbake::test::RunOptions options;
        options.timeoutSeconds = 600;
        const RunResult r = shbake::test::runShbake(a, options);
        ASSERT_EQ(r.status, 0) << shbake::test::describe(a, r);
        outputs.push_back(out);
    }
    const std::string first = readFile(outputs.front());
    ASSERT_FALSE(first.empty());
    for (std::size_t i = 1; i < outputs.size(); ++i) {
        if (readFile(outputs[i]) == first) continue;
        const bool repeated = i == outputs.size() - 1;
        if (!repeated && tolerance > 0 && isImage(outputs[i]) &&
            maxDifference(readPixels(outputs.front()), readPixels(outputs[i])) <= tolerance)
            continue;
        ADD_FAILURE() << outputs[i] << " differs from " << outputs.front() << " ("
                      << (repeated ? "the same --threads, run again" : "--threads " + std::to_string(runs[i]) + " vs 1")
                      << "): " << difference(outputs.front(), outputs[i]);
    }
}

}  // namespace

TEST(Determinism, ProjectJson) {
    expectDeterministic("project", {"project", kStudio, "--lmax", "8", "-o", "{out}"}, "sh.json");
}

TEST(Determinism, ProjectWithWindowAndRotationAllFormats) {
    for (const std::string ext : {"json", "h", "glsl", "txt"})
        expectDeterministic("project-" + ext, {"project", kStudio, "--lmax", "6", "--window", "auto", "--rotate", "30,10,5", "-o", "{out}"},
                            "sh." + ext);
}

TEST(Determinism, Matrix) { expectDeterministic("matrix", {"matrix", kStudio, "-o", "{out}"}, "matrix.json"); }

TEST(Determinism, IrradianceShExr) {
    expectDeterministic("irradiance-sh", {"irradiance", kStudio, "--size", "256x128", "-o", "{out}"}, "irradiance.exr");
}

TEST(Determinism, IrradianceExactExr) {
    expectDeterministic("irradiance-exact", {"irradiance", kStudio, "--method", "exact", "--size", "32x16", "-o", "{out}"},
                        "irradiance.exr");
}

TEST(Determinism, IrradianceExactDownsampledCube) {
    expectDeterministic("irradiance-exact-cube", {"irradiance", kStudio, "--method", "exact", "--downsample", "2", "--output-layout",
                                                  "hcross", "--size", "16", "-o", "{out}"},
                        "cube.exr");
}

TEST(Determinism, IrradianceHdrAndPng) {
    expectDeterministic("irradiance-hdr", {"irradiance", kStudio, "-o", "{out}"}, "irradiance.hdr");
    expectDeterministic("irradiance-png", {"irradiance", kStudio, "-o", "{out}"}, "irradiance.png");
}

TEST(Determinism, Prt) {
    if (!hasCommand("prt")) GTEST_SKIP() << "shbake has no 'prt' command yet: its determinism is not tested";
    expectDeterministic("prt-shadowed", {"prt", kSuzanne, "--rays", "64", "-o", "{out}"}, "baked.glb");
    expectDeterministic("prt-unshadowed", {"prt", kSuzanne, "--transfer", "unshadowed", "-o", "{out}"}, "baked.glb");
    expectDeterministic("prt-interreflected",
                        {"prt", kSuzanne, "--transfer", "interreflected", "--rays", "32", "--bounces", "2", "-o", "{out}"},
                        "baked.glb");
    expectDeterministic("prt-random", {"prt", kSuzanne, "--sequence", "random", "--seed", "7", "--rays", "32", "-o", "{out}"},
                        "baked.gltf");
}

TEST(Determinism, Evaluate) {
    if (!hasCommand("evaluate")) GTEST_SKIP() << "shbake has no 'evaluate' command yet: its determinism is not tested";
    expectDeterministic("evaluate-png", {"evaluate", kSuzanne, "--light", kStudio, "--size", "128x128", "-o", "{out}"}, "render.png",
                        1.0 / 255);
}
