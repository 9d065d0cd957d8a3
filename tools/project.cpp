// shbake project PROBE: SH radiance coefficients of a light probe.
#include <chrono>

#include "cli.h"
#include "shbake/lighting/coefficients.h"
#include "shbake/core/output.h"
#include "shbake/lighting/presets.h"
#include "shbake/core/sh.h"

namespace shbake::cli {

namespace {

struct ProjectSettings {
    std::string probe;
    std::string output = "-";
    std::string format;  // "" = from the output's extension
    std::string preset;  // "" = shbake's own formats
    LightingSettings lighting;
    ProbeOptions probeOptions;
    std::string depfile;
};

int runProject(const ProjectSettings& s, const Context& ctx) {
    const CoeffFormat format = s.format.empty() ? coeffFormatFromPath(s.output) : coeffFormatFromName(s.format);
    refuseOverwritingInputs(s.output, probeFiles(s.probe, s.probeOptions));
    refusePresetWithFormat(s.preset, s.format);
    if (!s.preset.empty() && s.lighting.sunRequested()) throw UsageError("--preset writes only SH; --sun needs shbake's own formats");
    if (!s.preset.empty() && s.lighting.basisRequested()) throw UsageError("--preset writes SH; --basis needs shbake's own formats");
    checkOutputPath(s.output);
    checkDepfile(s.depfile, s.output);
    if (isCoefficientFile(s.probe)) throw UsageError("project reads probes; " + s.probe + " is an SH coefficient file");
    const auto t0 = std::chrono::steady_clock::now();
    const Lighting light = prepareLighting(ctx, s.probe, s.probeOptions, s.lighting);
    std::string text;
    if (!s.preset.empty()) text = presetText(presetFromName(s.preset), light.sh);
    else switch (format) {
    case CoeffFormat::Json: text = basisToJson(light.basis, light.minE); break;
    case CoeffFormat::C: text = basisToC(light.basis); break;
    case CoeffFormat::Glsl: text = basisToGlsl(light.basis); break;
    case CoeffFormat::Text: text = basisToText(light.basis, light.minE); break;
    }
    writeOutput(s.output, text);
    writeDepfile(s.depfile, s.output, probeFiles(s.probe, s.probeOptions), true);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string what = light.basis.basis == LightingBasis::Sh
                                 ? "lmax " + std::to_string(light.sh.lmax) + ", " + std::to_string(shCount(light.sh.lmax)) + " RGB coefficients"
                                 : std::string("basis ") + basisName(light.basis.basis) + ", " +
                                       std::to_string(basisFloats(light.basis.basis, 1)) + " floats";
    ctx.note(probeName(s.probe, s.probeOptions) + " -> " + (s.output == "-" ? std::string("stdout") : s.output) + ": " + what +
             ", window " + light.sh.window +
             (light.sh.lights.empty() ? "" : ", " + std::to_string(light.sh.lights.size()) + " directional lights") + ", " +
             formatSeconds(secs));
    return kExitOk;
}

}  // namespace

void registerProject(CLI::App& app, Runner& run) {
    auto s = std::make_shared<ProjectSettings>();
    CLI::App* cmd = app.add_subcommand("project", "SH radiance coefficients L_lm of a light probe (JSON, C, GLSL or text)");
    cmd->add_option("probe", s->probe, "Light probe: EXR, HDR, PNG or JPEG in any layout (see --layout)");
    cmd->add_option("-o,--output", s->output, "Output file, or - for stdout. Default: -");
    cmd->add_option("--format", s->format, "json, c, glsl or text. Default: from the output's extension, else json")
        ->check(CLI::IsMember({"json", "c", "glsl", "text"}));
    addPresetOption(*cmd, s->preset);
    addLightingOptions(*cmd, s->lighting, true);
    addSunOption(*cmd, s->lighting, "The lights are written with the coefficients (JSON \"lights\"; C/GLSL constants)");
    addBasisOption(*cmd, s->lighting,
                   "Other than sh: JSON schema shbake-basis/1 (the L1 coefficients, the zh3 axis and zonal coefficients, the "
                   "reconstruction), C and GLSL with a function evaluating E(n)");
    addProbeOptions(*cmd, s->probeOptions);
    addDepfileOption(*cmd, s->depfile);
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runProject(*s, ctx); }; });
}

}  // namespace shbake::cli
