// shbake report PROBE [MESH]: speed against error. For a probe, every lmax
// 0..--lmax-max × every window: projection time and the SH irradiance error
// against the exact irradiance; for a mesh, every transfer mode × ray count:
// bake time and the lit result's error against a reference (report.h). An
// aligned table on stdout, or CSV / JSON / SVG files; with --tolerance, the
// cheapest setting that meets it.
#include <chrono>
#include <cstdio>
#include <sstream>

#include "cli.h"
#include "shbake/error.h"
#include "shbake/gltf.h"
#include "shbake/output.h"
#include "shbake/projection.h"
#include "shbake/report.h"
#include "shbake/sh.h"
#include "shbake/window.h"

namespace shbake::cli {

namespace {

// Field names mirror the flags; defaults are report.h's constants.
struct ReportSettings {
    std::string probe;
    std::string mesh;
    int lmaxMax = kDefaultReportLmaxMax;
    std::string windows = kDefaultReportWindows;
    int repeats = kDefaultReportRepeats;
    int normals = kDefaultReferenceNormals;
    int downsample = 0;  // 0 = automatic
    std::string tolerance;  // "" = none; "0.01" or "1%"
    std::string metric = "mean";
    std::string csv, json, svg;
    ProbeOptions probeOptions;
    // The mesh half (defaults: MeshReportOptions's).
    std::string transfer = defaultModes();
    std::string rays = defaultRays();
    int referenceRays = MeshReportOptions{}.referenceRays;
    int transferLmax = MeshReportOptions{}.lmax;
    std::uint64_t seed = MeshReportOptions{}.seed;
    GltfOptions gltfOptions;

