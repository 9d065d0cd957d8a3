// shbake irradiance PROBE -o OUT: an irradiance map, from SH (fast) or by
// brute-force hemispherical integration (the reference).
#include <chrono>
#include <cstdio>

#include "cli.h"
#include "shbake/core/error.h"
#include "shbake/probe/image.h"
#include "shbake/lighting/irradiance.h"
#include "shbake/core/output.h"

namespace shbake::cli {

namespace {

// --size: WxH, or N (h = 0): a lat-long width or a cube face size.
struct SizeArg {
    int w = 0, h = 0;  // 0 = not given
    std::string text;  // as typed, for messages
};

// The sizes written without --size.
constexpr int kDefaultLatLongWidth = 128;  // and half as high
constexpr int kDefaultFaceSize = 32;

SizeArg parseMapSize(const std::string& text) {
    SizeArg a{0, 0, text};
    char extra;
    if (std::sscanf(text.c_str(), "%dx%d%c", &a.w, &a.h, &extra) == 2) {
    } else if (std::sscanf(text.c_str(), "%d%c", &a.w, &extra) == 1) {
        a.h = 0;
    } else {
        throw Error("", "takes WxH or N, not '" + text + "'");
    }
    if (a.w <= 0 || a.h < 0 || a.w > 65536 || a.h > 65536) throw Error("", "out of range: " + text);
    return a;
}

struct IrradianceSettings {
    std::string probe;
    std::string output;
    std::string method = "sh";
    std::string outputLayout = "latlong";
    SizeArg size;
    std::string quantity = "irradiance";
    int downsample = 1;
    LightingSettings lighting;
    ProbeOptions probeOptions;
    std::string depfile;
};

// Exact integration holds every texel (48 bytes each) in memory.
constexpr std::size_t kMaxExactTexels = std::size_t(1) << 25;

std::pair<int, int> outputSize(const IrradianceSettings& s, Layout layout) {
    const int w = s.size.w, h = s.size.h;
    const int face = w > 0 && h == 0 ? w : kDefaultFaceSize;
    switch (layout) {
    case Layout::LatLong:
        if (w == 0) return {kDefaultLatLongWidth, kDefaultLatLongWidth / 2};
        return {w, h == 0 ? std::max(1, w / 2) : h};
    case Layout::CrossHorizontal: return h ? std::pair{w, h} : std::pair{4 * face, 3 * face};
    case Layout::CrossVertical: return h ? std::pair{w, h} : std::pair{3 * face, 4 * face};
    case Layout::StripHorizontal: return h ? std::pair{w, h} : std::pair{6 * face, face};
    case Layout::StripVertical: return h ? std::pair{w, h} : std::pair{face, 6 * face};
    default: throw UsageError(std::string("--output-layout ") + layoutName(layout) + " is not written (latlong, hcross, vcross, hstrip, vstrip)");
    }
}

int runIrradiance(const IrradianceSettings& s, const Context& ctx) {
    const Layout layout = layoutFromName(s.outputLayout);
    const auto [w, h] = outputSize(s, layout);
    try {
        checkLayout(layout, w, h, s.output);
    } catch (const Error& e) {
        throw UsageError("--size " + s.size.text + ": " + e.cause());
    }
    if (s.method == "exact") {
        if (isCoefficientFile(s.probe)) throw UsageError("--method exact integrates a probe, not an SH file");
        if (s.lighting.window != "none" || s.lighting.lmax != LightingSettings{}.lmax || s.lighting.lmaxAuto || s.lighting.maxError ||
            s.lighting.sunRequested() || s.lighting.basisRequested())
            throw UsageError("--lmax, --window, --sun, --basis and --max-error apply to --method sh");
        rotationOf(s.lighting.rotation);  // a usage error before the work
    }
    refuseOverwritingInputs(s.output, probeFiles(s.probe, s.probeOptions));
    checkOutputPath(s.output);
    checkDepfile(s.depfile, s.output);
    const std::string name = probeName(s.probe, s.probeOptions);
    const auto t0 = std::chrono::steady_clock::now();

    std::vector<Vec3> normals = layoutDirections(layout, w, h);
    std::vector<RGB> e;
    ImageMetadata meta;
    if (s.method == "sh") {
        const Lighting light = prepareLighting(ctx, s.probe, s.probeOptions, s.lighting);
        e = basisIrradiance(light.basis, normals);  // through the representation's own reconstruction
        meta = {{"shbake:method", "sh"},
                {"shbake:lmax", std::to_string(light.sh.lmax)},
                {"shbake:window", light.sh.window},
                {"shbake:min_irradiance", fmt("%.9g", light.minE.value)}};
        if (!light.sh.lmaxAuto.is_null()) meta.push_back({"shbake:lmax_auto", light.sh.lmaxAuto.dump()});
        if (!light.sh.sun.is_null()) meta.push_back({"shbake:sun", light.sh.sun.dump()});
        if (!light.sh.basis.is_null()) {
            meta.push_back({"shbake:lighting_basis", light.sh.basis.dump()});
            meta.push_back({"shbake:reconstruction", basisReconstruction(light.basis.basis)});
        }
        if (!light.sh.lights.empty()) {
            meta.push_back({"shbake:lights", lightsJson(light.sh.lights).dump()});
            meta.push_back({"shbake:lights_conventions", kLightsConventions});
        }
    } else {
        // The lighting turned by R has E'(n) = E(R⁻¹ n).
        const Mat3 r = rotationOf(s.lighting.rotation).matrix();
        std::vector<Vec3> turned(normals.size());
        for (std::size_t i = 0; i < normals.size(); ++i)
            for (int k = 0; k < 3; ++k) turned[i][k] = r[0][k] * normals[i][0] + r[1][k] * normals[i][1] + r[2][k] * normals[i][2];
        {
            ProbeReader probe(name, s.probeOptions);
            const std::size_t texelCount = std::size_t(probe.header().width) * probe.header().height /
                                           (std::size_t(s.downsample) * s.downsample);
            if (texelCount > kMaxExactTexels)
                throw Error(name, "too many texels for --method exact (" + std::to_string(texelCount) + "); use --downsample " +
                                      std::to_string(int(std::ceil(std::sqrt(double(texelCount) / kMaxExactTexels))) * s.downsample));
            e = exactIrradiance(probe, s.downsample, turned);
        }
        meta = {{"shbake:method", "exact"}, {"shbake:downsample", std::to_string(s.downsample)}};
        if (s.downsample > 1) {
            // What the downsampling costs: full resolution on up to 256 of the normals.
            std::vector<Vec3> few;
            std::vector<RGB> approx;
            const std::size_t step = std::max<std::size_t>(1, turned.size() / 256);
            for (std::size_t i = 0; i < turned.size(); i += step)
                if (normals[i] != Vec3{0, 0, 0}) few.push_back(turned[i]), approx.push_back(e[i]);
            ProbeReader probe(name, s.probeOptions);
            const IrradianceError err = relativeError(approx, exactIrradiance(probe, 1, few));
            ctx.note("--downsample " + std::to_string(s.downsample) + " costs " + fmt("%.3g%%", 100 * err.mean) + " mean, " +
                     fmt("%.3g%%", 100 * err.max) + " max relative error (luminance, " + std::to_string(few.size()) +
                     " normals against full resolution)");
            meta.push_back({"shbake:downsample_max_relative_error", fmt("%.6g", err.max)});
        }
    }
    const bool radiance = s.quantity == "radiance";
    std::vector<float> pixels(std::size_t(w) * h * 3, 0.0f);
    for (std::size_t i = 0; i < e.size(); ++i)
        for (int c = 0; c < 3; ++c) pixels[i * 3 + c] = float(radiance ? e[i][c] / M_PI : e[i][c]);
    meta.insert(meta.begin(), {{"shbake:quantity", radiance ? "radiance E/pi (exit radiance of a white Lambertian surface)"
                                                            : "irradiance E(n) = integral of L max(n.w, 0) dw"},
                               {"shbake:frame", "glTF world: right-handed, +Y up; texel directions per shbake(1) layouts"},
                               {"shbake:layout", layoutName(layout)},
                               {"shbake:source", name},
                               {"shbake:version", version()}});
    writeImage(s.output, w, h, 3, pixels, meta);
    writeDepfile(s.depfile, s.output, probeFiles(s.probe, s.probeOptions), true);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ctx.note(name + " -> " + s.output + ": " + std::to_string(w) + "x" + std::to_string(h) + " " + layoutName(layout) + " " +
             s.quantity + " map, method " + s.method + ", " + formatSeconds(secs));
    return kExitOk;
}

}  // namespace

void registerIrradiance(CLI::App& app, Runner& run) {
    auto s = std::make_shared<IrradianceSettings>();
    CLI::App* cmd = app.add_subcommand("irradiance", "An irradiance map of a probe (EXR, HDR or PNG), from SH or exact");
    cmd->add_option("probe", s->probe, "Light probe (any layout), or an SH coefficient file (.json) for --method sh");
    cmd->add_option("-o,--output", s->output, "Output image: .exr (linear float, metadata), .hdr, .png (sRGB display)")->required();
    cmd->add_option("--method", s->method, "sh (from SH of --lmax) or exact (every texel against every normal). Default: " + s->method)
        ->check(CLI::IsMember({"sh", "exact"}));
    cmd->add_option("--output-layout", s->outputLayout, "latlong, hcross, vcross, hstrip or vstrip. Default: " + s->outputLayout)
        ->check(CLI::IsMember({"latlong", "hcross", "vcross", "hstrip", "vstrip"}));
    addParsedOption<SizeArg>(*cmd, "--size", s->size, parseMapSize,
                             "WxH, or N (lat-long width, or cube face size). Default: " + std::to_string(kDefaultLatLongWidth) +
                                 "x" + std::to_string(kDefaultLatLongWidth / 2) + ", faces " + std::to_string(kDefaultFaceSize),
                             "SIZE");
    cmd->add_option("--quantity", s->quantity, "irradiance (E) or radiance (E/pi, a white Lambertian surface). Default: " + s->quantity)
        ->check(CLI::IsMember({"irradiance", "radiance"}));
    cmd->add_option("--downsample", s->downsample, "For --method exact: merge NxN probe texels first, and report the error. Default: " +
                        std::to_string(s->downsample))
        ->check(CLI::Range(1, 4096));
    addLightingOptions(*cmd, s->lighting, true);
    addSunOption(*cmd, s->lighting, "With --method sh, the map adds the lights' clamped-cosine irradiance to the residual's SH");
    addBasisOption(*cmd, s->lighting, "With --method sh, the map is the representation's own reconstruction of E(n)");
    addProbeOptions(*cmd, s->probeOptions);
    addDepfileOption(*cmd, s->depfile);
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runIrradiance(*s, ctx); }; });
}

}  // namespace shbake::cli
