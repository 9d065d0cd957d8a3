// Exact irradiance benchmarks (issue 14, item 1). Prints medians of repeated runs:
//  1. in the library, a 1024x512 probe against the 64x32 map's 2048 normals:
//     gatherTexels, exactIrradiance (lat-long runs) and bruteForceIrradiance,
//     with the largest difference of the two sums;
//  2. the same for a 4096x2048 probe and a 512x256 map (131072 normals); the
//     brute force on 512 of the normals only, its whole time extrapolated;
//  3. `shbake irradiance --method exact` end to end for both cases, and
//     `shbake --version` (process start-up), interleaved with a baseline
//     binary when one is given.
// Usage: bench_irradiance DATA_DIR [BASELINE_SHBAKE]. The probes are
// studio.exr resampled to 1024x512 and 4096x2048, written to DATA_DIR once.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <sys/wait.h>
#include <unistd.h>

#include "shbake/irradiance.h"

using namespace shbake;
using Clock = std::chrono::steady_clock;

namespace {

void resample(const std::string& from, const std::string& to, int w, int h) {
    if (std::filesystem::exists(to)) return;
    const OIIO::ImageBuf src(from);
    const OIIO::ImageBuf dst = OIIO::ImageBufAlgo::resize(src, "", 0, OIIO::ROI(0, w, 0, h, 0, 1, 0, 3));
    if (!dst.write(to, OIIO::TypeFloat)) {
        std::fprintf(stderr, "cannot write %s\n", to.c_str());
        std::exit(1);
    }
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

template <class F>
double timeIt(F&& f) {
    const auto t0 = Clock::now();
    f();
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Wall seconds of a program run to completion, its output discarded.
double runProgram(const std::string& program, const std::vector<std::string>& args) {
    std::fflush(stdout);
    const auto t0 = Clock::now();
    const pid_t pid = fork();
    if (pid == 0) {
        std::vector<char*> argv{const_cast<char*>(program.c_str())};
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        freopen("/dev/null", "w", stdout);
        freopen("/dev/null", "w", stderr);
        execv(program.c_str(), argv.data());
        _exit(127);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) std::fprintf(stderr, "%s failed\n", program.c_str());
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Largest |a − b| over normals and colours relative to the mean of b.
double difference(const std::vector<RGB>& a, const std::vector<RGB>& b) {
    double mean = 0, worst = 0;
    for (std::size_t i = 0; i < b.size(); ++i)
        for (int c = 0; c < 3; ++c) mean += b[i][c], worst = std::max(worst, std::abs(a[i][c] - b[i][c]));
    return worst / (mean / (3.0 * b.size()));
}

void inLibrary(const std::string& probePath, int mapW, int mapH, std::size_t bruteNormals, int reps) {
    const std::vector<Vec3> normals = layoutDirections(Layout::LatLong, mapW, mapH);
    ProbeTexels texels;
    std::vector<double> gather, runs;
    for (int i = 0; i < reps; ++i)
        gather.push_back(timeIt([&] {
            ProbeReader probe(probePath, {});
            texels = gatherTexels(probe);
        }));
    std::vector<RGB> fast;
    for (int i = 0; i < reps; ++i) runs.push_back(timeIt([&] { fast = exactIrradiance(texels, normals); }));
    // The brute force on every step-th normal (all of them when it is 1).
    const std::size_t step = std::max<std::size_t>(1, normals.size() / bruteNormals);
    std::vector<Vec3> some;
    std::vector<RGB> fastSome;
    for (std::size_t i = 0; i < normals.size(); i += step) some.push_back(normals[i]), fastSome.push_back(fast[i]);
    std::vector<RGB> brute;
    std::vector<double> bruteTimes;
    for (int i = 0; i < (step == 1 ? reps : 1); ++i)
        bruteTimes.push_back(timeIt([&] { brute = bruteForceIrradiance(texels, some); }));
    const double bruteAll = median(bruteTimes) * double(normals.size()) / double(some.size());
    std::printf("%s (%zu texels) -> %dx%d normals, median of %d:\n", probePath.c_str(), texels.size(), mapW, mapH, reps);
    std::printf("  gatherTexels          %8.4f s\n", median(gather));
    std::printf("  exactIrradiance (runs) %8.4f s\n", median(runs));
    std::printf("  bruteForceIrradiance  %8.4f s%s  (runs %.0fx faster)\n", bruteAll,
                step == 1 ? "" : (" (extrapolated from " + std::to_string(some.size()) + " normals)").c_str(),
                bruteAll / median(runs));
    std::printf("  max |runs - brute| = %.3g of the mean irradiance\n", difference(fastSome, brute));
}

}  // namespace

int main(int argc, char** argv) {
    const std::string dir = argc > 1 ? argv[1] : "bench-data";
    const std::string baseline = argc > 2 ? argv[2] : "";
    std::filesystem::create_directories(dir);
    const std::string small = dir + "/studio-1024x512.exr", large = dir + "/studio-4096x2048.exr";
    resample(std::string(SHBAKE_SAMPLES) + "/studio.exr", small, 1024, 512);
    resample(std::string(SHBAKE_SAMPLES) + "/studio.exr", large, 4096, 2048);

    inLibrary(small, 64, 32, 2048, 5);
    inLibrary(large, 512, 256, 512, 3);

    // Whole processes, interleaved with the baseline's.
    const int reps = 3;
    const std::string out = dir + "/irradiance-out.exr";
    const std::vector<std::string> smallArgs{"irradiance", small, "--method", "exact", "--size", "64x32", "-o", out},
        largeArgs{"irradiance", large, "--method", "exact", "--size", "512x256", "-o", out}, version{"--version"};
    std::vector<std::string> programs{SHBAKE_BIN};
    if (!baseline.empty()) programs.push_back(baseline);
    std::vector<std::vector<double>> start(programs.size()), smallRun(programs.size()), largeRun(1);
    for (int i = 0; i < reps; ++i)
        for (std::size_t p = 0; p < programs.size(); ++p) {
            start[p].push_back(runProgram(programs[p], version));
            smallRun[p].push_back(runProgram(programs[p], smallArgs));
        }
    for (int i = 0; i < reps; ++i) largeRun[0].push_back(runProgram(programs[0], largeArgs));
    std::printf("whole process, median of %d (interleaved):\n", reps);
    for (std::size_t p = 0; p < programs.size(); ++p)
        std::printf("  %s: --version %.3f s; irradiance --method exact --size 64x32 from 1024x512: %.3f s\n",
                    programs[p].c_str(), median(start[p]), median(smallRun[p]));
    std::printf("  %s: irradiance --method exact --size 512x256 from 4096x2048: %.3f s\n", programs[0].c_str(),
                median(largeRun[0]));
    return 0;
}