    static std::string defaultModes() {
        std::string s;
        for (TransferMode m : MeshReportOptions{}.modes) s += (s.empty() ? "" : ",") + std::string(transferModeName(m));
        return s;
    }
    static std::string defaultRays() {
        std::string s;
        for (int r : MeshReportOptions{}.rays) s += (s.empty() ? "" : ",") + std::to_string(r);
        return s;
    }
};

std::vector<std::string> splitList(const std::string& list) {
    std::vector<std::string> out;
    std::stringstream in(list);
    for (std::string item; std::getline(in, item, ',');)
        if (!item.empty()) out.push_back(item);
    return out;
}

MeshReportOptions meshOptions(const ReportSettings& s) {
    MeshReportOptions o;
    o.modes.clear();
    for (const std::string& m : splitList(s.transfer)) {
        if (m == "unshadowed") o.modes.push_back(TransferMode::Unshadowed);
        else if (m == "shadowed") o.modes.push_back(TransferMode::Shadowed);
        else if (m == "interreflected") o.modes.push_back(TransferMode::Interreflected);
        else throw UsageError("--transfer: unknown mode '" + m + "' (unshadowed, shadowed, interreflected)");
    }
    if (o.modes.empty()) throw UsageError("--transfer needs at least one mode");
    o.rays.clear();
    for (const std::string& r : splitList(s.rays)) {
        char* end = nullptr;
        const long n = std::strtol(r.c_str(), &end, 10);
        if (*end != '\0' || n < 1 || n > (1 << 20)) throw UsageError("--rays: '" + r + "' is not a ray count from 1 to 1048576");
        o.rays.push_back(int(n));
    }
    if (o.rays.empty()) throw UsageError("--rays needs at least one ray count");
    o.referenceRays = s.referenceRays;
    o.lmax = s.transferLmax;
    o.seed = s.seed;
    return o;
}

double elapsed(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int runReport(const ReportSettings& s, const Context& ctx) {
    const std::string name = probeName(s.probe, s.probeOptions);
    std::vector<std::string> inputs = probeFiles(s.probe, s.probeOptions);
    if (!s.mesh.empty()) inputs.push_back(s.mesh);
    int toStdout = 0;
    for (const std::string* out : {&s.csv, &s.json, &s.svg})
        if (!out->empty()) {
            refuseOverwritingInputs(*out, inputs);
            toStdout += *out == "-";
        }
    if (toStdout > 1) throw UsageError("only one of --csv, --json and --svg can write to stdout (-)");

    ProbeReportOptions options;
    options.lmaxMax = s.lmaxMax;
    options.windows = splitList(s.windows);
    if (options.windows.empty()) throw UsageError("--windows needs at least one window");
    for (const std::string& w : options.windows) try {
            parseWindow(w);
        } catch (const Error& e) {
            throw UsageError("--windows: " + e.cause());
        }
    options.repeats = s.repeats;
    options.reference.normals = s.normals;
    options.reference.downsample = s.downsample;
    std::optional<ReportTolerance> tolerance;
    const ErrorMetric metric = errorMetricFromName(s.metric);
    if (!s.tolerance.empty()) try {
            tolerance = ReportTolerance{parseFraction(s.tolerance), metric};
        } catch (const Error& e) {
            throw UsageError("--tolerance: " + e.cause());
        }
    const std::optional<MeshReportOptions> meshOpts = s.mesh.empty() ? std::nullopt : std::optional(meshOptions(s));

    // The mesh is read first, so that a bad mesh fails before the probe's work.
    std::optional<Scene> scene;
    if (meshOpts) {
        const GltfDocument doc(s.mesh, s.gltfOptions);
        scene = loadScene(doc, {.loadTextures = true});
        for (const std::string& w : scene->warnings) ctx.warn(w);
        if (scene->primitives.empty()) throw Error(s.mesh, "no triangle primitive in the default scene to bake transfer at");
        if (scene->degenerateTriangles > 0)
            ctx.warn(s.mesh + ": skipped " + std::to_string(scene->degenerateTriangles) + " degenerate triangles");
        if (scene->zeroNormals > 0)
            ctx.warn(s.mesh + ": replaced " + std::to_string(scene->zeroNormals) + " zero or non-finite normals by computed ones");
    }

    // The probe half.
    const auto t0 = std::chrono::steady_clock::now();
    const ProbeErrorTable table = measureProbe(probeOpener(name, s.probeOptions), options);
    const double secs = elapsed(t0);
    const IrradianceReference& ref = table.reference;
    if (ref.stats.negativePixels > 0)
        ctx.warn(name + ": " + std::to_string(ref.stats.negativePixels) + " pixels have negative values (kept as they are)");
    if (ref.stats.nonfiniteReplaced > 0)
        ctx.warn(name + ": replaced " + std::to_string(ref.stats.nonfiniteReplaced) + " non-finite values by 0");
    if (s.downsample == 0 && ref.downsample > 1)
        ctx.note(name + ": the exact reference merges " + std::to_string(ref.downsample) + "x" + std::to_string(ref.downsample) +
                 " texels (automatic --downsample, at most " + std::to_string(kDefaultReferenceTexels) + " texels)");
    ctx.note(name + ": " + std::to_string(table.rows.size()) + " settings (lmax 0-" + std::to_string(s.lmaxMax) + " x " +
             std::to_string(options.windows.size()) + " windows), " + formatSeconds(secs));

    // The mesh half: bakes lit by the probe's coefficients at the transfer lmax.
    std::optional<MeshErrorTable> mesh;
    if (meshOpts) {
        const auto t1 = std::chrono::steady_clock::now();
        const std::unique_ptr<ProbeReader> probe = probeOpener(name, s.probeOptions)();
        const SHCoefficients lighting = projectProbe(*probe, {meshOpts->lmax, {}});
        mesh = measureMesh(*scene, lighting, *meshOpts);
        ctx.note(s.mesh + ": " + std::to_string(mesh->rows.size()) + " bakes (" + s.transfer + "; rays " + s.rays +
                 "; references of 2 x " + std::to_string(s.referenceRays) + " rays), " + formatSeconds(elapsed(t1)));
    }
    const MeshErrorTable* meshTable = mesh ? &*mesh : nullptr;

    if (toStdout == 0) writeOutput("-", reportText(&table, meshTable, tolerance));
    if (!s.csv.empty()) writeOutput(s.csv, reportCsv(&table, meshTable));
    if (!s.json.empty()) writeOutput(s.json, dumpJson(reportJson(&table, meshTable, tolerance)));
    if (!s.svg.empty())
        writeOutput(s.svg, svgPlots(reportPlots(&table, meshTable, metric, tolerance ? std::optional(tolerance->value) : std::nullopt)));
    for (const auto& [flag, path] : {std::pair{"--csv", &s.csv}, {"--json", &s.json}, {"--svg", &s.svg}})
        if (!path->empty() && *path != "-") ctx.detail(std::string(flag) + ": wrote " + *path);

    if (tolerance) {
        const bool probeMet = cheapestMeeting(table, tolerance->value, tolerance->metric) != nullptr;
        const bool meshMet = !mesh || cheapestMeshMeeting(*mesh, tolerance->value, tolerance->metric) != nullptr;
        if (!probeMet || !meshMet) {
            const char* which = !probeMet && !meshMet ? " of the probe or the mesh" : !probeMet ? " of the probe" : " of the mesh";
            ctx.note(std::string("no setting") + which + " meets --tolerance " + s.tolerance + " (" + s.metric + "): FAILURE");
            return kExitQualityGate;
        }
    }
    return kExitOk;
}

}  // namespace

void registerReport(CLI::App& app, Runner& run) {
    auto s = std::make_shared<ReportSettings>();
    CLI::App* cmd = app.add_subcommand(
        "report", "Speed against error: SH irradiance per lmax and window, transfer per mode and ray count (table, CSV, JSON, SVG)");
    cmd->add_option("probe", s->probe, "Light probe (any layout, see --layout)");
    cmd->add_option("mesh", s->mesh, "glTF mesh (.gltf or .glb): also measure transfer bakes lit by the probe");
    cmd->add_option("--lmax-max", s->lmaxMax, "Measure lmax 0 to L. Default: " + std::to_string(kDefaultReportLmaxMax))
        ->check(CLI::Range(0, kMaxLmax));
    cmd->add_option("--windows", s->windows,
                    std::string("Comma-separated windows to measure: none, hann, lanczos, sloan, sloan=LAMBDA, auto. Default: ") +
                        kDefaultReportWindows);
    cmd->add_option("--repeats", s->repeats,
                    "Time each projection this many times and keep the median. Default: " + std::to_string(kDefaultReportRepeats))
        ->check(CLI::Range(1, 1000));
    cmd->add_option("--normals", s->normals,
                    "Normals of the Fibonacci sphere the errors are measured on. Default: " +
                        std::to_string(kDefaultReferenceNormals))
        ->check(CLI::Range(1, 1 << 20));
    cmd->add_option("--downsample", s->downsample,
                    "Merge NxN probe texels for the exact reference; 0 = the smallest N keeping at most " +
                        std::to_string(kDefaultReferenceTexels) + " texels. Default: 0")
        ->check(CLI::Range(0, 4096));
    cmd->add_option("--tolerance", s->tolerance,
                    "Print the cheapest setting whose error is at most X (0.01 or 1%); exit 3 if none is. Default: none");
    cmd->add_option("--metric", s->metric, std::string("Error compared with --tolerance and plotted: ") + kErrorMetricList +
                                               " (of luminance). Default: mean")
        ->check(CLI::IsMember({"mean", "rms", "max"}));
    cmd->add_option("--csv", s->csv, "Also write the table as CSV to FILE (- for stdout, instead of the table)");
    cmd->add_option("--json", s->json, "Also write the table as JSON (shbake-report/1) to FILE (- for stdout, instead of the table)");
    cmd->add_option("--svg", s->svg, "Also write a log-log plot of error against time, one series per window, to FILE");
    cmd->add_option("--transfer", s->transfer,
                    "With a mesh: comma-separated transfer modes to measure: unshadowed, shadowed, interreflected. Default: " +
                        s->transfer);
    cmd->add_option("--rays", s->rays, "With a mesh: comma-separated ray counts per vertex to measure. Default: " + s->rays);
    cmd->add_option("--reference-rays", s->referenceRays,
                    "With a mesh: rays of each of the two reference bakes of shadowed and interreflected transfer. Default: " +
                        std::to_string(s->referenceRays))
        ->check(CLI::Range(1, 1 << 20));
    cmd->add_option("--transfer-lmax", s->transferLmax,
                    "With a mesh: lmax of the transfer and of the lighting. Default: " + std::to_string(s->transferLmax))
        ->check(CLI::Range(0, kMaxTransferLmax));
    cmd->add_option("--seed", s->seed,
                    "With a mesh: seed of the measured bakes (replicates and references use others). Default: " +
                        std::to_string(s->seed));
    addGltfOptions(*cmd, s->gltfOptions, "the glTF (with a mesh)");
    addProbeOptions(*cmd, s->probeOptions);
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runReport(*s, ctx); }; });
}

}  // namespace shbake::cli
