// shbake volume [SCENE] -o GRID.json: transfer at the points of a 3-D grid
// (volume.h), in a scene and/or a participating medium, written as a JSON
// header and a raw file of 3-D textures beside it (volume_format.h).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "cli.h"
#include "shbake/core/error.h"
#include "shbake/core/output.h"
#include "shbake/mesh/scene.h"
#include "shbake/transfer/volume.h"
#include "shbake/mesh/volume_format.h"

namespace shbake::cli {

namespace {

struct VolumeCliSettings {
    std::string scene;
    std::string output;
    std::array<int, 3> grid{16, 16, 16};
    std::string bounds = "auto";
    int lmax = 2;
    int rays = kDefaultVolumeRays;
    std::uint64_t seed = 0;
    Sequence sequence = Sequence::Sobol;
    bool half = false;
    double backfaceThreshold = kDefaultBackfaceThreshold;
    std::string density;
    std::array<int, 3> densityGrid{0, 0, 0};
    double sigma = 1;
    Phase phase;  // None unless --phase
    int scatterPasses = 0;
    int bounces = 0;
    double tolerance = kDefaultTolerance;
    GltfOptions gltfOptions;
    std::string depfile;
};

// --bounds x0,y0,z0,x1,y1,z1 (six finite numbers), or "auto".
std::array<float, 6> parseBoundsText(const std::string& text) {
    std::array<float, 6> b{};
    char extra;
    if (std::sscanf(text.c_str(), "%f,%f,%f,%f,%f,%f%c", &b[0], &b[1], &b[2], &b[3], &b[4], &b[5], &extra) != 6)
        throw Error("", "takes auto or x0,y0,z0,x1,y1,z1, not '" + text + "'");
    for (float v : b)
        if (!std::isfinite(v)) throw Error("", "takes finite numbers, not '" + text + "'");
    return b;
}

// The data file beside GRID.json: GRID.bin.
std::string binPathOf(const std::string& output) {
    return std::filesystem::path(output).replace_extension(".bin").string();
}

void writeFileTo(const std::string& path, const std::string& data) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out.write(data.data(), std::streamsize(data.size())) || !out.flush()) throw Error(path, "cannot write");
}

