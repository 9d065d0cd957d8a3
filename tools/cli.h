// What every command of the CLI shares: the exit codes, the global settings,
// the probe options, and the registration of each command (one file each).
#pragma once
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "shbake/coefficients.h"
#include "shbake/gltf.h"
#include "shbake/probe.h"
#include "shbake/projection.h"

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

// --lmax, --rotate, --rotate-y, --window: how a command turns a probe or
// an SH file into the lighting it uses.
struct LightingSettings {
    int lmax = 2;
    bool lmaxAuto = false;        // --lmax auto: the smallest lmax meeting --tolerance
    int lmaxLimit = 64;           // the largest lmax the command takes (matrix: 2)
    std::string tolerance;        // --tolerance for --lmax auto ("" = 1%)
    std::string maxError;         // --max-error: the quality gate ("" = none)
    std::string metric = "mean";  // --metric: mean, rms or max
    std::string window = "none";
    std::vector<double> rotate;  // yaw, pitch, roll in degrees
    double rotateY = 0;
};
void addLightingOptions(CLI::App& cmd, LightingSettings& settings, bool withLmax);
// --rotate YAW,PITCH,ROLL and --rotate-y DEG, turning `what` ("the lighting").
void addRotateOptions(CLI::App& cmd, std::vector<double>& rotate, double& rotateY, const std::string& what);
// The rotation they give (a usage error for both).
Rotation rotationOf(const std::vector<double>& rotate, double rotateY);

struct Lighting {
    SHCoefficients sh;  // radiance L_lm, rotated and windowed
    MinIrradiance minE;
};
// The lighting from a probe (projected at settings.lmax) or an SH JSON file
// (its own lmax), rotated and windowed. Warns, one line each, about negative
// pixels, replaced non-finite values and a negative minimum irradiance.
Lighting prepareLighting(const Context& ctx, const std::string& input, const ProbeOptions& probe,
                         const LightingSettings& settings);

// prepareLighting at `projection`'s lmax and rotation, no window.
SHCoefficients loadLighting(const Context& ctx, const std::string& path, const ProbeOptions& probe,
                            const ProjectionOptions& projection);

// --preset NAME: write an engine's own form instead (presets.h).
void addPresetOption(CLI::App& cmd, std::string& preset);
// Usage error for --preset beside --format (call before the work).
void refusePresetWithFormat(const std::string& preset, const std::string& format);

// True for an SH coefficient file (by its .json extension), else a probe.
bool isCoefficientFile(const std::string& path);

std::string formatSeconds(double s);
// One number through a printf format ("%.3g").
std::string fmt(const char* format, double v);

// An "N|auto" option (--lmax, --rays): "auto" sets `isAuto`, an integer
// from lo to hi sets `value`; anything else is a usage error.
CLI::Option* addCountOrAutoOption(CLI::App& cmd, const std::string& name, int& value, bool& isAuto, int lo, int hi,
                                  const std::string& help, const std::string& typeName);

// An option taking one of the names of `names`, and nothing else (CLI11's
// CheckedTransformer would also take the enum's numbers: "--transfer 2").
template <class E>
CLI::Option* addEnumOption(CLI::App& cmd, const std::string& flag, E& target, const std::map<std::string, E>& names,
                           const std::string& help) {
    std::vector<std::string> keys;
    for (const auto& entry : names) keys.push_back(entry.first);
    return cmd.add_option_function<std::string>(flag, [&target, names](const std::string& v) { target = names.at(v); },
                                                help)
        ->check(CLI::IsMember(keys));
}

}  // namespace shbake::cli
