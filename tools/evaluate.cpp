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
#include "shbake/core/error.h"
#include "shbake/mesh/gltf.h"
#include "shbake/probe/image.h"
#include "shbake/core/output.h"
#include "shbake/render/medium.h"
#include "shbake/render/render.h"
#include "shbake/mesh/scene.h"
#include "shbake/core/sh.h"
#include "shbake/lighting/window.h"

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
    LightingSettings sun;  // --sun: only its sun and sunAuto are read
    int frames = kDefaultFrames;
    std::string turn = kDefaultTurn;
    std::string pipeline = kDefaultPipeline;
    std::string stats;
    GltfOptions gltfOptions;
    ProbeOptions probeOptions;
    std::string depfile;
    std::string grid, at;  // --grid GRID.json, --at X,Y,Z (tools/volume.cpp)
    std::string medium;    // --medium GRID.json (medium.h)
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
    if (s.mesh.empty() && s.medium.empty()) throw UsageError("a mesh is needed: shbake evaluate MESH --light PROBE -o IMAGE");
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
    if (!s.at.empty() && s.grid.empty()) throw UsageError("--at is where the mesh samples a --grid GRID.json");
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
    for (const PrimitiveTransfer& t : rs.transfer)
        for (const std::string& w : t.warnings) ctx.warn(w);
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

// What one run renders, prepared from the settings: the scene and its
// transfer, the image size and camera, the lighting, the pipeline.
struct Evaluation {
    bool lightIsProbe = true;
    bool timingOnly = false;        // no -o: frames are drawn and timed, not read back
    std::string target;             // the depfile's target: the image, or frame 0
    std::vector<std::string> files; // every file read (the depfile's prerequisites)
    RenderScene rs;
    std::size_t triangles = 0;
    int transferLmax = -1;          // -1: no primitive has transfer
    Shading shading = Shading::Auto;
    int width = kDefaultWidth, height = kDefaultHeight;
    Camera camera;
    Lighting light;
    Mat3 baseRotation;
    Pipeline pipeline = Pipeline::Forward;
    std::chrono::steady_clock::time_point start;
    GridLight gridLight;  // --grid: the mesh lit by a transfer grid
    std::shared_ptr<MediumRenderer> medium;  // --medium: ray marched over the image
};

// The usage checks that need the inputs' names; the outputs refused before
// anything is read.
void checkInputs(const EvaluateSettings& s, Evaluation& e) {
    e.timingOnly = s.output.empty();
    e.lightIsProbe = !isCoefficientFile(s.light);
    if (!e.lightIsProbe && s.lmax >= 0) throw UsageError("--lmax applies to a probe; an SH file has its own lmax");
    std::vector<std::string> inputs{s.mesh};
    for (const std::string& f : e.lightIsProbe ? probeFiles(s.light, s.probeOptions) : std::vector<std::string>{s.light})
        inputs.push_back(f);
    e.target = e.timingOnly ? "" : s.frames > 0 ? framePath(s.output, 0) : s.output;
    if (!e.timingOnly) refuseOverwritingInputs(e.target, inputs);
    checkDepfile(s.depfile, e.target);
    e.files.assign(inputs.begin() + 1, inputs.end());  // the light's; the mesh's go first (prepare)
}

// Image size: --size, else 512 wide at a glTF camera's aspect ratio.
void frameView(const EvaluateSettings& s, const Context& ctx, Evaluation& e) {
    if (!s.size.empty()) std::tie(e.width, e.height) = parseSize(s.size);
    e.camera = chooseCamera(s, e.rs, double(e.width) / e.height);
    if (s.size.empty() && e.camera.aspect > 0) e.height = std::clamp(int(std::lround(e.width / e.camera.aspect)), 1, 16384);
    if (!s.camera.empty() && (s.yaw != kDefaultYaw || s.pitch != kDefaultPitch || s.distance != 0 || s.fov != kDefaultFov))
        ctx.warn("--yaw, --pitch, --fov and --distance frame the bounding box; --camera " + s.camera + " ignores them");
}