int runVolume(const VolumeCliSettings& s, const Context& ctx) {
    if (s.scene.empty() && s.density.empty()) throw UsageError("a scene or a --density is needed: shbake volume SCENE -o GRID.json");
    if (s.output.empty()) throw UsageError("an output is needed: -o GRID.json");
    if (std::filesystem::path(s.output).extension() != ".json") throw UsageError("the output must end in .json: " + s.output);
    if (!s.density.empty() && s.phase.kind == PhaseKind::None) throw UsageError("--density needs --phase iso or --phase hg=G");
    if (s.density.empty() && s.phase.kind != PhaseKind::None) throw UsageError("--phase applies to a --density medium only");
    const bool vdb = std::filesystem::path(s.density).extension() == ".vdb";
    if (!s.density.empty() && !vdb && s.densityGrid[0] == 0)
        throw UsageError("a raw --density file needs --density-grid NXxNYxNZ");
    if (s.scatterPasses > 0 && s.density.empty()) throw UsageError("--scatter-passes needs a --density medium");
    if (s.bounces > 0 && (s.scene.empty() || !s.density.empty()))
        throw UsageError("--bounces is for a scene's grid without a --density medium");
    if ((s.density.empty() || vdb) && s.densityGrid[0] != 0)
        throw UsageError("--density-grid describes a raw --density file (a .vdb has its own)");
    if (s.scene.empty() && !vdb && s.bounds == "auto")
        throw UsageError("a raw --density medium without a scene needs --bounds x0,y0,z0,x1,y1,z1");
    const std::string bin = binPathOf(s.output);
    std::vector<std::string> inputs;
    if (!s.scene.empty()) inputs.push_back(s.scene);
    if (!s.density.empty()) inputs.push_back(s.density);
    refuseOverwritingInputs(s.output, inputs);
    refuseOverwritingInputs(bin, inputs);
    checkOutputPath(s.output);
    checkDepfile(s.depfile, s.output);
    const auto t0 = std::chrono::steady_clock::now();

    VolumeSettings settings;
    settings.size = s.grid;
    settings.lmax = s.lmax;
    settings.rays = s.rays;
    settings.seed = s.seed;
    settings.sequence = s.sequence;
    settings.backfaceThreshold = s.backfaceThreshold;
    settings.sigma = s.sigma;
    settings.phase = s.phase;
    settings.scatterPasses = s.scatterPasses;
    settings.bounces = s.bounces;
    settings.tolerance = s.tolerance;
    // Refused before the scene, the tracer and the values are allocated.
    const std::uint64_t points = std::uint64_t(s.grid[0]) * s.grid[1] * s.grid[2];
    checkVolumeMemory(s.output, points, volumeValuesPerPoint(s.lmax, s.phase, s.bounces > 0));

    std::unique_ptr<GltfDocument> doc;
    std::unique_ptr<Scene> scene;
    std::unique_ptr<RayTracer> tracer;
    std::vector<std::string> depInputs;
    if (!s.scene.empty()) {
        doc = std::make_unique<GltfDocument>(s.scene, s.gltfOptions);
        scene = std::make_unique<Scene>(loadScene(*doc));
        for (const std::string& w : scene->warnings) ctx.warn(w);
        if (scene->degenerateTriangles > 0)
            ctx.warn(s.scene + ": skipped " + std::to_string(scene->degenerateTriangles) + " degenerate triangles");
        depInputs = doc->files();
    }
    DensityGrid medium;
    if (vdb) medium = readVdbDensity(s.density);
    if (s.bounds == "auto" && scene) {
        settings.boundsMin = scene->boundsMin, settings.boundsMax = scene->boundsMax;
        checkVolumeBounds(s.scene, settings.boundsMin, settings.boundsMax);
    } else if (s.bounds == "auto") {
        settings.boundsMin = medium.boundsMin, settings.boundsMax = medium.boundsMax;
    } else {
        const auto b = parseBoundsText(s.bounds);
        settings.boundsMin = {b[0], b[1], b[2]}, settings.boundsMax = {b[3], b[4], b[5]};
        checkVolumeBounds(s.scene.empty() ? s.density : s.scene, settings.boundsMin, settings.boundsMax);
    }
    std::uint64_t inside = 0;
    if (scene) {
        inside = trianglesInBounds(*scene, settings.boundsMin, settings.boundsMax);
        if (inside == 0) ctx.warn(s.scene + ": no triangle of the scene is inside the bounds; the grid sees the open sky");
        std::vector<TriangleMeshView> views;
        for (const ScenePrimitive& prim : scene->primitives) views.push_back({prim.positions, prim.triangles});
        tracer = std::make_unique<RayTracer>(views);
    }
    if (!s.density.empty()) {
        if (!vdb) medium = readRawDensity(s.density, s.densityGrid, settings.boundsMin, settings.boundsMax);
        settings.medium = &medium;
        depInputs.push_back(s.density);
    }

    VolumeResult result;
    try {
        result = computeVolumeTransfer(tracer.get(), scene.get(), settings);
    } catch (const Error& e) {
        throw Error(s.scene.empty() ? s.density : s.scene, e.cause());
    }
    result.layout.half = s.half;

    nlohmann::json header = volumeFormatMetadata(result.layout, std::filesystem::path(bin).filename().string());
    header["generator"] = std::string("shbake ") + version();
    header["shbakeVersion"] = version();
    if (!s.scene.empty()) header["source"] = std::filesystem::path(s.scene).filename().string();
    if (!s.density.empty()) {
        header["medium"] = {{"density", std::filesystem::path(s.density).filename().string()},
                            {"densityGrid", {medium.size[0], medium.size[1], medium.size[2]}},
                            {"densityBoundsMin", {medium.boundsMin[0], medium.boundsMin[1], medium.boundsMin[2]}},
                            {"densityBoundsMax", {medium.boundsMax[0], medium.boundsMax[1], medium.boundsMax[2]}},
                            {"sigma", s.sigma},
                            {"extinction", "sigma * density per world unit; density trilinear between its cell centres, "
                                           "0 outside densityBoundsMin..densityBoundsMax"},
                            {"phase", phaseName(s.phase)},
                            {"scattering", s.scatterPasses == 0 ? std::string("single")
                                                                : "single and multiple: " + std::to_string(s.scatterPasses) +
                                                                      (s.phase.kind == PhaseKind::Isotropic
                                                                           ? " passes, t <- t_single + (1/N) sum_j integral of T "
                                                                             "sigma t ds along the point's rays (orders 1.."
                                                                           : " passes, M' <- M'_single + diag(g^l) (4 pi/N) sum_j "
                                                                             "Y(w_j) Y(w_j)^T integral of T sigma M' ds along the "
                                                                             "point's rays (orders 1..") +
                                                                      std::to_string(s.scatterPasses + 1) + "), albedo 1"},
                            {"scatterPassChange", result.passChange},
                            {"transmittance", "exp(-optical depth), midpoint rule on steps of at most a quarter cell"}};
    }
    header["rays"] = s.rays;
    header["sequence"] = s.sequence == Sequence::Sobol ? "sobol" : "random";
    header["sampling"] = "uniform sphere: z = 1 - 2u, phi = 2 pi v, point p's 2-D sequence seeded by hashSeed(seed, p); "
                         "M_p = I - (4 pi / N) sum_j (1 - T_j) Y(w_j) Y(w_j)^T";
    header["seed"] = s.seed;
    header["rayOrigins"] = "the grid point itself; no triangle ignored";
    header["invalidPoints"] = {{"rule", "more than backfaceThreshold of the rays hit back faces of single-sided triangles"},
                               {"backfaceThreshold", s.backfaceThreshold},
                               {"count", result.invalid},
                               {"fill", "mean of the face neighbours that had a value before the pass, pass by pass"},
                               {"passes", result.fillPasses}};
    header["leaks"] = "flags bits 4..128: the segment to each face neighbour is clear of geometry; interpolate only "
                      "between corners whose segments are clear";
    header["trianglesInBounds"] = inside;
    if (s.bounces > 0)
        header["interreflection"] = {
            {"walk", "computeTransfer's: from each hit, cosine-weighted directions about the hit triangle's geometric "
                     "normal, throughput times the hit's diffuse albedo, Russian roulette with survival max(throughput), "
                     "escaping directions projected on the basis; back faces of single-sided triangles reflect nothing"},
            {"matrices", "M_c = I - (4 pi / N) sum_hit Y(w_j) Y(w_j)^T + (4 pi / N) sum_hit Y(w_j) (beta_c Y(d_j))^T"},
            {"maxBounces", s.bounces},
            {"tolerance", s.tolerance},
            {"bounceLimit", result.bounceLimit},
            {"maxAlbedo", result.maxAlbedo},
            {"bounceRays", result.bounceRays}};

    const std::string data = encodeVolumeGrid(result.layout, result.values, result.flags);
    AtomicOutput binOut(bin), headerOut(s.output);
    writeFileTo(binOut.tempPath(), data);
    writeFileTo(headerOut.tempPath(), dumpJson(nlohmann::ordered_json::parse(header.dump())));
    binOut.commit();
    headerOut.commit();
    writeDepfile(s.depfile, s.output, depInputs, false);

    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const VolumeLayout& L = result.layout;
    std::string summary = (s.scene.empty() ? s.density : s.scene) + " -> " + s.output + " + " +
                          std::filesystem::path(bin).filename().string() + ": " + std::to_string(L.size[0]) + "x" +
                          std::to_string(L.size[1]) + "x" + std::to_string(L.size[2]) + " points, lmax " +
                          std::to_string(L.lmax) + ", " + std::to_string(L.valuesPerPoint) + " values per point in " +
                          std::to_string(L.textures()) + " RGBA textures (" + (s.half ? "half" : "float") + ", " +
                          std::to_string(L.byteLength()) + " bytes), " + std::to_string(result.rays) + " rays (" +
                          fmt("%.2f", double(result.rays) / std::max(result.traceSeconds, 1e-9) / 1e6) + " Mrays/s)";
    if (!result.passChange.empty())
        summary += ", " + std::to_string(result.passChange.size()) + " scattering passes (last change " +
                   fmt("%.3g", result.passChange.back()) + " of the single-scattering values)";
    if (s.bounces > 0)
        summary += ", " + std::to_string(result.bounceRays) + " bounce rays (at most " + std::to_string(result.bounceLimit) +
                   " bounces)";
    if (scene)
        summary += ", " + std::to_string(result.invalid) + " points inside geometry filled in " +
                   std::to_string(result.fillPasses) + " passes, " + std::to_string(result.blockedEdges) + " of " +
                   std::to_string(result.edgeRays) + " neighbour segments blocked";
    ctx.note(summary + ", " + formatSeconds(secs));
    return kExitOk;
}

}  // namespace

