// shbake evaluate MESH --light PROBE|SH.json -o IMAGE: renders the mesh lit by
// the SH lighting through software OpenGL (render.h), one image or a
// turntable of frames with their rate. The pipeline:
//   gltf (read) → scene (world-space triangles, textures) + transfer
//   (_PRT_* attributes) → lighting (probe projected, or SH file) → render
//   (EGL/llvmpipe) → image (EXR scene-linear, PNG through the OCIO display).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>

#include "cli.h"
#include "shbake/error.h"
#include "shbake/gltf.h"
#include "shbake/image.h"
#include "shbake/output.h"
#include "shbake/render.h"
#include "shbake/scene.h"
#include "shbake/sh.h"
#include "shbake/window.h"

namespace shbake::cli {

namespace {

// Defaults, read by both the help text and the code.
constexpr int kDefaultWidth = 512, kDefaultHeight = 512;
constexpr int kDefaultSamples = 4;
constexpr double kDefaultFov = 40;     // degrees, vertical
constexpr double kDefaultPitch = 15;   // degrees, camera above the centre
constexpr int kMinProbeLmax = 2;       // the matrix shader needs bands 0..2
constexpr double kDefaultYaw = 0;      // degrees: looks from +Z toward -Z
constexpr const char* kDefaultShading = "auto";
constexpr const char* kDefaultWindow = "none";
constexpr int kDefaultFrames = 0;      // one image
constexpr const char* kDefaultTurn = "light";
constexpr const char* kDefaultPipeline = "auto";

// Field names mirror the flags.
struct EvaluateSettings {
    std::string mesh;
    std::string light;
    std::string output;
    std::string shading = kDefaultShading;
    std::string camera;  // "" = framed from the bounding box
    double yaw = kDefaultYaw, pitch = kDefaultPitch, fov = kDefaultFov, distance = 0;
    std::string size;    // "" = kDefaultWidth x kDefaultHeight (or the glTF camera's aspect)
    int samples = kDefaultSamples;
    std::string background;  // "" = probe for a probe, transparent for an SH file
    RotationSettings rotation;        // --rotate YAW,PITCH,ROLL, --rotate-y DEG
    std::vector<double> lightRotate;  // --light-rotate YAW[,PITCH[,ROLL]], the older spelling
    int lmax = -1;       // -1 = the transfer's lmax, at least kMinProbeLmax
    std::string window = kDefaultWindow;
    int frames = kDefaultFrames;
    std::string turn = kDefaultTurn;
    std::string pipeline = kDefaultPipeline;
    std::string stats;
    GltfOptions gltfOptions;
    ProbeOptions probeOptions;
    std::string depfile;
};

std::pair<int, int> parseSize(const std::string& text) {
    int w = 0, h = 0;
    char extra;
    if (std::sscanf(text.c_str(), "%dx%d%c", &w, &h, &extra) != 2) throw UsageError("--size takes WxH, not '" + text + "'");
    if (w < 1 || h < 1 || w > 16384 || h > 16384) throw UsageError("--size out of range (1 to 16384 each): " + text);
    return {w, h};
}

// "%04d"-style frame patterns: exactly one integer conversion, '%%' allowed.
bool isFramePattern(const std::string& s) {
    static const std::regex conversion("%0?[0-9]*d");
    std::string rest = std::regex_replace(s, std::regex("%%"), "");
    std::smatch m;
    int count = 0;
    for (auto it = std::sregex_iterator(rest.begin(), rest.end(), conversion); it != std::sregex_iterator(); ++it) ++count;
    const std::string stripped = std::regex_replace(rest, conversion, "");
    return count == 1 && stripped.find('%') == std::string::npos;
}

std::string framePath(const std::string& pattern, int frame) {
    std::vector<char> buf(pattern.size() + 32);
    std::snprintf(buf.data(), buf.size(), pattern.c_str(), frame);
    return buf.data();
}

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

Camera chooseCamera(const EvaluateSettings& s, const RenderScene& rs, double aspect) {
    if (s.camera.empty())
        return frameBounds(rs.scene.boundsMin, rs.scene.boundsMax, s.yaw, s.pitch, s.fov, s.distance, aspect);
    const bool isIndex = s.camera.size() <= 9 &&
                         std::all_of(s.camera.begin(), s.camera.end(), [](unsigned char c) { return std::isdigit(c); });
    for (const Camera& c : rs.cameras)
        if (isIndex ? c.gltfIndex == std::stoi(s.camera) : c.name == s.camera) return c;
    std::string names;
    for (const Camera& c : rs.cameras) names += (names.empty() ? "" : ", ") + std::to_string(c.gltfIndex) + " '" + c.name + "'";
    throw Error(s.mesh, "no camera '" + s.camera + "' in the default scene (" + (names.empty() ? "it has none" : "cameras: " + names) + ")");
}

Background chooseBackground(const EvaluateSettings& s, const Context& ctx, const SHCoefficients& sh, bool lightIsProbe) {
    const std::string kind = s.background.empty() ? (lightIsProbe ? "probe" : "transparent") : s.background;
    Background bg;
    if (kind == "transparent") return bg;
    if (kind == "sh") return shBackground(sh);
    if (kind == "probe") {
        if (!lightIsProbe) throw UsageError("--background probe needs a probe as --light; an SH file has none (try sh)");
        ProbeReader probe(probeName(s.light, s.probeOptions), s.probeOptions);
        const Background out = probeBackground(probe);
        if (probe.header().layout != Layout::LatLong)
            ctx.detail(std::string("background: the ") + layoutName(probe.header().layout) + " probe resampled to a " +
                       std::to_string(out.width) + "x" + std::to_string(out.height) + " lat-long image");
        return out;
    }
    double c[3];
    char extra;
    if (std::sscanf(kind.c_str(), "%lf,%lf,%lf%c", &c[0], &c[1], &c[2], &extra) != 3)
        throw UsageError("--background takes probe, sh, transparent or R,G,B, not '" + kind + "'");
    bg.kind = Background::Kind::Colour;
    bg.colour = {c[0], c[1], c[2]};
    return bg;
}

// Usage errors found from the options alone, before any file is read.
void checkUsage(const EvaluateSettings& s) {
    if (s.mesh.empty()) throw UsageError("a mesh is needed: shbake evaluate MESH --light PROBE -o IMAGE");
    if (s.light.empty() && s.probeOptions.faces.empty()) throw UsageError("a light is needed: --light PROBE|SH.json (or --faces)");
    const bool timingOnly = s.output.empty();
    if (timingOnly && s.frames == 0) throw UsageError("an output is needed: -o IMAGE.exr or IMAGE.png (or --frames N to time frames)");
    if (!timingOnly && s.frames > 0 && !isFramePattern(s.output))
        throw UsageError("with --frames, -o needs one frame-number conversion such as %04d: " + s.output);
    if (!timingOnly && s.frames == 0 && s.output.find('%') != std::string::npos && isFramePattern(s.output))
        throw UsageError("-o " + s.output + " is a frame pattern; add --frames N");
    if (s.lightRotate.size() > 3) throw UsageError("--light-rotate takes YAW[,PITCH[,ROLL]]");
    if (!s.lightRotate.empty() && (!s.rotation.rotate.empty() || s.rotation.rotateY != 0))
        throw UsageError("give --rotate, --rotate-y or --light-rotate, not two of them");
    if (!s.stats.empty() && s.frames == 0) throw UsageError("--stats times a turntable: add --frames N");
    if (!timingOnly) {
        std::string ext = std::filesystem::path(s.output).extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
        if (ext != ".exr" && ext != ".png" && ext != ".jpg" && ext != ".jpeg" && ext != ".hdr")
            throw Error(s.output, "unknown image extension '" + ext + "' (.exr, .png, .jpg, .hdr)");
    }
}

// The scene (world-space triangles, textures), its transfer and cameras;
// warns about what loading skipped or repaired. `triangles` counts them.
RenderScene loadRenderScene(const EvaluateSettings& s, const Context& ctx, std::size_t& triangles, std::vector<std::string>& files) {
    const GltfDocument doc(s.mesh, s.gltfOptions);
    files = doc.files();
    RenderScene rs;
    rs.scene = loadScene(doc, {.loadTextures = true, .warnMaterials = true});
    for (const std::string& w : rs.scene.warnings) ctx.warn(w);
    if (rs.scene.degenerateTriangles > 0)
        ctx.warn(s.mesh + ": skipped " + std::to_string(rs.scene.degenerateTriangles) + " degenerate triangles");
    if (rs.scene.zeroNormals > 0)
        ctx.warn(s.mesh + ": replaced " + std::to_string(rs.scene.zeroNormals) + " zero or non-finite normals by computed ones");
    if (rs.scene.skippedPrimitives > 0) ctx.warn(s.mesh + ": skipped " + std::to_string(rs.scene.skippedPrimitives) + " point and line primitives");
    triangles = 0;
    for (const ScenePrimitive& p : rs.scene.primitives) triangles += p.triangles.size() / 3;
    if (triangles == 0) ctx.warn(s.mesh + ": no triangles to draw; the image is the background alone");
    if (const std::vector<std::string> stale = staleTransferMetadata(doc); !stale.empty())
        throw Error(s.mesh, "stale transfer metadata: " + stale.front() + " (bake again with shbake prt)");
    rs.transfer = gltfTransfer(doc, rs.scene);
    rs.cameras = gltfCameras(doc);
    return rs;
}

// "PRT (shadowed, lmax 4) on 1 primitive(s), irradiance matrices on 2
// primitive(s)": what the renderer shades each primitive with.
std::string shadingSummary(const Renderer& renderer, const RenderScene& rs, int transferLmax) {
    int prtPrims = 0, matrixPrims = 0;
    std::string modes;
    for (std::size_t k = 0; k < rs.scene.primitives.size(); ++k) {
        if (renderer.primitiveShading(k) == Shading::Prt) {
            ++prtPrims;
            const std::string m = rs.transfer[k].mode.empty() ? "transfer" : rs.transfer[k].mode;
            if (modes.find(m) == std::string::npos) modes += (modes.empty() ? "" : "/") + m;
        } else {
            ++matrixPrims;
        }
    }
    std::string shadingText;
    if (prtPrims) shadingText += "PRT (" + modes + ", lmax " + std::to_string(transferLmax) + ") on " + std::to_string(prtPrims) + " primitive(s)";
    if (matrixPrims) shadingText += std::string(prtPrims ? ", " : "") + "irradiance matrices on " + std::to_string(matrixPrims) + " primitive(s)";
    if (shadingText.empty()) shadingText = "no primitives";
    return shadingText;
}

// The lighting's turn before any turntable: --rotate, --rotate-y or
// --light-rotate (missing angles are 0).
Mat3 lightRotation(const EvaluateSettings& s) {
    if (s.lightRotate.empty()) return rotationOf(s.rotation).matrix();
    const auto angle = [&](std::size_t i) { return i < s.lightRotate.size() ? s.lightRotate[i] : 0.0; };
    return rotationYawPitchRoll(angle(0), angle(1), angle(2));
}

int runEvaluate(const EvaluateSettings& s, const Context& ctx) {
    checkUsage(s);
    const bool timingOnly = s.output.empty();
    const bool lightIsProbe = !isCoefficientFile(s.light);
    if (!lightIsProbe && s.lmax >= 0) throw UsageError("--lmax applies to a probe; an SH file has its own lmax");
    std::vector<std::string> inputs{s.mesh};
    for (const std::string& f : lightIsProbe ? probeFiles(s.light, s.probeOptions) : std::vector<std::string>{s.light}) inputs.push_back(f);
    if (!timingOnly) refuseOverwritingInputs(s.frames > 0 ? framePath(s.output, 0) : s.output, inputs);
    const std::string target = timingOnly ? "" : s.frames > 0 ? framePath(s.output, 0) : s.output;
    checkDepfile(s.depfile, target);
    const auto t0 = std::chrono::steady_clock::now();

    std::size_t triangles = 0;
    std::vector<std::string> files;  // the mesh's, then the light's
    const RenderScene rs = loadRenderScene(s, ctx, triangles, files);
    files.insert(files.end(), inputs.begin() + 1, inputs.end());
    int transferLmax = -1;
    for (const PrimitiveTransfer& t : rs.transfer) transferLmax = std::max(transferLmax, t.lmax);
    const Shading shading = s.shading == "prt" ? Shading::Prt : s.shading == "matrix" ? Shading::Matrix : Shading::Auto;

    // Image size: --size, else 512 wide at a glTF camera's aspect ratio.
    int width = kDefaultWidth, height = kDefaultHeight;
    if (!s.size.empty()) std::tie(width, height) = parseSize(s.size);
    Camera camera = chooseCamera(s, rs, double(width) / height);
    if (s.size.empty() && camera.aspect > 0) height = std::clamp(int(std::lround(width / camera.aspect)), 1, 16384);
    if (!s.camera.empty() && (s.yaw != kDefaultYaw || s.pitch != kDefaultPitch || s.distance != 0 || s.fov != kDefaultFov))
        ctx.warn("--yaw, --pitch, --fov and --distance frame the bounding box; --camera " + s.camera + " ignores them");

    // The lighting: bands up to the transfer's lmax (PRT), at least 2 (matrices).
    LightingSettings lighting;
    lighting.lmax = s.lmax >= 0 ? s.lmax : shading == Shading::Matrix ? kMinProbeLmax : std::max(kMinProbeLmax, transferLmax);
    lighting.window = s.window;
    const Lighting light = prepareLighting(ctx, s.light, s.probeOptions, lighting);
    if (!light.sh.lights.empty())
        ctx.warn(s.light + ": its " + std::to_string(light.sh.lights.size()) + " directional lights are not rendered (only the SH)");
    const bool usesPrt = shading != Shading::Matrix && transferLmax >= 0;
    if (usesPrt && light.sh.lmax < transferLmax)
        ctx.warn((s.light.empty() ? probeName(s.light, s.probeOptions) : s.light) + ": lighting lmax " + std::to_string(light.sh.lmax) +
                 " is below the transfer's " + std::to_string(transferLmax) + "; the bands above count as zero");
    const Mat3 baseRotation = lightRotation(s);

    RenderSettings rset;
    rset.width = width, rset.height = height, rset.samples = s.samples, rset.shading = shading;
    rset.threads = ctx.global.threads;
    Renderer renderer(rs, rset);
    ctx.detail("OpenGL: " + renderer.rendererName());
    renderer.setLighting(light.sh);
    renderer.setBackground(chooseBackground(s, ctx, light.sh, lightIsProbe));
    if (shading == Shading::Auto && transferLmax < 0)
        ctx.detail(s.mesh + ": no _PRT_ attributes; shading with the irradiance matrices (bake transfer with shbake prt)");

    const Float3 centre{0.5f * (rs.scene.boundsMin[0] + rs.scene.boundsMax[0]), 0.5f * (rs.scene.boundsMin[1] + rs.scene.boundsMax[1]),
                        0.5f * (rs.scene.boundsMin[2] + rs.scene.boundsMax[2])};
    const bool turnCamera = s.turn == "camera";
    const Pipeline pipeline = s.pipeline == "forward"         ? Pipeline::Forward
                              : s.pipeline == "visibility"    ? Pipeline::Visibility
                              : s.pipeline == "visibility-gl" ? Pipeline::VisibilityGl
                              : s.frames > 0 && !turnCamera   ? Pipeline::Visibility
                                                              : Pipeline::Forward;

    const std::string shadingText = shadingSummary(renderer, rs, transferLmax);

    auto metadata = [&](int frame, const Mat3& rotation) {
        ImageMetadata m{
            {"shbake:content", "exit radiance of the mesh: PRT B = albedo * sum_i L_i T_i, or albedo * E(n) / pi with E = n^T M n"},
            {"shbake:colorspace", "lin_rec709 (scene-linear) in EXR; PNG through the OCIO display transform"},
            {"shbake:alpha", "coverage; EXR premultiplied, PNG straight"},
            {"shbake:frame", "glTF world: right-handed, +Y up"},
            {"shbake:mesh", std::filesystem::path(s.mesh).filename().string()},
            {"shbake:light", std::filesystem::path(s.light.empty() ? probeName(s.light, s.probeOptions) : s.light).filename().string()},
            {"shbake:lighting_lmax", std::to_string(light.sh.lmax)},
            {"shbake:window", light.sh.window},
            {"shbake:shading", shadingText},
            {"shbake:camera", camera.name},
            {"shbake:samples", std::to_string(s.samples)},
        };
        std::string rot;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) rot += (rot.empty() ? "" : " ") + fmt("%.9g", rotation[i][j]);
        m.push_back({"shbake:light_rotation", rot});
        if (frame >= 0) m.push_back({"shbake:frame_index", std::to_string(frame)});
        return m;
    };
    auto write = [&](const std::string& path, Image img, int frame, const Mat3& rotation) {
        std::string ext = std::filesystem::path(path).extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
        if (ext == ".hdr") {  // Radiance HDR has no alpha: the premultiplied colour alone
            std::vector<float> rgb(std::size_t(img.width) * img.height * 3);
            for (std::size_t i = 0; i < rgb.size() / 3; ++i)
                for (int c = 0; c < 3; ++c) rgb[3 * i + c] = img.rgba[4 * i + c];
            writeImage(path, img.width, img.height, 3, rgb, metadata(frame, rotation));
            return;
        }
        if (ext != ".exr") unpremultiply(img);  // PNG/JPEG store straight alpha
        writeImage(path, img.width, img.height, 4, img.rgba, metadata(frame, rotation));
    };

