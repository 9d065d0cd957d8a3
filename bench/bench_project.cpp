// Projection benchmarks (issue: foundation). Prints medians of repeated runs:
//  1. projection throughput in Mpix/s at lmax 2, 8, 30 (cost should grow as 2L+1);
//  2. `shbake project` end to end on a 4096x2048 float EXR, as a ratio to
//     OpenImageIO's own full decode of the same file in the same run;
//  3. peak RSS of `shbake project` on a 16384x8192 float EXR.
// Usage: bench_project DATA_DIR   (test probes are generated there once).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "shbake/probe/probe.h"
#include "shbake/lighting/projection.h"

using namespace shbake;
using Clock = std::chrono::steady_clock;

namespace {

// A smooth sky with a small sun, written scanline by scanline (no full image in memory).
void writeProbe(const std::string& path, int w, int h) {
    if (std::filesystem::exists(path)) return;
    auto out = OIIO::ImageOutput::create(path);
    OIIO::ImageSpec spec(w, h, 3, OIIO::TypeFloat);
    spec.attribute("compression", "zip");
    out->open(path, spec);
    std::vector<float> row(std::size_t(w) * 3);
    for (int r = 0; r < h; ++r) {
        for (int c = 0; c < w; ++c) {
            const auto d = latlongDirection((c + 0.5) / w, (r + 0.5) / h);
            const double sun = std::pow(std::max(0.0, d[0] * 0.6 + d[1] * 0.8), 400.0) * 5e3;
            row[3 * c] = float(0.2 + 0.8 * std::max(d[1], 0.0) + sun);
            row[3 * c + 1] = float(0.3 + 0.5 * std::max(d[1], 0.0) + sun);
            row[3 * c + 2] = float(0.5 + 0.2 * std::max(-d[1], 0.0) + sun);
        }
        out->write_scanline(r, 0, OIIO::TypeFloat, row.data());
    }
    out->close();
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

// Runs a program; returns wall seconds and the child's peak RSS in KiB.
std::pair<double, long> runProgram(const char* program, const std::vector<std::string>& args) {
    std::fflush(stdout);
    const auto t0 = Clock::now();
    const pid_t pid = fork();
    if (pid == 0) {
        std::vector<char*> argv{const_cast<char*>(program)};
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        freopen("/dev/null", "w", stdout);
        execv(program, argv.data());
        _exit(127);
    }
    int status = 0;
    rusage usage{};
    wait4(pid, &status, 0, &usage);
    const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) std::fprintf(stderr, "%s failed\n", program);
    return {secs, usage.ru_maxrss};
}

std::pair<double, long> runShbake(const std::vector<std::string>& args) { return runProgram(SHBAKE_BIN, args); }

// OpenImageIO's own full decode of a file into memory, as float.
void decode(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    std::vector<float> px(std::size_t(in->spec().image_pixels()) * in->spec().nchannels);
    in->read_image(0, 0, 0, in->spec().nchannels, OIIO::TypeFloat, px.data());
}

}  // namespace

int main(int argc, char** argv) {
    if (argc == 3 && std::string(argv[1]) == "--decode") {  // the child process of the end-to-end comparison
        decode(argv[2]);
        return 0;
    }
    const std::string dir = argc > 1 ? argv[1] : "bench-data";
    std::filesystem::create_directories(dir);
    const std::string medium = dir + "/probe-4096x2048.exr", huge = dir + "/probe-16384x8192.exr";
    writeProbe(medium, 4096, 2048);
    const int reps = 7;

    std::printf("projection throughput, %s (median of %d)\n", medium.c_str(), reps);
    double base = 0;
    for (int lmax : {2, 8, 30}) {
        std::vector<double> t;
        for (int i = 0; i < reps; ++i)
            t.push_back(timeIt([&] {
                ProbeReader probe(medium, {});
                projectProbe(probe, {lmax, {}});
            }));
        const double mpix = 4096.0 * 2048 / median(t) / 1e6;
        if (lmax == 2) base = median(t);
        std::printf("  lmax %2d: %8.1f Mpix/s  %.3f s  time/time(lmax 2) %.2f  (2L+1)/5 %.2f\n", lmax, mpix, median(t),
                    median(t) / base, (2 * lmax + 1) / 5.0);
    }

    // Both sides as processes, interleaved: each pays for loading OpenImageIO
    // and its ~260 shared libraries, which alone takes ~0.14 s here.
    std::vector<double> decodeTimes, endToEnd;
    for (int i = 0; i < reps; ++i) {
        decodeTimes.push_back(runProgram(argv[0], {"--decode", medium}).first);
        endToEnd.push_back(runShbake({"-q", "project", medium}).first);
    }
    std::printf("end to end, 4096x2048 float EXR (median of %d, interleaved processes)\n", reps);
    std::printf("  OIIO read_image %.3f s, shbake project %.3f s, ratio %.2f\n", median(decodeTimes), median(endToEnd),
                median(endToEnd) / median(decodeTimes));
    std::vector<double> startup;
    for (int i = 0; i < reps; ++i) startup.push_back(runShbake({"--version"}).first);
    std::printf("  process start alone (shbake --version) %.3f s\n", median(startup));

    writeProbe(huge, 16384, 8192);
    const auto [secs, rss] = runShbake({"-q", "project", huge});
    std::printf("16384x8192 float EXR: shbake project %.2f s, peak RSS %.1f MiB\n", secs, rss / 1024.0);
    return 0;
}
