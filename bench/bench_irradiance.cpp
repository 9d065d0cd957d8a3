// Exact irradiance benchmarks (issue 14, item 1). Prints medians of repeated runs:
//  1. in the library, a 1024x512 probe against the 64x32 map's 2048 normals:
//     the probe's read alone, gatherTexels, exactIrradiance (lat-long runs), exactIrradiance(probe)
//     (read band by band into the runs, as the CLI does) and
//     bruteForceIrradiance, with the largest difference of the two sums;
//  2. the same for a 4096x2048 probe and a 512x256 map (131072 normals); the
//     brute force on 512 of the normals only, its whole time extrapolated;
//  3. `shbake irradiance --method exact` end to end for both cases, and
//     `shbake --version` (process start-up), interleaved with a baseline
//     binary when one is given, and the ratios of their CPU times.
// Usage: bench_irradiance DATA_DIR [BASELINE_SHBAKE]. The probes are
// studio.exr resampled to 1024x512 and 4096x2048, written to DATA_DIR once.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "shbake/lighting/irradiance.h"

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

// Wall seconds of f(); the process's CPU seconds (all threads) go to *cpu.
// On a shared machine the wall time includes waiting for a core.
template <class F>
double timeIt(F&& f, double* cpu = nullptr) {
    const auto t0 = Clock::now();
    const std::clock_t c0 = std::clock();
    f();
    if (cpu) *cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Run {
    double wall = 0, cpu = 0;  // seconds; cpu = user + system of the child
};

// A program run to completion, its output discarded.
Run runProgram(const std::string& program, const std::vector<std::string>& args) {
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
    rusage usage{};
    wait4(pid, &status, 0, &usage);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) std::fprintf(stderr, "%s failed\n", program.c_str());
    auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
    return {std::chrono::duration<double>(Clock::now() - t0).count(), seconds(usage.ru_utime) + seconds(usage.ru_stime)};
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
    // The probe's pixels alone (decoding and ProbeReader's checks), a
    // decoder's block of rows at a time: the part of the CLI's run before the runs.
    std::vector<double> read, readCpu(reps);
    for (int i = 0; i < reps; ++i)
        read.push_back(timeIt(
            [&] {
                ProbeReader probe(probePath, {});
                std::vector<float> rgb;
                for (int y = 0; y < probe.header().height; y += probe.rowsPerBlock())
                    probe.readRows(y, std::min(probe.rowsPerBlock(), probe.header().height - y), rgb);
            },
            &readCpu[i]));
    ProbeTexels texels;
    std::vector<double> gather, runs, gatherCpu(reps), runsCpu(reps);
    for (int i = 0; i < reps; ++i)
        gather.push_back(timeIt(
            [&] {
                ProbeReader probe(probePath, {});
                texels = gatherTexels(probe);
            },
            &gatherCpu[i]));
    std::vector<RGB> fast, streamed;
    for (int i = 0; i < reps; ++i) runs.push_back(timeIt([&] { fast = exactIrradiance(texels, normals); }, &runsCpu[i]));
    // What the CLI calls: the probe read band by band into the runs.
    std::vector<double> bands, bandsCpu(reps);
    for (int i = 0; i < reps; ++i)
        bands.push_back(timeIt(
            [&] {
                ProbeReader probe(probePath, {});
                streamed = exactIrradiance(probe, 1, normals);
            },
            &bandsCpu[i]));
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
    std::printf("  probe read (decode + checks)         %8.4f s wall, %8.4f s CPU\n", median(read), median(readCpu));
    std::printf("  gatherTexels (read + texel vectors) %8.4f s wall, %8.4f s CPU\n", median(gather), median(gatherCpu));
    std::printf("  exactIrradiance (runs)               %8.4f s wall, %8.4f s CPU\n", median(runs), median(runsCpu));
    std::printf("  exactIrradiance(probe) band by band  %8.4f s wall, %8.4f s CPU (read + runs; %s the texels' result)\n",
                median(bands), median(bandsCpu), streamed == fast ? "bit for bit" : "NOT");
    std::printf("  bruteForceIrradiance                 %8.4f s wall%s  (runs %.0fx faster)\n", bruteAll,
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
    const int reps = 5, largeReps = 3;
    const std::string out = dir + "/irradiance-out.exr";
    const std::vector<std::string> smallArgs{"irradiance", small, "--method", "exact", "--size", "64x32", "-o", out},
        largeArgs{"irradiance", large, "--method", "exact", "--size", "512x256", "-o", out}, version{"--version"};
    std::vector<std::string> programs{SHBAKE_BIN};
    if (!baseline.empty()) programs.push_back(baseline);
    std::vector<std::vector<Run>> start(programs.size()), smallRun(programs.size()), largeRun(programs.size());
    for (int i = 0; i < reps; ++i)
        for (std::size_t p = 0; p < programs.size(); ++p) {
            start[p].push_back(runProgram(programs[p], version));
            smallRun[p].push_back(runProgram(programs[p], smallArgs));
        }
    for (int i = 0; i < largeReps; ++i)
        for (std::size_t p = 0; p < programs.size(); ++p) largeRun[p].push_back(runProgram(programs[p], largeArgs));
    auto medians = [](const std::vector<Run>& runs) {
        std::vector<double> wall, cpu;
        for (const Run& r : runs) wall.push_back(r.wall), cpu.push_back(r.cpu);
        char text[64];
        std::snprintf(text, sizeof text, "%.3f s wall (%.3f s CPU)", median(wall), median(cpu));
        return std::string(text);
    };
    std::printf("whole process, medians of %d (small) and %d (large), interleaved; goals 0.05 s and 5 s:\n", reps, largeReps);
    for (std::size_t p = 0; p < programs.size(); ++p)
        std::printf("  %s:\n    --version %s\n    irradiance --method exact --size 64x32 from 1024x512: %s\n"
                    "    irradiance --method exact --size 512x256 from 4096x2048: %s\n",
                    programs[p].c_str(), medians(start[p]).c_str(), medians(smallRun[p]).c_str(), medians(largeRun[p]).c_str());
    if (programs.size() > 1) {
        auto cpuMedian = [](const std::vector<Run>& runs) {
            std::vector<double> cpu;
            for (const Run& r : runs) cpu.push_back(r.cpu);
            return median(cpu);
        };
        std::printf("  CPU time, this build / the baseline: small %.2fx, large %.2fx\n",
                    cpuMedian(smallRun[0]) / cpuMedian(smallRun[1]), cpuMedian(largeRun[0]) / cpuMedian(largeRun[1]));
    }
    return 0;
}
