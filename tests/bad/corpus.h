// The bad-input corpus (issue 7, SPEC §4): files that are truncated,
// corrupt, absurdly large, of the wrong type, or inconsistent, each with what
// shbake must do with it. make_bad_corpus writes the files at test time
// (a ctest fixture) from small generated images and meshes and from
// samples/; tests/corpus_test.cpp walks each through every command that
// reads its kind. The cases here are the ones tests/cli_test.cpp and the
// library tests do not already run through the CLI.
#pragma once
#include <map>
#include <string>
#include <vector>

namespace shbake::corpus {

// Density: an OpenVDB file (volume --density); Texel: a glTF for a per-texel
// bake (prt --per-texel), whose UVs or sizes are what is wrong; Brdf: a MERL
// file (prt --brdf measured=).
enum class Kind { Probe, Sh, Gltf, Density, Texel, Brdf };

// What a command must do with the file.
enum class Expect {
    Error,    // exit 1, one line on stderr naming the file and the cause, no output
    Warning,  // exit 0, complete output, a warning line naming the file and the cause
    Reads,    // exit 0, complete output (the file is odd but well defined)
    Survives, // no crash, hang or partial output; an error or a complete output are both right
};

struct Case {
    std::string name;   // file name in the corpus folder
    Kind kind;
    Expect expect;
    // For Error and Warning: the message contains one of these (the cause,
    // in the words of the reader that finds it).
    std::vector<std::string> causes;
    std::string about;  // what is wrong with the file, for failure messages
    // Commands that treat the file differently (e.g. `info` counts NaN
    // pixels instead of stopping at the first): command id -> expectation.
    std::map<std::string, Expect> byCommand = {};
    // Settings of the commands that take them ("{args}" in
    // tests/corpus_test.cpp: a per-texel bake's --uv, --texture-size and
    // --lmax), in place of their defaults.
    std::vector<std::string> args = {};
};

// Every case, in a fixed order.
const std::vector<Case>& cases();

// Writes every case's file (and the files they refer to) into `dir`, which
// must exist and be empty; `samples` is the samples/ folder. The files a
// case refers to outside the corpus (for URIs that leave the folder) are
// written beside `dir`, in its parent.
void writeCorpus(const std::string& dir, const std::string& samples);

// Good inputs written alongside: a probe, an SH file and a mesh that each
// command accepts, for commands that take a second input (evaluate MESH
// --light PROBE): corpus folder + "/good/" + these names.
constexpr const char* kGoodProbe = "probe.exr";
constexpr const char* kGoodSh = "sh.json";
constexpr const char* kGoodMesh = "mesh.gltf";
constexpr const char* kGoodDensity = "density.vdb";
constexpr const char* kGoodTexel = "texel.gltf";
constexpr const char* kGoodBrdf = "brdf.binary";  // a MERL table of a constant BRDF

const char* kindName(Kind);
const char* expectName(Expect);

}  // namespace shbake::corpus