// The lighting: bands up to the transfer's lmax (PRT), at least 2 (matrices).
void loadLight(const EvaluateSettings& s, const Context& ctx, Evaluation& e) {
    LightingSettings lighting;
    lighting.lmax = s.lmax >= 0                        ? s.lmax
                    : e.shading == Shading::Matrix     ? kMinProbeLmax
                                                       : std::max(kMinProbeLmax, e.transferLmax);
    lighting.window = s.window;
    lighting.sun = s.sun.sun, lighting.sunAuto = s.sun.sunAuto;
    e.light = prepareLighting(ctx, s.light, s.probeOptions, lighting);
    const bool usesPrt = e.shading != Shading::Matrix && e.transferLmax >= 0;
    if (usesPrt && e.light.sh.lmax < e.transferLmax)
        ctx.warn((s.light.empty() ? probeName(s.light, s.probeOptions) : s.light) + ": lighting lmax " +
                 std::to_string(e.light.sh.lmax) + " is below the transfer's " + std::to_string(e.transferLmax) +
                 "; the bands above count as zero");
    e.baseRotation = lightRotation(s);
}

Pipeline choosePipeline(const EvaluateSettings& s) {
    if (s.pipeline == "forward") return Pipeline::Forward;
    if (s.pipeline == "visibility") return Pipeline::Visibility;
    if (s.pipeline == "visibility-gl") return Pipeline::VisibilityGl;
    return s.frames > 0 && s.turn != "camera" ? Pipeline::Visibility : Pipeline::Forward;
}

const char* pipelineName(Pipeline p) {
    return p == Pipeline::Forward ? "forward" : p == Pipeline::Visibility ? "visibility" : "visibility-gl";
}

Evaluation prepare(const EvaluateSettings& s, const Context& ctx) {
    checkUsage(s);
    Evaluation e;
    checkInputs(s, e);
    e.start = std::chrono::steady_clock::now();
    std::vector<std::string> meshFiles;
    if (!s.mesh.empty()) e.rs = loadRenderScene(s, ctx, e.triangles, meshFiles);
    if (!s.medium.empty()) {
        e.medium = std::make_shared<MediumRenderer>(loadMedium(s.medium, &e.files));
        if (s.mesh.empty()) e.rs.scene.boundsMin = e.medium->layout().boundsMin, e.rs.scene.boundsMax = e.medium->layout().boundsMax;
    }
    e.files.insert(e.files.begin(), meshFiles.begin(), meshFiles.end());
    for (const PrimitiveTransfer& t : e.rs.transfer) e.transferLmax = std::max(e.transferLmax, t.lmax);
    e.shading = s.shading == "prt" ? Shading::Prt : s.shading == "matrix" ? Shading::Matrix : Shading::Auto;
    frameView(s, ctx, e);
    loadLight(s, ctx, e);
    if (e.medium && e.light.sh.lmax < e.medium->layout().lmax)
        ctx.warn(s.medium + ": lighting lmax " + std::to_string(e.light.sh.lmax) + " is below the medium's " +
                 std::to_string(e.medium->layout().lmax) + "; the bands above count as zero");
    if (!s.grid.empty()) {
        e.gridLight = loadGridLight(ctx, s.grid, s.at, e.rs, e.shading, e.files);  // primitives without transfer get the unshadowed one
        for (const PrimitiveTransfer& t : e.rs.transfer) e.transferLmax = std::max(e.transferLmax, t.lmax);
    }
    e.pipeline = choosePipeline(s);  // per-texel transfer too (render_texel.h): the fastest measured there as well
    // Glossy per-texel transfer is resolved per texel on the CPU (render_texel_glossy.h).
    if (s.pipeline == "auto" &&
        std::any_of(e.rs.transfer.begin(), e.rs.transfer.end(), [](const PrimitiveTransfer& t) { return t.visibilityOnly; }))
        e.pipeline = Pipeline::Visibility;
    return e;
}