GridLight loadGridLight(const Context& ctx, const std::string& path, const std::string& at, RenderScene& rs,
                        Shading shading, std::vector<std::string>& files) {
    GridLight g;
    auto grid = std::make_shared<VolumeGridData>(readVolumeGrid(path));
    const int n = shCount(grid->layout.lmax);
    if (grid->layout.valuesPerPoint != n * n && grid->layout.valuesPerPoint != 3 * n * n)
        throw Error(path, "holds a medium's vectors, not the incident radiance matrices of a scene grid");
    Float3 centre;
    for (int a = 0; a < 3; ++a) centre[a] = g.at[a] = 0.5f * (rs.scene.boundsMin[a] + rs.scene.boundsMax[a]);
    if (!at.empty()) {
        char extra;
        if (std::sscanf(at.c_str(), "%f,%f,%f%c", &g.at[0], &g.at[1], &g.at[2], &extra) != 3 || !std::isfinite(g.at[0]) ||
            !std::isfinite(g.at[1]) || !std::isfinite(g.at[2]))
            throw UsageError("--at takes X,Y,Z, not '" + at + "'");
    }
    if (shading != Shading::Matrix) addUnshadowedTransfer(rs, std::min(grid->layout.lmax, 2));  // the matrices' bands
    const Float3 offset{g.at[0] - centre[0], g.at[1] - centre[1], g.at[2] - centre[2]};
    auto vertices = std::make_shared<GridVertexLight>(gridVertexLight(*grid, rs, offset));
    if (vertices->outside > 0)
        ctx.warn(path + ": " + std::to_string(vertices->outside) + " of the mesh's " + std::to_string(vertices->vertices) +
                 " vertices, placed at " + fmt("%g", g.at[0]) + "," + fmt("%g", g.at[1]) + "," + fmt("%g", g.at[2]) +
                 ", are outside the grid's bounds; the nearest points light them");
    files.push_back(path);
    files.push_back((std::filesystem::path(path).parent_path() / grid->header["data"]["uri"].get<std::string>()).string());
    g.grid = std::move(grid);
    g.vertices = std::move(vertices);
    return g;
}

