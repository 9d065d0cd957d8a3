// What every command of the CLI shares: the exit codes, the global settings,
// the probe options, and the registration of each command (one file each).
#pragma once
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "shbake/lighting/coefficients.h"
#include "shbake/core/error.h"
#include "shbake/mesh/gltf.h"
#include "shbake/probe/probe.h"
#include "shbake/lighting/projection.h"
#include "shbake/quality/quality.h"
#include "shbake/core/rotation.h"
#include "shbake/core/sh.h"
#include "shbake/lighting/basis.h"
#include "shbake/lighting/sun.h"
#include "shbake/mesh/volume_format.h"
#include "shbake/render/grid_light.h"

namespace shbake::cli {

// Exit status of shbake (the same table is in shbake(1)).
enum ExitCode {
    kExitOk = 0,       ///< success
    kExitFailure = 1,  ///< bad input, I/O error: nothing was written
    kExitUsage = 2,    ///< unknown command or option, bad option value
    kExitQualityGate = 3,  ///< a quality gate failed: --max-error exceeded, --lmax auto or report found nothing within --tolerance
};

// The whole command line: parses argv, runs the command, returns its exit
// status. main() is this; the tests' fork server (tests/launcher.cpp) too.
int run(int argc, char** argv);

// A usage error found after parsing (exit 2), e.g. a missing probe.
struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// A quality gate that failed (exit 3): --max-error exceeded, or --lmax auto
// found no lmax within --tolerance. Nothing is written.
struct QualityGateFailure : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// Global options (shbake(1)).
struct GlobalSettings {
    bool quiet = false;    // -q: errors only
    bool verbose = false;  // -v: details on stderr
    int threads = 0;       // --threads: 0 = all cores
};

// Diagnostics go to stderr, prefixed with the command; stdout is for results.
struct Context {
    GlobalSettings global;
    std::string command;
    void warn(const std::string& message) const;    // unless -q
    void note(const std::string& message) const;    // unless -q: the closing summary
    void detail(const std::string& message) const;  // only with -v
};

// A command registers its options into a settings struct it owns and stores
// the function that runs it once parsing succeeded.
using Runner = std::function<int(const Context&)>;
void registerProject(CLI::App& app, Runner& run);
void registerMatrix(CLI::App& app, Runner& run);
void registerInfo(CLI::App& app, Runner& run);
void registerPrt(CLI::App& app, Runner& run);
void registerIrradiance(CLI::App& app, Runner& run);
void registerReport(CLI::App& app, Runner& run);
void registerEvaluate(CLI::App& app, Runner& run);
void registerVolume(CLI::App& app, Runner& run);

// evaluate --grid GRID.json --at X,Y,Z (tools/volume.cpp): a matrix grid of
// `shbake volume` and where the mesh stands in it (--at: its bounding box's
// centre moved there; default: where it is), lit per vertex (grid_light.h):
// unless `shading` is Matrix, primitives without transfer get the
// unshadowed one (addUnshadowedTransfer). The grid's files join `files`.
struct GridLight {
    std::shared_ptr<const VolumeGridData> grid;  // null: no --grid
    Float3 at{0, 0, 0};
    std::shared_ptr<const GridVertexLight> vertices;
};
GridLight loadGridLight(const Context& ctx, const std::string& path, const std::string& at, RenderScene& rs,
                        Shading shading, std::vector<std::string>& files);
// A frame's grid lighting (its time added to `timing`'s lighting and total):
// the per-vertex radiance (gridVertexRadiance) for the primitives with
// diffuse transfer, and for the others (glossy, per-texel, --shading matrix)
// the lighting L'' that the renderer, turning it by `rotation`, makes the
// incident radiance at --at, M(at) (rotation L): L'' = rotation⁻¹ M(at)
// rotation L (M interpolated by sampleVolumeGrid; bands past the grid's lmax
// dropped), so a probe background still turns with the light.
void lightByGrid(Renderer& renderer, const GridLight& g, const SHCoefficients& light, const Mat3& rotation,
                 FrameTiming& timing);

// --colorspace, --nonfinite, --layout, --faces, --max-pixels: every command
// that reads a probe.
void addProbeOptions(CLI::App& cmd, ProbeOptions& options);
// --allow-external-uris, --max-vertices: every command that reads a glTF.
// `what` names the file in the help ("the glTF", "a glTF").
void addGltfOptions(CLI::App& cmd, GltfOptions& options, const std::string& what = "the glTF");

// The probe's name for messages: PROBE, or the first face of --faces.
// Throws UsageError when neither or both are given.
std::string probeName(const std::string& path, const ProbeOptions& options);
// Every file a probe argument reads (PROBE, or the six faces).
std::vector<std::string> probeFiles(const std::string& path, const ProbeOptions& options);

// --depfile FILE: every command that writes a file. writeDepfile writes, once
// the output is complete, "OUTPUT: INPUT ..." (Make and Ninja syntax) into
// FILE: `inputs` and, when `colour` (the command converted colour spaces),
// the OpenColorIO config and its LUTs. Nothing when `depfile` is empty.
void addDepfileOption(CLI::App& cmd, std::string& depfile);
// The usage check, before any work: a depfile needs an output file.
void checkDepfile(const std::string& depfile, const std::string& output);
void writeDepfile(const std::string& depfile, const std::string& output, std::vector<std::string> inputs, bool colour);

// The one way an option takes a value: `parse` turns the text into the
// value or throws Error("", cause). The option's check and its store both
// call it, so they cannot disagree, and a bad value is a usage error that
// names the option (exit 2), found while the command line is parsed, before
// any work.
// The CLI11 check of an option whose value `parse` reads: its Error's cause,
// or "" when the text parses.
template <class Parse>
auto parsedCheck(Parse parse) {
    return [parse](const std::string& v) {
        try {
            parse(v);
            return std::string();
        } catch (const Error& e) {
            return e.cause();
        }
    };
}

template <class T>
CLI::Option* addParsedOption(CLI::App& cmd, const std::string& flags, T& target,
                             std::function<T(const std::string&)> parse, const std::string& help,
                             const std::string& typeName) {
    return cmd.add_option_function<std::string>(flags, [&target, parse](const std::string& v) { target = parse(v); }, help)
        ->type_name(typeName)
        ->check(parsedCheck(parse));
}

// An option taking one of the names of `names`, and nothing else (CLI11's
// CheckedTransformer would also take the enum's numbers: "--transfer 2").
// The help ends with "Default: " and the name of target's value, when
// `names` has one (else the help says the default itself).
template <class E>
CLI::Option* addEnumOption(CLI::App& cmd, const std::string& flag, E& target, const std::map<std::string, E>& names,
                           const std::string& help) {
    std::string list, defaultName;
    for (const auto& entry : names) {
        list += (list.empty() ? "" : ", ") + entry.first;
        if (entry.second == target) defaultName = entry.first;
    }
    return addParsedOption<E>(
        cmd, flag, target,
        [names, list](const std::string& v) {
            const auto it = names.find(v);
            if (it == names.end()) throw Error("", "takes one of " + list + ", not '" + v + "'");
            return it->second;
        },
        defaultName.empty() ? help : help + ". Default: " + defaultName, "NAME");
}

// A relative error or tolerance as written on a command line: "0.01" or
// "1%" (both 0.01). Throws Error("", ...) unless finite and ≥ 0.
double parseFraction(const std::string& text);
// An option taking such a fraction; a default value is printed in the help
// by the caller (fractionText).
CLI::Option* addFractionOption(CLI::App& cmd, const std::string& flag, double& target, const std::string& help);
CLI::Option* addFractionOption(CLI::App& cmd, const std::string& flag, std::optional<double>& target, const std::string& help);
// A fraction as the help and the messages print it: 0.01 -> "1%".
std::string fractionText(double fraction);

// --rotate, --rotate-y: how a command turns the lighting (shbake(1)).
struct RotationSettings {
    std::vector<double> rotate;  // yaw, pitch, roll in degrees; empty when not given
    double rotateY = 0;
};
void addRotationOptions(CLI::App& cmd, RotationSettings& settings);
// The rotation asked for; throws UsageError when both options are given.
Rotation rotationOf(const RotationSettings& settings);

// --metric, for --tolerance and --max-error.
void addMetricOption(CLI::App& cmd, ErrorMetric& metric, const std::string& help);

// --lmax, --tolerance, --max-error, --metric, --rotate, --rotate-y,
// --window: how a command turns a probe or an SH file into the lighting it
// uses. Every value is checked when the options are parsed.
struct LightingSettings {
    int lmax = 2;
    bool lmaxAuto = false;        // --lmax auto: the smallest lmax meeting --tolerance
    int lmaxLimit = kMaxLmax;     // the largest lmax the command takes (matrix: 2)
    double tolerance = kDefaultLmaxAutoTolerance;  // --tolerance, for --lmax auto
    std::optional<double> maxError;                // --max-error: the quality gate
    ErrorMetric metric = ErrorMetric::Mean;        // --metric
    std::string window = "none";  // a name parseWindow() takes
    RotationSettings rotation;
    // --sun (sun.h): take compact sources out of the probe as directional
    // lights. 0 = off; N = the N brightest; sunAuto = up to
    // kDefaultAutoSources, each kept only if it lowers the error.
    int sun = 0;
    bool sunAuto = false;
    bool sunRequested() const { return sunAuto || sun > 0; }
    // --basis (basis.h): the representation written; basisAuto = the
    // cheapest meeting --tolerance (quality.h's chooseBasis) among
    // autoBases and sh (matrix: the bases that are quadratic forms).
    LightingBasis basis = LightingBasis::Sh;
    bool basisAuto = false;
    std::vector<LightingBasis> autoBases = kAutoBases;
    bool basisRequested() const { return basisAuto || basis != LightingBasis::Sh; }
};
void addLightingOptions(CLI::App& cmd, LightingSettings& settings, bool withLmax);

// --sun off|auto|N (sun.h; N from 1 to kMaxSources, a larger N is refused).
// `what` says what the lights do in this command's output, for the help.
void addSunOption(CLI::App& cmd, LightingSettings& settings, const std::string& what);
// prepareLighting's --sun step: finds the sources in the probe and returns
// `raw` (unwindowed radiance coefficients of that probe) with them taken
// out, as many as --sun asks (auto: as chooseSources decides, against
// `reference`), the lights appended and the choice in raw.sun. Notes what it
// found and the error with and without; warns when fewer than N are found.
SHCoefficients takeOutSources(const Context& ctx, const std::string& path, const ProbeOptions& probe,
                              const LightingSettings& settings, const SHCoefficients& raw,
                              const IrradianceReference* reference);

// --basis sh|l1-geomerics|zh3|zh3-hallucinated|auto (basis.h). `what` says
// what the command writes of a representation, for the help.
void addBasisOption(CLI::App& cmd, LightingSettings& settings, const std::string& what);
// prepareLighting's step for --basis other than sh, or auto: the sources
// (--sun) and the representation, as the settings ask; notes the choice.
// `raw`: unwindowed radiance coefficients of the probe (lmax ≥ 2, or the
// largest lmax allowed for auto); `reference` the exact irradiance, needed
// by --basis auto and --sun auto. Sets minE.
BasisLighting chooseLightingBasis(const Context& ctx, const std::string& path, const ProbeOptions& probe,
                                  const LightingSettings& settings, const SHCoefficients& raw,
                                  const IrradianceReference* reference, MinIrradiance& minE);
// The compact sources --sun asks for (sun.h), found in the probe.
SourceSearch searchSources(const std::string& path, const ProbeOptions& probe, const LightingSettings& settings);

struct Lighting {
    SHCoefficients sh;  // radiance L_lm, rotated and windowed (with --basis: basis.sh)
    MinIrradiance minE;
    BasisLighting basis;  // the representation (sh: basis.sh == sh)
};
// The lighting from a probe (projected at settings.lmax) or an SH JSON file
// (its own lmax), rotated and windowed. Warns, one line each, about negative
// pixels, replaced non-finite values and a negative minimum irradiance.
Lighting prepareLighting(const Context& ctx, const std::string& input, const ProbeOptions& probe,
                         const LightingSettings& settings);

// --preset NAME: write an engine's own form instead (presets.h).
void addPresetOption(CLI::App& cmd, std::string& preset);
// Usage error for --preset beside --format (call before the work).
void refusePresetWithFormat(const std::string& preset, const std::string& format);

// True for an SH coefficient file (by its .json extension), else a probe.
bool isCoefficientFile(const std::string& path);

std::string formatSeconds(double s);
// One number through a printf format ("%.3g").
std::string fmt(const char* format, double v);

// An integer from lo to hi, as an option takes it; throws Error("", ...).
int parseInteger(const std::string& text, int lo, int hi);

// An "N|auto" option (--lmax, --rays): "auto" sets `isAuto`, an integer
// from lo to hi sets `value`; anything else is a usage error.
CLI::Option* addCountOrAutoOption(CLI::App& cmd, const std::string& name, int& value, bool& isAuto, int lo, int hi,
                                  const std::string& help, const std::string& typeName);

}  // namespace shbake::cli