ImageMetadata frameMetadata(const EvaluateSettings& s, const Evaluation& e, const std::string& shadingText, int frame,
                            const Mat3& rotation) {
    ImageMetadata m{
        {"shbake:content", "exit radiance of the mesh: PRT B = albedo * sum_i L_i T_i, or albedo * E(n) / pi with E = n^T M n"},
        {"shbake:colorspace", "lin_rec709 (scene-linear) in EXR; PNG through the OCIO display transform"},
        {"shbake:alpha", "coverage; EXR premultiplied, PNG straight"},
        {"shbake:frame", "glTF world: right-handed, +Y up"},
        {"shbake:mesh", std::filesystem::path(s.mesh).filename().string()},
        {"shbake:light", std::filesystem::path(s.light.empty() ? probeName(s.light, s.probeOptions) : s.light).filename().string()},
        {"shbake:lighting_lmax", std::to_string(e.light.sh.lmax)},
        {"shbake:window", e.light.sh.window},
        {"shbake:shading", shadingText},
        {"shbake:camera", e.camera.name},
        {"shbake:samples", std::to_string(s.samples)},
    };
    std::string rot;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) rot += (rot.empty() ? "" : " ") + fmt("%.9g", rotation[i][j]);
    m.push_back({"shbake:light_rotation", rot});
    if (!e.light.sh.lights.empty()) {
        m.push_back({"shbake:lights", lightsJson(e.light.sh.lights).dump()});
        m.push_back({"shbake:lights_shading",
                     "each light adds albedo * irradiance * max(n.direction, 0) * V / pi, V from a shadow map (hard shadows), "
                     "the lights turned with the lighting"});
    }
    if (e.medium)
        m.push_back({"shbake:medium", std::filesystem::path(s.medium).filename().string() +
                                          ": single scattering ray marched over the image (medium.h), one ray per pixel"});
    if (frame >= 0) m.push_back({"shbake:frame_index", std::to_string(frame)});
    return m;
}

void writeFrame(const std::string& path, Image img, const ImageMetadata& metadata) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".hdr") {  // Radiance HDR has no alpha: the premultiplied colour alone
        std::vector<float> rgb(std::size_t(img.width) * img.height * 3);
        for (std::size_t i = 0; i < rgb.size() / 3; ++i)
            for (int c = 0; c < 3; ++c) rgb[3 * i + c] = img.rgba[4 * i + c];
        writeImage(path, img.width, img.height, 3, rgb, metadata);
        return;
    }
    if (ext != ".exr") unpremultiply(img);  // PNG/JPEG store straight alpha
    writeImage(path, img.width, img.height, 4, img.rgba, metadata);
}

// --medium: the turned light (timed as lighting), then the march over the
// image (timed as resolve): per frame in the forward pipeline, else once
// per view (medium.h's reuseView).
void compositeMedium(MediumRenderer& medium, const SHCoefficients& light, const Mat3& rotation, const Camera& cam, Image& img,
                     Pipeline pipeline, FrameTiming& t) {
    const auto t0 = std::chrono::steady_clock::now();
    medium.setLighting(light, rotation);
    const auto t1 = std::chrono::steady_clock::now();
    medium.composite(cam, img, pipeline != Pipeline::Forward);
    const double a = std::chrono::duration<double>(t1 - t0).count(),
                 b = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    t.lighting += a, t.resolve += b, t.total += a + b;
}

// Per-stage times of a turntable's frames.
struct FrameTimes {
    std::vector<double> total, lighting, raster, resolve, readback;
};

