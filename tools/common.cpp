#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <filesystem>

#include "cli.h"
#include "shbake/probe/depfile.h"
#include "shbake/core/error.h"
#include "shbake/core/output.h"
#include "shbake/lighting/presets.h"
#include "shbake/quality/quality.h"
#include "shbake/core/sh.h"
#include "shbake/lighting/window.h"

namespace shbake::cli {

void Context::warn(const std::string& message) const {
    if (!global.quiet) std::fprintf(stderr, "shbake %s: warning: %s\n", command.c_str(), message.c_str());
}
void Context::note(const std::string& message) const {
    if (!global.quiet) std::fprintf(stderr, "shbake %s: %s\n", command.c_str(), message.c_str());
}
void Context::detail(const std::string& message) const {
    if (global.verbose && !global.quiet) std::fprintf(stderr, "shbake %s: %s\n", command.c_str(), message.c_str());
}

void addProbeOptions(CLI::App& cmd, ProbeOptions& options) {
    cmd.add_option("--colorspace", options.colorspace,
                   "Colour space of the probe's pixels, a name in the OCIO config ($OCIO or the bundled one). "
                   "Default: what the file declares (an sRGB or linear colour space), else lin_rec709 for float/half pixels (EXR, HDR, TIFF), srgb_texture for 8/16-bit ones");
    addEnumOption(cmd, "--nonfinite", options.nonfinite, {{"error", NonFinite::Error}, {"zero", NonFinite::Zero}},
                  "What to do with NaN/Inf pixels: error (name the first one, exit 1) or zero (replace and count)");
    std::map<std::string, std::optional<Layout>> layouts;
    for (int l = 0; l <= int(Layout::MirrorBall); ++l) layouts[layoutName(Layout(l))] = Layout(l);
    addEnumOption(cmd, "--layout", options.layout, layouts,
                  std::string("Probe layout: ") + kLayoutList + ". Default: from the aspect ratio (square images need it)");
    addParsedOption<std::vector<std::string>>(
        cmd, "--faces", options.faces, facePaths,
        "Six cube-face files: a pattern with {face} (px nx py ny pz nz) or six comma-separated paths +X,-X,+Y,-Y,+Z,-Z; "
        "PROBE is then omitted",
        "PATTERN");
    cmd.add_option("--max-pixels", options.maxPixels,
                   "Refuse probes with more pixels than this, before reading them. Default: " + std::to_string(ProbeOptions{}.maxPixels))
        ->check(CLI::PositiveNumber);
}

void addGltfOptions(CLI::App& cmd, GltfOptions& options, const std::string& what) {
    cmd.add_flag("--allow-external-uris", options.allowExternalUris, "Let " + what + " reference files outside its folder");
    cmd.add_option("--max-vertices", options.maxVertices,
                   "Refuse " + what + " when its primitives (once per instancing node) or a Draco stream hold more "
                   "vertices than this, before decoding them. Default: " + std::to_string(GltfOptions{}.maxVertices))
        ->check(CLI::PositiveNumber);
}

std::string probeName(const std::string& path, const ProbeOptions& options) {
    if (!path.empty() && !options.faces.empty()) throw UsageError("give either PROBE or --faces, not both");
    if (path.empty() && options.faces.empty()) throw UsageError("a probe is needed: PROBE or --faces");
    return path.empty() ? options.faces.front() : path;
}

std::vector<std::string> probeFiles(const std::string& path, const ProbeOptions& options) {
    return options.faces.empty() ? std::vector<std::string>{path} : options.faces;
}

void addDepfileOption(CLI::App& cmd, std::string& depfile) {
    cmd.add_option("--depfile", depfile,
                   "Also write a Make/Ninja depfile: the output, then every file read (inputs, external buffers, "
                   "textures, the OpenColorIO config and its LUTs)");
}

void checkDepfile(const std::string& depfile, const std::string& output) {
    if (!depfile.empty() && (output.empty() || output == "-"))
        throw UsageError("--depfile needs an output file (-o FILE), its make target");
}

void writeDepfile(const std::string& depfile, const std::string& output, std::vector<std::string> inputs, bool colour) {
    if (depfile.empty()) return;
    checkDepfile(depfile, output);
    if (colour)
        for (const std::string& f : ocioConfigFiles()) inputs.push_back(f);
    writeOutput(depfile, depfileText(output, inputs));
}

CLI::Option* addCountOrAutoOption(CLI::App& cmd, const std::string& name, int& value, bool& isAuto, int lo, int hi,
                                  const std::string& help, const std::string& typeName) {
    return cmd.add_option_function<std::string>(
                  name,
                  [&value, &isAuto, lo, hi](const std::string& v) {
                      isAuto = v == "auto";
                      if (!isAuto) value = parseInteger(v, lo, hi);
                  },
                  help)
        ->type_name(typeName)
        ->check([lo, hi](const std::string& v) {
            if (v == "auto") return std::string();
            try {
                parseInteger(v, lo, hi);
                return std::string();
            } catch (const Error&) {
                return "takes auto or an integer from " + std::to_string(lo) + " to " + std::to_string(hi);
            }
        });
}

int parseInteger(const std::string& v, int lo, int hi) {
    int n = 0;
    const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), n);
    if (ec != std::errc() || end != v.data() + v.size() || n < lo || n > hi)
        throw Error("", "takes an integer from " + std::to_string(lo) + " to " + std::to_string(hi) + ", not '" + v + "'");
    return n;
}

