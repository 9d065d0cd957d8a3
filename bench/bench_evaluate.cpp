// Rendering benchmark (issue 5): frames per second of `shbake evaluate` on a
// ~50K-vertex mesh with lmax 4 shadowed transfer, 512x512, on llvmpipe with
// --threads 2 (or BENCH_THREADS), PRT and matrix shading, for
//  - a light turntable (dynamic lighting: only L changes) in each pipeline:
//    visibility (CPU resolve, the default for it), visibility-gl (OpenGL
//    resolve pass) and forward (a full redraw per frame);
//  - a camera turntable (every frame a new view: forward);
// with 1 and 4 samples per pixel, a transparent and a probe background.
// Sloan et al. 2002 report 125 fps for 50K vertices (lmax 4, GeForce 4).
// The mesh is generated here (a sphere with ridges, which shadow each other),
// baked once with `shbake prt` and kept in DATA_DIR.
// After the table, each run's peak memory (evaluate's ru_maxrss).
// Usage: bench_evaluate DATA_DIR [FRAMES]  (BENCH_SHADING=prt|matrix|glossy: one kind of run)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include "bench_common.h"
#include "fixtures.h"

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

using shbake::fixtures::base64;

// A (n+1)² vertex grid wrapped on a sphere with radial ridges; no NORMAL (shbake
// computes angle-weighted normals), so only positions and indices; with
// `material`, the primitive's glTF material.
void writeMesh(const std::string& path, int n, const json& material = nullptr) {
    std::vector<float> pos;
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
            const double theta = std::numbers::pi * i / n, phi = 2 * std::numbers::pi * j / n;
            const double r = 1 + 0.12 * std::sin(7 * theta) * std::cos(6 * phi) + 0.05 * std::sin(23 * phi);
            pos.insert(pos.end(), {float(r * std::sin(theta) * std::cos(phi)), float(r * std::cos(theta)),
                                   float(r * std::sin(theta) * std::sin(phi))});
        }
    std::vector<std::uint32_t> idx;
    auto at = [n](int i, int j) { return std::uint32_t(i * (n + 1) + j); };
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            if (i > 0) idx.insert(idx.end(), {at(i, j), at(i, j + 1), at(i + 1, j)});
            if (i < n - 1) idx.insert(idx.end(), {at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)});
        }
    std::string bin(reinterpret_cast<const char*>(pos.data()), pos.size() * 4);
    const std::size_t idxOffset = bin.size();
    bin.append(reinterpret_cast<const char*>(idx.data()), idx.size() * 4);
    float lo[3] = {1e9f, 1e9f, 1e9f}, hi[3] = {-1e9f, -1e9f, -1e9f};
    for (std::size_t v = 0; v < pos.size() / 3; ++v)
        for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], pos[3 * v + c]), hi[c] = std::max(hi[c], pos[3 * v + c]);
    json j = {
        {"asset", {{"version", "2.0"}}},
        {"buffers", {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}}},
        {"bufferViews",
         {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", idxOffset}, {"target", 34962}},
          {{"buffer", 0}, {"byteOffset", idxOffset}, {"byteLength", idx.size() * 4}, {"target", 34963}}}},
        {"accessors",
         {{{"bufferView", 0}, {"componentType", 5126}, {"count", pos.size() / 3}, {"type", "VEC3"},
           {"min", {lo[0], lo[1], lo[2]}}, {"max", {hi[0], hi[1], hi[2]}}},
          {{"bufferView", 1}, {"componentType", 5125}, {"count", idx.size()}, {"type", "SCALAR"}}}},
        {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}}}}}},
        {"nodes", {{{"mesh", 0}, {"name", "ridged-sphere"}}}},
        {"scenes", {{{"nodes", {0}}}}},
        {"scene", 0},
    };
    if (!material.is_null()) {
        j["materials"] = {material};
        j["meshes"][0]["primitives"][0]["material"] = 0;
    }
    std::ofstream(path) << j.dump();
}

