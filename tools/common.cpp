#include <cstdio>
#include <filesystem>

#include "cli.h"
#include "shbake/error.h"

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
                   "Default: lin_rec709 for EXR/HDR, srgb_texture for 8/16-bit images");
    cmd.add_option("--nonfinite", options.nonfinite,
                   "What to do with NaN/Inf pixels: error (name the first one, exit 1) or zero (replace and count). "
                   "Default: error")
        ->transform(CLI::CheckedTransformer(std::map<std::string, NonFinite>{{"error", NonFinite::Error}, {"zero", NonFinite::Zero}}));
    std::vector<std::string> names;
    for (int l = 0; l <= int(Layout::MirrorBall); ++l) names.push_back(layoutName(Layout(l)));
    cmd.add_option_function<std::string>(
           "--layout", [&options](const std::string& name) { options.layout = layoutFromName(name); },
           std::string("Probe layout: ") + kLayoutList + ". Default: from the aspect ratio (square images need it)")
        ->check(CLI::IsMember(names));
    cmd.add_option_function<std::string>(
        "--faces",
        [&options](const std::string& spec) {
            try {
                options.faces = facePaths(spec);
            } catch (const Error& e) {
                throw CLI::ValidationError("--faces", e.cause());
            }
        },
        "Six cube-face files: a pattern with {face} (px nx py ny pz nz) or six comma-separated paths +X,-X,+Y,-Y,+Z,-Z; "
        "PROBE is then omitted");
    cmd.add_option("--max-pixels", options.maxPixels,
                   "Refuse probes with more pixels than this, before reading them. Default: " + std::to_string(kDefaultMaxPixels))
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

SHCoefficients projectWithWarnings(const Context& ctx, const std::string& input, const ProbeOptions& probeOptions,
                                   const ProjectionOptions& projection, MinIrradiance* minOut) {
    const std::string path = probeName(input, probeOptions);
    ProbeReader probe(path, probeOptions);
    const ProbeHeader& h = probe.header();
    ctx.detail(path + ": " + std::to_string(h.width) + "x" + std::to_string(h.height) + " " + layoutName(h.layout) + ", " +
               h.pixelType + ", colour space " + h.colorspace);
    SHCoefficients sh = projectProbe(probe, projection);
    const ProbeStats& st = probe.stats();
    if (st.nonfiniteReplaced > 0) ctx.warn(path + ": replaced " + std::to_string(st.nonfiniteReplaced) + " non-finite values by 0");
    if (st.negativePixels > 0)
        ctx.warn(path + ": " + std::to_string(st.negativePixels) + " pixels have negative values (kept as they are)");
    const MinIrradiance minE = minIrradiance(sh);
    if (minE.value < 0) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "reconstructed irradiance is negative: min %.6g (%s) at normal (%.3f, %.3f, %.3f)",
                      minE.value, minE.channel == 0 ? "R" : minE.channel == 1 ? "G" : "B", minE.normal[0], minE.normal[1],
                      minE.normal[2]);
        ctx.warn(path + ": " + buf);
    }
    if (minOut) *minOut = minE;
    return sh;
}

bool isCoefficientFile(const std::string& path) { return std::filesystem::path(path).extension() == ".json"; }

SHCoefficients loadLighting(const Context& ctx, const std::string& path, const ProbeOptions& probe,
                            const ProjectionOptions& projection) {
    if (isCoefficientFile(path)) return readCoefficientsJson(path);
    return projectWithWarnings(ctx, path, probe, projection);
}

std::string formatSeconds(double s) {
    char buf[32];
    if (s < 1) std::snprintf(buf, sizeof buf, "%.0f ms", s * 1e3);
    else std::snprintf(buf, sizeof buf, "%.2f s", s);
    return buf;
}

}  // namespace shbake::cli