double parseFraction(const std::string& text) {
    std::string s = text;
    const bool pct = !s.empty() && s.back() == '%';
    if (pct) s.pop_back();
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !std::isfinite(v) || v < 0)
        throw Error("", "a relative error is a number ≥ 0 such as 0.01 or 1%, not '" + text + "'");
    return pct ? v / 100 : v;
}

CLI::Option* addFractionOption(CLI::App& cmd, const std::string& flag, double& target, const std::string& help) {
    return addParsedOption<double>(cmd, flag, target, parseFraction, help, "X");
}

CLI::Option* addFractionOption(CLI::App& cmd, const std::string& flag, std::optional<double>& target, const std::string& help) {
    return addParsedOption<std::optional<double>>(
        cmd, flag, target, [](const std::string& v) { return std::optional<double>(parseFraction(v)); }, help, "X");
}

std::string fractionText(double fraction) { return fmt("%.4g%%", 100 * fraction); }

namespace {

// "YAW,PITCH,ROLL": three finite numbers in degrees.
std::vector<double> parseRotate(const std::string& v) {
    std::vector<double> angles;
    std::stringstream in(v);
    for (std::string item; std::getline(in, item, ',');) {
        double d = 0;
        const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), d);
        if (ec != std::errc() || end != item.data() + item.size() || !std::isfinite(d))
            throw Error("", "not a number: '" + item + "'");
        angles.push_back(d);
    }
    if (angles.size() != 3) throw Error("", "takes YAW,PITCH,ROLL, three numbers");
    return angles;
}

}  // namespace

void addRotationOptions(CLI::App& cmd, RotationSettings& s) {
    const Rotation none;
    // One argument "YAW,PITCH,ROLL": CLI11's expected(3) counts arguments
    // before splitting at the delimiter, so it swallowed the next one.
    addParsedOption<std::vector<double>>(
        cmd, "--rotate", s.rotate, parseRotate,
        "Turn the lighting by YAW,PITCH,ROLL degrees: R = Rz(roll) Rx(pitch) Ry(yaw), right-handed. Default: " +
            fmt("%g", none.yaw) + "," + fmt("%g", none.pitch) + "," + fmt("%g", none.roll),
        "YAW,PITCH,ROLL");
    cmd.add_option("--rotate-y", s.rotateY,
                   "Turn the lighting about +Y by DEG degrees (= --rotate DEG,0,0; +X goes to -Z). Default: " + fmt("%g", s.rotateY))
        ->type_name("DEG");
}

Rotation rotationOf(const RotationSettings& s) {
    if (!s.rotate.empty() && s.rotateY != 0) throw UsageError("give --rotate or --rotate-y, not both");
    if (!s.rotate.empty()) return {s.rotate[0], s.rotate[1], s.rotate[2]};
    return {s.rotateY, 0, 0};
}

void addMetricOption(CLI::App& cmd, ErrorMetric& metric, const std::string& help) {
    addEnumOption(cmd, "--metric", metric, {{"mean", ErrorMetric::Mean}, {"rms", ErrorMetric::Rms}, {"max", ErrorMetric::Max}},
                  help + ": " + kErrorMetricList + " (of luminance)");
}

