// The medium's ray marcher (issue 17): frames per second of `shbake evaluate
// --medium` for a 32³ medium at 512x512 while the light turns, the paper's
// "diffuse volume: 32×32×32 grid, 40 fps" (Sloan, Kautz & Snyder 2002).
// The density (a smooth cloud: a sum of Gaussian blobs) is generated here,
// baked once with `shbake volume --phase iso` and `--phase hg=0.5` and kept in
// DATA_DIR. Two ways (medium.h): the visibility pipeline marches once per
// view and shades each pixel per frame (the light turns, the camera stays);
// the forward pipeline sums per grid point and marches every frame. Each
// case runs REPEATS times (the machine is shared); printed:
// each run's median fps and the median over the runs, and the median stage
// times of the last run (lighting: the light's turn; resolve: the march or
// the per-pixel sums, with the per-point sums before a per-frame march;
// raster and finish: the renderer's background under the medium).
// Usage: bench_medium DATA_DIR [FRAMES [REPEATS]]  (BENCH_THREADS, default 2)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;

int sh(const std::string& cmd) { return std::system(cmd.c_str()); }

void writeCloud(const std::string& path, int n) {
    const double blobs[4][4] = {{0, 0, 0, 0.5}, {0.35, 0.2, -0.1, 0.3}, {-0.3, -0.15, 0.2, 0.35}, {0.1, 0.35, 0.3, 0.25}};
    std::vector<float> d;
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const double x = -1 + 2 * (i + 0.5) / n, y = -1 + 2 * (j + 0.5) / n, z = -1 + 2 * (k + 0.5) / n;
                double v = 0;
                for (const auto& b : blobs)
                    v += std::exp(-((x - b[0]) * (x - b[0]) + (y - b[1]) * (y - b[1]) + (z - b[2]) * (z - b[2])) / (b[3] * b[3]));
                d.push_back(float(v));
            }
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(d.data()), std::streamsize(d.size() * 4));
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: bench_medium DATA_DIR [FRAMES [REPEATS]]\n");
        return 2;
    }
    const std::string dir = argv[1];
    const int frames = argc > 2 ? std::atoi(argv[2]) : 60, repeats = argc > 3 ? std::atoi(argv[3]) : 5;
    const char* threadsEnv = std::getenv("BENCH_THREADS");
    const std::string threads = threadsEnv ? threadsEnv : "2";
    const std::string bin = SHBAKE_BIN, samples = SHBAKE_SAMPLES;
    fs::create_directories(dir);
    const std::string raw = dir + "/cloud32.raw";
    if (!fs::exists(raw)) writeCloud(raw, 32);
    for (const char* phase : {"iso", "hg=0.5"}) {
        const std::string grid = dir + "/cloud32-" + (phase[0] == 'i' ? "iso" : "hg") + ".json";
        if (!fs::exists(grid) &&
            sh(bin + " -q volume --density " + raw + " --density-grid 32x32x32 --bounds -1,-1,-1,1,1,1 --sigma 4 --phase " +
               phase + " --grid 32x32x32 --rays 128 -o " + grid) != 0)
            return 1;
    }
    std::printf("shbake evaluate --medium, 32x32x32 grid, 512x512, --threads %s, light turntable of %d frames, %d runs each;\n"
                "Sloan et al. 2002: 40 fps\n\n",
                threads.c_str(), frames, repeats);
    std::printf("%-6s %-10s %-7s %-11s %-40s %8s   %s\n", "phase", "pipeline", "samples", "background", "fps per run (median frame)", "median",
                "last run's median stage ms: lighting / raster / resolve / finish");
    struct Run {
        const char* phase;
        const char* pipeline;  // visibility: the march once per view; forward: per frame
        int samples;
        const char* background;
    };
    for (const Run& r : {Run{"iso", "visibility", 1, "0.2,0.3,0.5"}, Run{"iso", "visibility", 1, "probe"},
                         Run{"iso", "visibility", 4, "probe"}, Run{"iso", "forward", 1, "0.2,0.3,0.5"},
                         Run{"hg", "visibility", 1, "0.2,0.3,0.5"}, Run{"hg", "forward", 1, "0.2,0.3,0.5"}}) {
        std::vector<double> fps;
        std::string perRun;
        nlohmann::json last;
        for (int k = 0; k < repeats; ++k) {
            const std::string stats = dir + "/medium-stats.json";
            fs::remove(stats);
            std::ostringstream cmd;
            cmd << bin << " -q --threads " << threads << " evaluate --medium " << dir << "/cloud32-" << r.phase << ".json --light "
                << samples << "/sky.exr --size 512x512 --samples " << r.samples << " --background " << r.background
                << " --pipeline " << r.pipeline << " --frames " << frames << " --stats " << stats;
            if (sh(cmd.str()) != 0 || !fs::exists(stats)) {
                std::printf("%s: failed\n", cmd.str().c_str());
                return 1;
            }
            std::ifstream in(stats);
            last = nlohmann::json::parse(in);
            fps.push_back(last["fps_median"].get<double>());
            char buf[32];
            std::snprintf(buf, sizeof buf, "%s%.1f", perRun.empty() ? "" : " ", fps.back());
            perRun += buf;
        }
        const nlohmann::json& st = last["stage_ms_median"];
        std::printf("%-6s %-10s %-7d %-11s %-40s %8.1f   %.2f / %.2f / %.2f / %.2f\n", r.phase, r.pipeline, r.samples, r.background,
                    perRun.c_str(), median(fps), st["lighting"].get<double>(), st["raster"].get<double>(),
                    st["resolve"].get<double>(), st["readback_or_finish"].get<double>());
    }
    return 0;
}
