// shbake matrix PROBE|SH.json: the 4x4 irradiance matrices of Ramamoorthi &
// Hanrahan 2001, one per colour channel.
#include "cli.h"
#include "shbake/core/error.h"
#include "shbake/lighting/matrix.h"
#include "shbake/core/output.h"
#include "shbake/lighting/presets.h"
#include "shbake/lighting/basis.h"

namespace shbake::cli {

namespace {

struct MatrixSettings {
    std::string input;
    std::string output = "-";
    std::string format;
    std::string preset;
    LightingSettings lighting;  // lmax stays 2: the matrices hold bands 0..2
    ProbeOptions probeOptions;
    std::string depfile;
};

int runMatrix(const MatrixSettings& s, const Context& ctx) {
    const MatrixFormat format = s.format.empty() ? matrixFormatFromPath(s.output) : matrixFormatFromName(s.format);
    refuseOverwritingInputs(s.output, probeFiles(s.input, s.probeOptions));
    refusePresetWithFormat(s.preset, s.format);
    if (!s.preset.empty() && s.lighting.sunRequested()) throw UsageError("--preset writes only SH; --sun needs shbake's own formats");
    if (!s.preset.empty() && s.lighting.basisRequested()) throw UsageError("--preset writes SH; --basis needs shbake's own formats");
    if (s.lighting.basis == LightingBasis::L1Geomerics)
        throw UsageError("--basis l1-geomerics is not a quadratic form in n (non-linear); the 4x4 matrices hold sh or a zh3 basis");
    checkOutputPath(s.output);
    checkDepfile(s.depfile, s.output);
    const Lighting light = prepareLighting(ctx, s.input, s.probeOptions, s.lighting);
    // ZH3's E is a quadratic form too: its band 2 expanded exactly (basisAsSh).
    const SHCoefficients sh = basisAsSh(light.basis);
    const IrradianceMatrices m = irradianceMatrices(sh);
    std::string text;
    if (!s.preset.empty()) text = presetText(presetFromName(s.preset), light.sh);
    else switch (format) {
    case MatrixFormat::Json: text = matrixToJson(m, sh); break;
    case MatrixFormat::Glsl: text = matrixToGlsl(m) + lightsCode(light.sh.lights, LightsStyle::Glsl); break;
    case MatrixFormat::Hlsl: text = matrixToHlsl(m) + lightsCode(light.sh.lights, LightsStyle::Hlsl); break;
    case MatrixFormat::Text: text = matrixToText(m) + lightsCode(light.sh.lights, LightsStyle::Text); break;
    }
    writeOutput(s.output, text);
    writeDepfile(s.depfile, s.output, probeFiles(s.input, s.probeOptions), true);
    ctx.note(probeName(s.input, s.probeOptions) + " -> " + (s.output == "-" ? std::string("stdout") : s.output) +
             ": 3 irradiance matrices, basis " + basisName(light.basis.basis) + ", window " + light.sh.window +
             (light.sh.lights.empty() ? "" : ", " + std::to_string(light.sh.lights.size()) + " directional lights"));
    return kExitOk;
}

}  // namespace

void registerMatrix(CLI::App& app, Runner& run) {
    auto s = std::make_shared<MatrixSettings>();
    CLI::App* cmd = app.add_subcommand("matrix", "The three 4x4 irradiance matrices E(n) = n^T M n (JSON, GLSL, HLSL or text)");
    cmd->add_option("input", s->input, "Light probe, or an SH coefficient file (.json) written by shbake project");
    cmd->add_option("-o,--output", s->output, "Output file, or - for stdout. Default: -");
    cmd->add_option("--format", s->format, "json, glsl, hlsl or text. Default: from the output's extension, else json")
        ->check(CLI::IsMember({"json", "glsl", "hlsl", "text"}));
    addPresetOption(*cmd, s->preset);
    s->lighting.lmaxLimit = 2;  // the 4x4 form holds bands 0..2
    addLightingOptions(*cmd, s->lighting, true);
    addSunOption(*cmd, s->lighting, "The lights are written after the matrices (JSON \"lights\"; GLSL/HLSL constants)");
    s->lighting.autoBases = {LightingBasis::Zh3Hallucinated, LightingBasis::Zh3, LightingBasis::Zh3Fitted};  // the quadratic forms
    addBasisOption(*cmd, s->lighting,
                   "the zh3 bases are quadratic forms: their matrices are exact (l1-geomerics is refused); "
                   "JSON \"lighting_basis\" names it");
    addProbeOptions(*cmd, s->probeOptions);
    addDepfileOption(*cmd, s->depfile);
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runMatrix(*s, ctx); }; });
}

}  // namespace shbake::cli