void addLightingOptions(CLI::App& cmd, LightingSettings& s, bool withLmax) {
    if (withLmax) {
        addCountOrAutoOption(cmd, "--lmax", s.lmax, s.lmaxAuto, 0, s.lmaxLimit,
                             "Highest SH band, (L+1)^2 coefficients, or auto: the smallest lmax up to " +
                                 std::to_string(std::min(kDefaultLmaxAutoMax, s.lmaxLimit)) +
                                 " whose irradiance error against the exact irradiance meets --tolerance. Default: " +
                                 std::to_string(s.lmax),
                             "L|auto");
        addFractionOption(cmd, "--tolerance", s.tolerance,
                          "For --lmax auto and --basis auto: the largest irradiance error (--metric, luminance, against the exact "
                          "irradiance) accepted, as 0.01 or 1%. Default: " + fractionText(s.tolerance));
    }
    addFractionOption(cmd, "--max-error", s.maxError,
                      "Quality gate: measure the irradiance error of the result against the exact irradiance and exit 3, "
                      "writing nothing, when it exceeds this (0.02 or 2%). Default: no gate");
    addMetricOption(cmd, s.metric, "Error measured by --tolerance and --max-error");
    addRotationOptions(cmd, s.rotation);
    addParsedOption<std::string>(
        cmd, "--window", s.window,
        [](const std::string& w) {
            parseWindow(w);
            return w;
        },
        "Window against ringing: none, hann, lanczos, sloan[=LAMBDA] or auto (the mildest keeping irradiance >= 0). "
        "Default: " + s.window,
        "WINDOW");
}

void addPresetOption(CLI::App& cmd, std::string& preset) {
    addParsedOption<std::string>(
        cmd, "--preset", preset,
        [](const std::string& name) {
            presetFromName(name);
            return name;
        },
        std::string("Write the lighting as an engine expects it: ") + kPresetList + " (mappings in shbake-project(1)). Default: none",
        "NAME");
}

void refusePresetWithFormat(const std::string& preset, const std::string& format) {
    if (!preset.empty() && !format.empty()) throw UsageError("--preset writes the engine's own format; drop --format");
}

namespace {

std::string channelName(int c) { return c == 0 ? "R" : c == 1 ? "G" : "B"; }

}  // namespace

