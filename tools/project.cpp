// shbake project PROBE: SH radiance coefficients of a light probe.
#include <chrono>

#include "cli.h"
#include "shbake/coefficients.h"
#include "shbake/output.h"
#include "shbake/projection.h"
#include "shbake/sh.h"

namespace shbake::cli {

namespace {

struct ProjectSettings {
    std::string probe;
    std::string output = "-";
    std::string format;  // "" = from the output's extension
    ProjectionOptions projection;
    ProbeOptions probeOptions;
};

int runProject(const ProjectSettings& s, const Context& ctx) {
    const CoeffFormat format = s.format.empty() ? coeffFormatFromPath(s.output) : coeffFormatFromName(s.format);
    refuseOverwritingInputs(s.output, probeFiles(s.probe, s.probeOptions));
    const auto t0 = std::chrono::steady_clock::now();
    MinIrradiance minE;
    const SHCoefficients sh = projectWithWarnings(ctx, s.probe, s.probeOptions, s.projection, &minE);
    std::string text;
    switch (format) {
    case CoeffFormat::Json: text = toJson(sh, minE); break;
    case CoeffFormat::C: text = toC(sh); break;
    case CoeffFormat::Glsl: text = toGlsl(sh); break;
    case CoeffFormat::Text: text = toText(sh, minE); break;
    }
    writeOutput(s.output, text);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ctx.note(probeName(s.probe, s.probeOptions) + " -> " + (s.output == "-" ? std::string("stdout") : s.output) + ": lmax " +
             std::to_string(sh.lmax) + ", " + std::to_string(shCount(sh.lmax)) + " RGB coefficients, " + formatSeconds(secs));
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
    cmd->add_option("--lmax", s->projection.lmax, "Highest SH band; (L+1)^2 coefficients. Default: 2")
        ->check(CLI::Range(0, kMaxLmax));
    cmd->add_option("--rotate-y", s->projection.rotateYDegrees,
                    "Turn the probe about +Y by DEG degrees (right-handed: +X goes to -Z). Default: 0");
    addProbeOptions(*cmd, s->probeOptions);
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runProject(*s, ctx); }; });
}

}  // namespace shbake::cli