namespace {

SHCoefficients gridLighting(const GridLight& g, const SHCoefficients& light, const Mat3& rotation) {
    SHCoefficients turned = light;
    rotateCoefficients(turned, rotation);
    const int lmax = g.grid->layout.lmax, n = shCount(lmax);
    std::vector<std::array<double, 3>> L(n, {0, 0, 0});
    for (int i = 0; i < n && i < int(turned.rgb.size()); ++i) L[i] = turned.rgb[i];
    SHCoefficients out = light;
    out.lmax = lmax;
    out.rgb = incidentRadianceAt(*g.grid, L, g.at);
    out.lights.clear();
    rotateCoefficients(out, transpose(rotation));
    return out;
}

}  // namespace

void lightByGrid(Renderer& renderer, const GridLight& g, const SHCoefficients& light, const Mat3& rotation,
                 FrameTiming& timing) {
    const auto t0 = std::chrono::steady_clock::now();
    renderer.setLighting(gridLighting(g, light, rotation));
    renderer.setVertexRadiance(gridVertexRadiance(*g.vertices, light, rotation));
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    timing.lighting += s, timing.total += s;
}

void registerVolume(CLI::App& app, Runner& run) {
    auto s = std::make_shared<VolumeCliSettings>();
    CLI::App* cmd = app.add_subcommand("volume", "Transfer at the points of a 3-D grid: in a scene, in a medium, or both");
    cmd->add_option("scene", s->scene, "Input glTF (.gltf/.glb) whose triangles shadow the grid; optional with --density");
    cmd->add_option("-o,--output", s->output, "Output header GRID.json; the data goes to GRID.bin beside it; required");
    addParsedOption<std::array<int, 3>>(*cmd, "--grid", s->grid, parseGridSize,
                                        "Grid points along x, y and z (cell-centred), at most " +
                                            std::to_string(kMaxVolumePoints) + " in all. Default: 16x16x16",
                                        "NXxNYxNZ");
    addParsedOption<std::string>(
        *cmd, "--bounds", s->bounds,
        [](const std::string& v) {
            if (v != "auto") parseBoundsText(v);
            return v;
        },
        "The grid's world-frame box: auto (the scene's bounds) or x0,y0,z0,x1,y1,z1. Default: auto", "auto|BOX");
    cmd->add_option("--lmax", s->lmax,
                    "Highest SH band of the transfer: (L+1)^2 coefficients, 0 to " + std::to_string(kMaxVolumeLmax) +
                        ". Default: " + std::to_string(s->lmax))
        ->check(CLI::Range(0, kMaxVolumeLmax));
    cmd->add_option("--rays", s->rays, "Rays per grid point, over the whole sphere. Default: " + std::to_string(s->rays))
        ->check(CLI::Range(1, 1 << 20));
    cmd->add_option("--seed", s->seed, "Seed of every point's ray directions. Default: " + std::to_string(s->seed));
    addEnumOption(*cmd, "--sequence", s->sequence, {{"sobol", Sequence::Sobol}, {"random", Sequence::Random}},
                  "Ray directions: sobol (Owen-scrambled Sobol, quasi-Monte Carlo) or random (independent)");
    cmd->add_option_function<std::string>(
           "--precision",
           [s](const std::string& text) {
               if (text != "float" && text != "half") throw CLI::ValidationError("--precision", "float or half, not " + text);
               s->half = text == "half";
           },
           "Values stored as float (RGBA32F textures) or half (RGBA16F, IEEE 754 binary16). Default: float")
        ->type_name("float|half");
    addFractionOption(*cmd, "--backface-threshold", s->backfaceThreshold,
                      "A point whose rays hit back faces more often than this (0.25 or 25%) is inside geometry: flagged "
                      "and filled from its neighbours. Default: " + fractionText(s->backfaceThreshold));
    cmd->add_option("--density", s->density,
                    "A participating medium: an OpenVDB file (.vdb: its first float grid, over its active voxels' box) "
                    "or a raw density grid (little-endian float32, x fastest) spanning --bounds");
    addParsedOption<std::array<int, 3>>(*cmd, "--density-grid", s->densityGrid, parseGridSize,
                                        "A raw --density file's voxels along x, y and z", "NXxNYxNZ");
    cmd->add_option("--sigma", s->sigma, "Extinction per world unit of a unit density. Default: 1")
        ->check(CLI::NonNegativeNumber);
    addParsedOption<Phase>(*cmd, "--phase", s->phase, parsePhase,
                           "The medium's phase function: iso (isotropic: a vector per point) or hg=G (Henyey-Greenstein, "
                           "-1 < G < 1: a matrix per point); needed with --density",
                           "iso|hg=G");
    cmd->add_option("--scatter-passes", s->scatterPasses,
                    "Multiple scattering in a medium, iso or hg=G (albedo 1): passes that gather the light scattered by the "
                    "grid's other points along each point's rays; after N passes orders 1 to N+1. Default: 0 (single)")
        ->check(CLI::Range(0, 1000));
    cmd->add_option("--bounces", s->bounces,
                    "Interreflection in a scene's grid (no --density): rays that hit the scene bring back the light its "
                    "surfaces reflect (diffuse, their albedo), at most N bounces; RGB matrices. Default: 0 (shadowing only)")
        ->check(CLI::Range(0, 1000));
    cmd->add_option("--bounce-tolerance", s->tolerance,
                    "With --bounces: stop the walks once the transfer more bounces could add is at most this. Default: " +
                        fmt("%g", s->tolerance))
        ->check(CLI::NonNegativeNumber);
    addGltfOptions(*cmd, s->gltfOptions);
    addDepfileOption(*cmd, s->depfile);
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runVolume(*s, ctx); }; });
}

}  // namespace shbake::cli