Lighting prepareLighting(const Context& ctx, const std::string& input, const ProbeOptions& probeOptions,
                         const LightingSettings& settings) {
    if (!input.empty() && !probeOptions.faces.empty()) throw UsageError("give either PROBE or --faces, not both");
    const Rotation rotation = rotationOf(settings.rotation);
    if ((settings.lmaxAuto || settings.maxError) && isCoefficientFile(input))
        throw UsageError("--lmax auto and --max-error measure against the probe; give the probe, not an SH file");
    if (settings.sunRequested() && isCoefficientFile(input))
        throw UsageError("--sun finds the sources in a probe; give the probe, not an SH file");
    if (settings.basisAuto && isCoefficientFile(input))
        throw UsageError("--basis auto measures against the probe; give the probe, not an SH file");
    if (settings.basisRequested() && settings.lmaxAuto)
        throw UsageError(settings.basisAuto ? "--basis auto chooses the lmax too; drop --lmax auto" : "--lmax auto applies to --basis sh");
    if (settings.basis != LightingBasis::Sh && settings.lmax != LightingSettings{}.lmax)
        throw UsageError(std::string("--lmax applies to --basis sh; ") + basisName(settings.basis) + " is built from bands 0 to 2");
    if (settings.basis != LightingBasis::Sh && settings.window != "none")
        throw UsageError("--window applies to --basis sh and auto (the sh candidates)");
    SHCoefficients raw;
    if (isCoefficientFile(input)) {
        raw = readCoefficientsJson(input);
        if (raw.quantity != Quantity::Radiance) throw Error(input, "holds irradiance coefficients; this needs radiance L_lm");
        rotateCoefficients(raw, rotation.matrix());
    } else {
        const std::string path = probeName(input, probeOptions);
        ProbeReader probe(path, probeOptions);
        const ProbeHeader& h = probe.header();
        ctx.detail(path + ": " + std::to_string(h.width) + "x" + std::to_string(h.height) + " " + layoutName(h.layout) +
                   ", " + h.pixelType + ", colour space " + h.colorspace);
        const int lmax = settings.lmaxAuto || settings.basisAuto ? std::min(kDefaultLmaxAutoMax, settings.lmaxLimit)
                         : settings.basis != LightingBasis::Sh ? 2  // ZH3's band 2
                                                               : settings.lmax;
        raw = projectProbe(probe, {lmax, rotation});
        const ProbeStats& st = probe.stats();
        if (st.nonfiniteReplaced > 0)
            ctx.warn(path + ": replaced " + std::to_string(st.nonfiniteReplaced) + " non-finite values by 0");
        if (st.negativePixels > 0)
            ctx.warn(path + ": " + std::to_string(st.negativePixels) + " pixels have negative values (kept as they are)");
    }
    Windowed w;
    const ErrorMetric metric = settings.metric;
    std::optional<IrradianceReference> reference;
    if (settings.lmaxAuto || settings.maxError || settings.sunAuto || settings.basisAuto) {
        ReferenceOptions ro;
        ro.rotation = rotation.matrix();
        reference = exactReference(probeOpener(probeName(input, probeOptions), probeOptions), ro);
    }
    const std::string name = input.empty() ? probeName(input, probeOptions) : input;
    // The lowest reconstructed irradiance: a detail, or a warning when negative.
    auto reportMinimum = [&](const MinIrradiance& m, const std::string& what, const std::string& remedy) {
        char buf[200];
        std::snprintf(buf, sizeof buf, "min reconstructed irradiance %.6g (%s) at normal (%.3f, %.3f, %.3f), %s", m.value,
                      channelName(m.channel).c_str(), m.normal[0], m.normal[1], m.normal[2], what.c_str());
        if (m.value < 0) ctx.warn(name + ": " + buf + remedy);
        else ctx.detail(name + ": " + buf);
    };
    if (settings.basisRequested()) {
        Lighting l;
        l.basis = chooseLightingBasis(ctx, probeName(input, probeOptions), probeOptions, settings, raw, reference ? &*reference : nullptr,
                                      l.minE);
        l.sh = l.basis.sh;
        if (settings.maxError) {
            const GateResult g = checkMaxError(l.basis, *reference, *settings.maxError, metric);
            if (!g.passed) throw QualityGateFailure(gateLine(g, *reference));
            ctx.note(gateLine(g, *reference));
        }
        reportMinimum(l.minE, std::string("basis ") + basisName(l.basis.basis) + ", window " + l.sh.window, "");
        return l;
    }
    if (settings.sunRequested())
        raw = takeOutSources(ctx, probeName(input, probeOptions), probeOptions, settings, raw, reference ? &*reference : nullptr);
    if (settings.lmaxAuto) {
        const double tolerance = settings.tolerance;
        const LmaxChoice c = chooseLmax(raw, parseWindow(settings.window), *reference, tolerance, metric);
        char line[160];
        std::snprintf(line, sizeof line, "lmax auto: lmax %d, %s error %.3g%% %s %.3g%%", c.lmax, errorMetricName(metric),
                      100 * metricValue(c.error.luminance, metric), c.met ? "<=" : ">", 100 * tolerance);
        if (!c.met) throw QualityGateFailure(std::string(line) + " (no lmax up to " + std::to_string(raw.lmax) + " meets it)");
        ctx.note(line);
        w = c.windowed;
        w.sh.lmaxAuto = lmaxAutoJson(c, tolerance, metric);
    } else {
        w = applyWindow(raw, parseWindow(settings.window));
    }
    if (settings.maxError) {
        const GateResult g = checkMaxError(w.sh, *reference, *settings.maxError, metric);
        if (!g.passed) throw QualityGateFailure(gateLine(g, *reference));
        ctx.note(gateLine(g, *reference));
    }
    // The Sloan family ends at the DC term alone, E = L00 / (2 sqrt(pi)) * pi: a window can
    // remove the ringing exactly when L00 > 0 in every channel.
    const bool fixable = raw.rgb[0][0] > 0 && raw.rgb[0][1] > 0 && raw.rgb[0][2] > 0;
    reportMinimum(w.minE, "window " + w.sh.window,
                  fixable ? "; --window auto removes the ringing" : "; no window can fix it (mean radiance <= 0)");
    return {w.sh, w.minE, toBasis(w.sh, LightingBasis::Sh)};
}

bool isCoefficientFile(const std::string& path) { return std::filesystem::path(path).extension() == ".json"; }



std::string fmt(const char* format, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, format, v);
    return buf;
}

std::string formatSeconds(double s) {
    char buf[32];
    if (s < 1) std::snprintf(buf, sizeof buf, "%.0f ms", s * 1e3);
    else std::snprintf(buf, sizeof buf, "%.2f s", s);
    return buf;
}

}  // namespace shbake::cli