// A turntable: frame k turns the light (or the camera) by 360° k / N about
// +Y. Writing files is not timed.
FrameTimes renderTurntable(const EvaluateSettings& s, const Evaluation& e, Renderer& renderer, const std::string& shadingText) {
    const Float3 centre{0.5f * (e.rs.scene.boundsMin[0] + e.rs.scene.boundsMax[0]),
                        0.5f * (e.rs.scene.boundsMin[1] + e.rs.scene.boundsMax[1]),
                        0.5f * (e.rs.scene.boundsMin[2] + e.rs.scene.boundsMax[2])};
    const bool turnCamera = s.turn == "camera";
    FrameTimes times;
    for (int k = 0; k < s.frames; ++k) {
        const double angle = 360.0 * k / s.frames;
        const Mat3 rotation = turnCamera ? e.baseRotation : multiply(rotationY(angle), e.baseRotation);
        const Camera cam = turnCamera ? orbitCamera(e.camera, centre, angle) : e.camera;
        FrameTiming t;
        if (e.gridLight.grid) lightByGrid(renderer, e.gridLight, e.light.sh, rotation, t);
        if (e.timingOnly && !e.medium) {
            renderer.draw(cam, rotation, e.pipeline, &t);
        } else {
            Image img = renderer.render(cam, rotation, e.pipeline, &t);
            if (e.medium) compositeMedium(*e.medium, e.light.sh, rotation, cam, img, e.pipeline, t);
            if (!e.timingOnly)
                writeFrame(framePath(s.output, k), img, frameMetadata(s, e, shadingText, k, rotation));
        }
        if (k + 1 == s.frames) writeDepfile(s.depfile, e.target, e.files, e.lightIsProbe);  // its target: frame 0
        times.total.push_back(t.total), times.lighting.push_back(t.lighting), times.raster.push_back(t.raster);
        times.resolve.push_back(t.resolve), times.readback.push_back(t.readback);
    }
    return times;
}

// --stats: the turntable's rates as JSON (schema shbake-evaluate-stats/1).
void writeStats(const EvaluateSettings& s, const Context& ctx, const Evaluation& e, const Renderer& renderer,
                const std::string& shadingText, const FrameTimes& times) {
    const double med = median(times.total);
    // The first frame pays for the visibility pass: steady frames are the rest.
    const std::vector<double> steady(times.total.begin() + (times.total.size() > 1 ? 1 : 0), times.total.end());
    nlohmann::ordered_json j;
    j["schema"] = "shbake-evaluate-stats/1";
    j["generator"] = std::string("shbake ") + version();
    j["mesh"] = s.mesh;
    j["light"] = s.light.empty() ? probeName(s.light, s.probeOptions) : s.light;
    j["renderer"] = renderer.rendererName();
    j["threads"] = ctx.global.threads;
    j["width"] = e.width, j["height"] = e.height, j["samples"] = s.samples;
    j["triangles"] = e.triangles;
    std::size_t vertices = 0;
    for (const ScenePrimitive& p : e.rs.scene.primitives) vertices += p.positions.size();
    j["vertices"] = vertices;
    j["shading"] = shadingText;
    j["transfer_lmax"] = e.transferLmax;
    j["turn"] = s.turn == "camera" ? "camera" : "light";
    j["pipeline"] = pipelineName(e.pipeline);
    j["frames"] = s.frames;
    j["readback"] = !e.timingOnly;
    j["fps_median"] = med > 0 ? 1 / med : 0;
    j["frame_ms_median"] = med * 1e3;
    j["frame_ms_median_after_first"] = median(steady) * 1e3;
    j["first_frame_ms"] = times.total.front() * 1e3;
    j["stage_ms_median"] = {{"lighting", median(times.lighting) * 1e3},
                            {"raster", median(times.raster) * 1e3},
                            {"resolve", median(times.resolve) * 1e3},
                            {"readback_or_finish", median(times.readback) * 1e3}};
    j["frame_ms"] = nlohmann::ordered_json::array();
    for (double t : times.total) j["frame_ms"].push_back(t * 1e3);
    writeOutput(s.stats, dumpJson(j) + "\n");
}

