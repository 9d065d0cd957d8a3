// shbake prt MESH -o OUT: per-vertex radiance transfer baked into a copy of
// a glTF file. The pipeline, one stage per library module:
//   gltf (read) → scene (world-space triangles) → raytrace (Embree BVH)
//   → transfer (samples at the vertices, T per sample) → gltf (write).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>

#include <fnmatch.h>
#include <unistd.h>

#include "cli.h"
#include "shbake/error.h"
#include "shbake/gltf.h"
#include "shbake/output.h"
#include "shbake/raytrace.h"
#include "shbake/scene.h"
#include "shbake/sh.h"
#include "shbake/transfer.h"

namespace shbake::cli {

namespace {

// Field names mirror the flags; defaults are transfer.h's constants.
struct PrtSettings {
    std::string mesh;
    std::string output;
    TransferMode transfer = TransferMode::Shadowed;
    int lmax = kDefaultLmax;
    int rays = kDefaultRays;
    int bounces = kDefaultBounces;
    double tolerance = kDefaultTolerance;
    std::uint64_t seed = 0;
    Sequence sequence = Sequence::Sobol;
    std::vector<std::string> receivers{"*"};
    std::vector<std::string> blockers{"*"};
    bool allowExternalUris = false;
};

bool matchesAny(const std::vector<std::string>& globs, const std::string& name) {
    for (const std::string& g : globs)
        if (::fnmatch(g.c_str(), name.c_str(), 0) == 0) return true;
    return false;
}

std::string fixed(double v, int digits) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

int runPrt(const PrtSettings& s, const Context& ctx) {
    if (s.mesh.empty()) throw UsageError("a mesh is needed: shbake prt MESH -o OUT");
    if (s.output.empty()) throw UsageError("an output is needed: -o OUT.glb or -o OUT.gltf");
    const std::string ext = std::filesystem::path(s.output).extension().string();
    if (ext != ".glb" && ext != ".gltf") throw UsageError("the output must end in .glb or .gltf: " + s.output);
    refuseOverwritingInputs(s.output, {s.mesh});
    const auto t0 = std::chrono::steady_clock::now();

    const GltfDocument doc(s.mesh, {s.allowExternalUris});
    const bool bounces = s.transfer == TransferMode::Interreflected || s.transfer == TransferMode::Auto;
    const Scene scene = loadScene(doc, {.loadTextures = bounces});
    for (const std::string& w : scene.warnings) ctx.warn(w);
    if (scene.degenerateTriangles > 0)
        ctx.warn(s.mesh + ": skipped " + std::to_string(scene.degenerateTriangles) + " degenerate triangles");
    if (scene.zeroNormals > 0)
        ctx.warn(s.mesh + ": replaced " + std::to_string(scene.zeroNormals) + " zero or non-finite normals by computed ones");

    const std::size_t P = scene.primitives.size();
    std::vector<char> receiver(P), blocker(P), withSamples(P);
    std::size_t receiverCount = 0;
    for (std::size_t p = 0; p < P; ++p) {
        const ScenePrimitive& prim = scene.primitives[p];
        receiver[p] = matchesAny(s.receivers, prim.nodeName) && !prim.positions.empty();
        blocker[p] = matchesAny(s.blockers, prim.nodeName);
        withSamples[p] = receiver[p] || (bounces && blocker[p]);
        receiverCount += receiver[p];
    }
    if (receiverCount == 0) throw Error(s.mesh, "no triangle primitive of the default scene matches --receivers");

    std::vector<TriangleMeshView> views(P);
    for (std::size_t p = 0; p < P; ++p)
        if (blocker[p]) views[p] = {scene.primitives[p].positions, scene.primitives[p].triangles};
    const RayTracer tracer(views);
    std::vector<std::int64_t> offset;
    const SampleSet samples = vertexSamples(scene, withSamples, blocker, tracer, offset);
    const VertexHitShading shading(scene, offset);
    ctx.detail(s.mesh + ": " + std::to_string(P) + " primitive instances, " + std::to_string(tracer.triangleCount()) +
               " blocking triangles, " + std::to_string(samples.size()) + " vertex samples");

    TransferSettings settings;
    settings.mode = s.transfer;
    settings.lmax = s.lmax;
    settings.rays = s.rays;
    settings.sequence = s.sequence;
    settings.seed = s.seed;
    settings.bounces = s.bounces;
    settings.tolerance = s.tolerance;
    const bool bar = !ctx.global.quiet && ::isatty(2);
    if (bar)
        settings.progress = [&ctx](double f) {
            std::fprintf(stderr, "\rshbake %s: tracing %3d%%", ctx.command.c_str(), int(f * 100));
            std::fflush(stderr);
        };
    const auto t1 = std::chrono::steady_clock::now();
    const TransferResult result = computeTransfer(tracer, samples, &shading, settings);
    const double traceSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    if (bar) std::fputs("\r\033[K", stderr);
    if (!result.reason.empty()) ctx.note("auto: " + result.reason);
    for (std::size_t b = 0; b < result.bounceEnergy.size(); ++b)
        ctx.note("bounce " + std::to_string(b + 1) + ": added energy " + fixed(100 * result.bounceEnergy[b], 4) +
                 "% of the direct light");

    const nlohmann::json conventions = transferConventions(result, settings);
    std::vector<InstanceAttributes> added;
    std::size_t vertices = 0;
    for (std::size_t p = 0; p < P; ++p) {
        if (!receiver[p]) continue;
        const ScenePrimitive& prim = scene.primitives[p];
        InstanceAttributes a;
        a.node = prim.node, a.mesh = prim.mesh, a.primitive = prim.primitive;
        a.attributes = transferAttributes(result, std::size_t(offset[p]), prim.positions.size());
        a.extras = {{"shbake", conventions}};
        vertices += prim.positions.size();
        added.push_back(std::move(a));
    }
    nlohmann::json assetExtras = conventions;
    assetExtras["source"] = std::filesystem::path(s.mesh).filename().string();
    assetExtras["receivers"] = s.receivers;
    assetExtras["blockers"] = s.blockers;
    assetExtras["degenerateTriangles"] = scene.degenerateTriangles;
    writeGltfWithAttributes(doc, added, {{"shbake", assetExtras}}, s.output);

    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::string summary = s.mesh + " -> " + s.output + ": " + transferModeName(result.mode) + " transfer, lmax " +
                          std::to_string(result.lmax) + " (" + std::to_string(result.channels * shCount(result.lmax)) +
                          " values per vertex), " + std::to_string(vertices) + " vertices in " +
                          std::to_string(added.size()) + " primitive instances";
    if (result.rays > 0)
        summary += ", " + std::to_string(result.rays) + " rays (" + fixed(result.rays / std::max(traceSeconds, 1e-9) / 1e6, 2) +
                   " Mrays/s)";
    if (result.mode == TransferMode::Interreflected) summary += ", " + std::to_string(result.bounceEnergy.size()) + " bounces";
    ctx.note(summary + ", " + formatSeconds(secs));
    return kExitOk;
}

}  // namespace

void registerPrt(CLI::App& app, Runner& run) {
    auto s = std::make_shared<PrtSettings>();
    CLI::App* cmd = app.add_subcommand("prt", "Per-vertex radiance transfer baked into a copy of a glTF (.gltf/.glb)");
    cmd->add_option("mesh", s->mesh, "Input glTF: .gltf (external or data-URI buffers) or .glb; Draco and quantized meshes");
    cmd->add_option("-o,--output", s->output, "Output glTF, .glb or .gltf (by its extension); required");
    cmd->add_option("--transfer", s->transfer,
                    "unshadowed (closed form, no rays), shadowed, interreflected (RGB) or auto (the cheapest mode that "
                    "changes the result by more than --tolerance). Default: shadowed")
        ->transform(CLI::CheckedTransformer(std::map<std::string, TransferMode>{{"unshadowed", TransferMode::Unshadowed},
                                                                                 {"shadowed", TransferMode::Shadowed},
                                                                                 {"interreflected", TransferMode::Interreflected},
                                                                                 {"auto", TransferMode::Auto}}));
    cmd->add_option("--lmax", s->lmax,
                    "Highest SH band; (L+1)^2 coefficients per channel. Default: " + std::to_string(kDefaultLmax) +
                        " (25 coefficients). Range: 0-" + std::to_string(kMaxTransferLmax))
        ->check(CLI::Range(0, kMaxTransferLmax));
    cmd->add_option("--rays", s->rays, "Rays per vertex. Default: " + std::to_string(kDefaultRays))
        ->check(CLI::Range(1, 1 << 24));
    cmd->add_option("--bounces", s->bounces,
                    "Most interreflection bounces (fewer when a bounce adds less than --tolerance). Default: " +
                        std::to_string(kDefaultBounces))
        ->check(CLI::Range(0, 100000));
    cmd->add_option("--tolerance", s->tolerance,
                    "Stop bouncing when a bounce adds less than this fraction of the direct light; auto's threshold. "
                    "Default: 0.001")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--seed", s->seed, "Seed of every vertex's ray directions. Default: 0");
    cmd->add_option("--sequence", s->sequence,
                    "Ray directions: sobol (Owen-scrambled Sobol, quasi-Monte Carlo) or random (independent). "
                    "Default: sobol")
        ->transform(CLI::CheckedTransformer(std::map<std::string, Sequence>{{"sobol", Sequence::Sobol},
                                                                             {"random", Sequence::Random}}));
    cmd->add_option("--receivers", s->receivers,
                    "Nodes that receive transfer: shell glob(s) on node names, repeatable. Default: *")
        ->take_all()
        ->expected(1, 1 << 20);
    cmd->add_option("--blockers", s->blockers,
                    "Nodes whose triangles occlude (and reflect) light: globs on node names. Default: *")
        ->take_all()
        ->expected(1, 1 << 20);
    cmd->add_flag("--allow-external-uris", s->allowExternalUris, "Let the glTF reference files outside its folder");
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runPrt(*s, ctx); }; });
}

}  // namespace shbake::cli