    if (s.frames == 0) {
        FrameTiming timing;
        const Image img = renderer.render(camera, baseRotation, pipeline, &timing);
        write(s.output, img, -1, baseRotation);
        writeDepfile(s.depfile, target, files, lightIsProbe);
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ctx.note(s.mesh + " -> " + s.output + ": " + std::to_string(width) + "x" + std::to_string(height) + ", " +
                 std::to_string(s.samples) + " samples, " + shadingText + ", " + std::to_string(triangles) + " triangles, " +
                 formatSeconds(secs) + " (render " + formatSeconds(timing.total) + ")");
        return kExitOk;
    }

    // A turntable: frame k turns the light (or the camera) by 360° k / N
    // about +Y. Writing files is not timed.
    std::vector<double> totals, lightingT, rasterT, resolveT, readbackT;
    for (int k = 0; k < s.frames; ++k) {
        const double angle = 360.0 * k / s.frames;
        const Mat3 rotation = turnCamera ? baseRotation : multiply(rotationY(angle), baseRotation);
        const Camera cam = turnCamera ? orbitCamera(camera, centre, angle) : camera;
        FrameTiming t;
        if (timingOnly) {
            renderer.draw(cam, rotation, pipeline, &t);
        } else {
            const Image img = renderer.render(cam, rotation, pipeline, &t);
            write(framePath(s.output, k), img, k, rotation);
        }
        if (k + 1 == s.frames) writeDepfile(s.depfile, target, files, lightIsProbe);  // its target: frame 0
        totals.push_back(t.total), lightingT.push_back(t.lighting), rasterT.push_back(t.raster);
        resolveT.push_back(t.resolve), readbackT.push_back(t.readback);
    }
    const double med = median(totals), fps = med > 0 ? 1 / med : 0;
    // The first frame pays for the visibility pass: steady frames are the rest.
    std::vector<double> steady(totals.begin() + (totals.size() > 1 ? 1 : 0), totals.end());
    const double medSteady = median(steady);
    const std::string pipeName = pipeline == Pipeline::Forward      ? "forward"
                                 : pipeline == Pipeline::Visibility ? "visibility"
                                                                    : "visibility-gl";
    ctx.note(s.mesh + ": " + std::to_string(s.frames) + " frames " + std::to_string(width) + "x" + std::to_string(height) + ", " +
             std::to_string(s.samples) + " samples, " + (turnCamera ? "camera" : "light") + " turn, " + pipeName + " pipeline, " +
             shadingText + ": " + fmt("%.1f", fps) + " fps (median frame " + fmt("%.2f", med * 1e3) + " ms; first frame " +
             fmt("%.2f", totals.front() * 1e3) + " ms" + (timingOnly ? "; no readback" : "; readback included, file writing not") + ")");
    if (!s.stats.empty()) {
        nlohmann::ordered_json j;
        j["schema"] = "shbake-evaluate-stats/1";
        j["generator"] = std::string("shbake ") + version();
        j["mesh"] = s.mesh;
        j["light"] = s.light.empty() ? probeName(s.light, s.probeOptions) : s.light;
        j["renderer"] = renderer.rendererName();
        j["threads"] = ctx.global.threads;
        j["width"] = width, j["height"] = height, j["samples"] = s.samples;
        j["triangles"] = triangles;
        std::size_t vertices = 0;
        for (const ScenePrimitive& p : rs.scene.primitives) vertices += p.positions.size();
        j["vertices"] = vertices;
        j["shading"] = shadingText;
        j["transfer_lmax"] = transferLmax;
        j["turn"] = turnCamera ? "camera" : "light";
        j["pipeline"] = pipeName;
        j["frames"] = s.frames;
        j["readback"] = !timingOnly;
        j["fps_median"] = fps;
        j["frame_ms_median"] = med * 1e3;
        j["frame_ms_median_after_first"] = medSteady * 1e3;
        j["first_frame_ms"] = totals.front() * 1e3;
        j["stage_ms_median"] = {{"lighting", median(lightingT) * 1e3},
                                {"raster", median(rasterT) * 1e3},
                                {"resolve", median(resolveT) * 1e3},
                                {"readback_or_finish", median(readbackT) * 1e3}};
        j["frame_ms"] = nlohmann::ordered_json::array();
        for (double t : totals) j["frame_ms"].push_back(t * 1e3);
        writeOutput(s.stats, dumpJson(j) + "\n");
    }
    return kExitOk;
}

}  // namespace