int runEvaluate(const EvaluateSettings& s, const Context& ctx) {
    const Evaluation e = prepare(s, ctx);
    RenderSettings rset;
    rset.width = e.width, rset.height = e.height, rset.samples = s.samples, rset.shading = e.shading;
    rset.threads = ctx.global.threads;
    Renderer renderer(e.rs, rset);
    ctx.detail("OpenGL: " + renderer.rendererName());
    renderer.setLighting(e.light.sh);
    renderer.setBackground(chooseBackground(s, ctx, e.light.sh, e.lightIsProbe));
    if (e.shading == Shading::Auto && e.transferLmax < 0)
        ctx.detail(s.mesh + ": no _PRT_ attributes; shading with the irradiance matrices (bake transfer with shbake prt)");
    const std::string shadingText = shadingSummary(renderer, e.rs, e.transferLmax);

    if (s.frames == 0) {
        FrameTiming timing;
        if (e.gridLight.grid) lightByGrid(renderer, e.gridLight, e.light.sh, e.baseRotation, timing);
        Image img = renderer.render(e.camera, e.baseRotation, e.pipeline, &timing);
        if (e.medium) compositeMedium(*e.medium, e.light.sh, e.baseRotation, e.camera, img, e.pipeline, timing);
        writeFrame(s.output, img, frameMetadata(s, e, shadingText, -1, e.baseRotation));
        writeDepfile(s.depfile, e.target, e.files, e.lightIsProbe);
        const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - e.start).count();
        ctx.note(s.mesh + " -> " + s.output + ": " + std::to_string(e.width) + "x" + std::to_string(e.height) + ", " +
                 std::to_string(s.samples) + " samples, " + shadingText + ", " + std::to_string(e.triangles) + " triangles, " +
                 formatSeconds(secs) + " (render " + formatSeconds(timing.total) + ")");
        return kExitOk;
    }
    const FrameTimes times = renderTurntable(s, e, renderer, shadingText);
    const double med = median(times.total), fps = med > 0 ? 1 / med : 0;
    ctx.note(s.mesh + ": " + std::to_string(s.frames) + " frames " + std::to_string(e.width) + "x" + std::to_string(e.height) +
             ", " + std::to_string(s.samples) + " samples, " + (s.turn == "camera" ? "camera" : "light") + " turn, " +
             pipelineName(e.pipeline) + " pipeline, " + shadingText + ": " + fmt("%.1f", fps) + " fps (median frame " +
             fmt("%.2f", med * 1e3) + " ms; first frame " + fmt("%.2f", times.total.front() * 1e3) + " ms" +
             (e.timingOnly ? "; no readback" : "; readback included, file writing not") + ")");
    if (!s.stats.empty()) writeStats(s, ctx, e, renderer, shadingText, times);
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
        ->check(parsedCheck([](const std::string& w) { parseWindow(w); }));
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
    cmd->add_option("--grid", s->grid,
                    "Light the mesh by a transfer grid of shbake volume (GRID.json), per vertex: the incident radiance "
                    "M(p) L at each vertex p of the mesh placed at --at, M trilinear between the grid's points without "
                    "crossing walls, L the turned --light; then its diffuse transfer (unshadowed where it has none)");
    cmd->add_option("--medium", s->medium,
                    "Ray march a medium's grid of shbake volume --density (GRID.json) over the image, lit by the turned "
                    "--light: single scattering and the transmittance of the background; the mesh is then optional");
    cmd->add_option("--at", s->at,
                    "Where the --grid holds the mesh's bounding box's centre, X,Y,Z in world units. Default: where it stands");
    addGltfOptions(*cmd, s->gltfOptions);
    addSunOption(*cmd, s->sun,
                 "The lights add their clamped cosines with hard shadows from a shadow map per light (every pipeline), "
                 "turned with the lighting; the SH (and the transfer) hold the rest");
    addProbeOptions(*cmd, s->probeOptions);
    addDepfileOption(*cmd, s->depfile);
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runEvaluate(*s, ctx); }; });
}

}  // namespace shbake::cli