int sh(const std::string& cmd) {
    std::fflush(stdout);
    return std::system(cmd.c_str());
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: bench_evaluate DATA_DIR [FRAMES]\n");
        return 2;
    }
    const std::string dir = argv[1];
    const int frames = argc > 2 ? std::atoi(argv[2]) : 120;
    const char* threadsEnv = std::getenv("BENCH_THREADS");
    const std::string threads = threadsEnv ? threadsEnv : "2";
    fs::create_directories(dir);
    const std::string bin = SHBAKE_BIN, samples = SHBAKE_SAMPLES;
    const std::string mesh = dir + "/ridged-sphere.gltf", baked = dir + "/ridged-sphere-prt.glb";
    if (!fs::exists(baked)) {
        writeMesh(mesh, 224);  // 225² = 50625 vertices, 99904 triangles
        std::printf("baking %s (shadowed, lmax 4, 64 rays per vertex)...\n", baked.c_str());
        if (sh(bin + " -q prt " + mesh + " --transfer shadowed --lmax 4 --rays 64 -o " + baked) != 0) return 1;
    }
    // Glossy (issue 15): the same mesh as a rough metal, lmax 4 shadowed matrices.
    const std::string glossyMesh = dir + "/ridged-sphere-metal.gltf", glossyBaked = dir + "/ridged-sphere-glossy.glb";
    if (!fs::exists(glossyBaked)) {
        writeMesh(glossyMesh, 224, {{"pbrMetallicRoughness", {{"metallicFactor", 1.0}, {"roughnessFactor", 0.5}}}});
        std::printf("baking %s (glossy shadowed, --brdf material, lmax 4, 64 rays per vertex)...\n", glossyBaked.c_str());
        if (sh(bin + " -q prt " + glossyMesh + " --brdf material --transfer shadowed --lmax 4 --rays 64 -o " + glossyBaked) != 0)
            return 1;
    }
    std::printf("shbake evaluate, %s, 512x512, --threads %s, %d frames; Sloan et al. 2002: 125 fps for 50K vertices\n\n",
                baked.c_str(), threads.c_str(), frames);
    // fps from the median frame; "fps p10" from the 10th-percentile frame,
    // which a loaded machine disturbs less.
    std::printf("%-7s %-7s %-13s %-7s %-11s %8s %8s %9s %9s   %s\n", "shading", "turn", "pipeline", "samples", "background",
                "fps", "fps p10", "frame ms", "first ms", "median stage ms: lighting / raster / resolve / finish");
    struct Run {
        const char *shading, *turn, *pipeline;
        int samples;
        const char* background;
    };
    const std::vector<Run> runs{
        {"prt", "light", "visibility", 1, "transparent"},    {"prt", "light", "visibility", 1, "probe"},
        {"prt", "light", "visibility", 4, "transparent"},    {"prt", "light", "visibility", 4, "probe"},
        {"prt", "light", "visibility-gl", 1, "transparent"}, {"prt", "light", "forward", 1, "transparent"},
        {"prt", "camera", "forward", 1, "transparent"},      {"prt", "camera", "forward", 4, "probe"},
        {"matrix", "light", "visibility", 1, "transparent"}, {"matrix", "light", "visibility", 4, "probe"},
        {"matrix", "light", "forward", 1, "transparent"},    {"matrix", "camera", "forward", 1, "transparent"},
        {"prt", "camera", "visibility", 1, "transparent"},   {"prt", "camera", "visibility", 4, "probe"},
        {"glossy", "light", "visibility", 1, "transparent"}, {"glossy", "light", "forward", 1, "transparent"},
        {"glossy", "camera", "forward", 1, "transparent"},   {"glossy", "camera", "visibility", 1, "transparent"},
    };
    const char* only = std::getenv("BENCH_SHADING");  // e.g. BENCH_SHADING=glossy: only those runs
    std::string peaks;  // peak memory of each run, printed after the table
    for (const Run& r : runs) {
        if (only && std::string(only) != r.shading) continue;
        const std::string stats = dir + "/stats.json";
        fs::remove(stats);
        std::ostringstream cmd;
        const bool glossy = std::string(r.shading) == "glossy";  // PRT shading of the glossy bake
        cmd << bin << " -q --threads " << threads << " evaluate " << (glossy ? glossyBaked : baked) << " --light " << samples << "/sky.exr --size 512x512"
            << " --shading " << (glossy ? "prt" : r.shading) << " --turn " << r.turn << " --pipeline " << r.pipeline << " --samples " << r.samples
            << " --background " << r.background << " --frames " << frames << " --stats " << stats;
        const bench::ChildRun run = bench::runChild(cmd.str());
        const double peakMB = run.peakMB;
        if (run.status != 0 || !fs::exists(stats)) {
            std::printf("%s: failed\n", cmd.str().c_str());
            continue;
        }
        std::ifstream in(stats);
        const json j = json::parse(in);
        const json& st = j["stage_ms_median"];
        std::vector<double> ms = j["frame_ms"].get<std::vector<double>>();
        ms.erase(ms.begin());  // the first frame pays for the view (or the visibility pass)
        std::sort(ms.begin(), ms.end());
        const double p10 = ms.empty() ? 0 : 1e3 / ms[ms.size() / 10];
        std::printf("%-7s %-7s %-13s %-7d %-11s %8.1f %8.1f %9.2f %9.1f   %.2f / %.2f / %.2f / %.2f\n", r.shading, r.turn, r.pipeline,
                    r.samples, r.background, j["fps_median"].get<double>(), p10, j["frame_ms_median"].get<double>(),
                    j["first_frame_ms"].get<double>(), st["lighting"].get<double>(), st["raster"].get<double>(),
                    st["resolve"].get<double>(), st["readback_or_finish"].get<double>());
        char peak[128];
        std::snprintf(peak, sizeof peak, "%s%s %s %s %d %s %.0f", peaks.empty() ? "" : ", ", r.shading, r.turn, r.pipeline,
                      r.samples, r.background, peakMB);
        peaks += peak;
    }
    std::printf("\npeak memory of evaluate (ru_maxrss), MB: %s\n", peaks.c_str());
    return 0;
}