void registerEvaluate(CLI::App& app, Runner& run) {
    auto s = std::make_shared<EvaluateSettings>();
    CLI::App* cmd = app.add_subcommand("evaluate", "Render a mesh lit by SH lighting through software OpenGL (EXR or PNG)");
    cmd->add_option("mesh", s->mesh, "Input glTF (.gltf or .glb); PRT shading where it has _PRT_ attributes (shbake prt)");
    cmd->add_option("--light", s->light, "Light probe (any layout), or an SH coefficient file (.json) of shbake project");
    cmd->add_option("-o,--output", s->output,
                    "Output image: .exr (scene-linear float, premultiplied alpha) or .png (OCIO sRGB display). "
                    "With --frames a pattern such as out_%04d.png; omit it to time frames only");
    cmd->add_option("--shading", s->shading,
                    std::string("auto (PRT where there is transfer, else the irradiance matrices), prt or matrix. Default: ") +
                        kDefaultShading)
        ->check(CLI::IsMember({"auto", "prt", "matrix"}));
    cmd->add_option("--camera", s->camera, "A glTF camera by name or by index in the file's cameras. Default: frame the bounding box");
    cmd->add_option("--yaw", s->yaw, "Camera direction about +Y, degrees (0 looks from +Z toward -Z). Default: " + fmt("%g", kDefaultYaw));
    cmd->add_option("--pitch", s->pitch, "Camera elevation, degrees (positive looks down). Default: " + fmt("%g", kDefaultPitch))
        ->check(CLI::Range(-90.0, 90.0));
    cmd->add_option("--fov", s->fov, "Vertical field of view, degrees. Default: " + fmt("%g", kDefaultFov))
        ->check(CLI::Range(1.0, 170.0));
    cmd->add_option("--distance", s->distance,
                    "Camera distance from the bounding box centre, scene units. Default: fit the bounding sphere")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--size", s->size,
                    "Image size WxH. Default: " + std::to_string(kDefaultWidth) + "x" + std::to_string(kDefaultHeight) +
                        " (a glTF camera's aspect ratio sets the height)");
    cmd->add_option("--samples", s->samples,
                    "Samples per pixel (multisampling): 1 or a count the driver offers (llvmpipe: 4). Default: " +
                        std::to_string(kDefaultSamples))
        ->check(CLI::Range(1, 64));
    cmd->add_option("--background", s->background,
                    "probe (the probe's own pixels), sh (the SH lighting), transparent (alpha 0) or R,G,B (linear). "
                    "Default: probe for a probe, transparent for an SH file");
    addRotationOptions(*cmd, s->rotation);
    cmd->add_option("--light-rotate", s->lightRotate, "The older spelling of --rotate, YAW[,PITCH[,ROLL]] (missing angles are 0)")
        ->expected(1, 3)
        ->delimiter(',');
    cmd->add_option("--lmax", s->lmax,
                    "Bands to project from a probe. Default: the transfer's lmax, at least " + std::to_string(kMinProbeLmax))
        ->check(CLI::Range(0, kMaxLmax));
    cmd->add_option("--window", s->window,
                    std::string("Window against ringing: none, hann, lanczos, sloan[=LAMBDA] or auto. Default: ") + kDefaultWindow)
        ->check([](const std::string& w) {
            try {
                parseWindow(w);
                return std::string();
            } catch (const Error& e) {
                return e.cause();
            }
        });
    cmd->add_option("--frames", s->frames,
                    "Render a turntable of N frames, turning the light (or camera, --turn) by 360/N degrees each, and "
                    "print the median frames per second. Default: " + std::to_string(kDefaultFrames) + " (one image)")
        ->check(CLI::Range(0, 1000000));
    cmd->add_option("--turn", s->turn, std::string("What the turntable turns: light or camera. Default: ") + kDefaultTurn)
        ->check(CLI::IsMember({"light", "camera"}));
    cmd->add_option("--pipeline", s->pipeline,
                    "auto (visibility for a light turntable, else forward), forward (draw and shade every triangle), "
                    "visibility (rasterise once per view, shade each frame on the CPU) or visibility-gl (the same, "
                    "shaded by an OpenGL pass). Default: " + std::string(kDefaultPipeline))
        ->check(CLI::IsMember({"auto", "forward", "visibility", "visibility-gl"}));
    cmd->add_option("--stats", s->stats, "Write the turntable's timings as JSON to FILE");
    addGltfOptions(*cmd, s->gltfOptions);
    addProbeOptions(*cmd, s->probeOptions);
    addDepfileOption(*cmd, s->depfile);
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runEvaluate(*s, ctx); }; });
}

}  // namespace shbake::cli
