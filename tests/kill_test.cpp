// Atomic outputs (SPEC §4, issue 7): a bake killed with SIGKILL at any
// moment leaves its output either as it was before the run (absent, or the
// previous complete file) or complete and equal to an uninterrupted run's —
// never truncated.
//
// What may remain: a SIGKILLed process cannot remove its temporary file, so
// a file named .NAME.shbake-PID-RANDOM.tmp (output.h), PID being the killed
// process's, may be left in the output's folder. It is never the target
// name, starts with a dot, and names the process that wrote it, so a
// cleanup (find -name '.*.shbake-*.tmp') can remove it. Anything else left
// in the folder is a failure.
//
// 50 kills over three bakes: the brute-force `irradiance --method exact`
// (compute, then a small write), a large `irradiance --method sh` map (a
// long write: half of its kills wait for the temporary file to appear, so
// the write itself is interrupted, which uniform moments would rarely hit),
// and `project` of a large probe. The random moments come from a fixed seed.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>
#include <random>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include "process.h"
#include "fixtures.h"

namespace fs = std::filesystem;
using shbake::test::readFile;
using shbake::test::tempDir;

namespace {

using Clock = std::chrono::steady_clock;

// A smooth lat-long probe, big enough that a bake takes a good fraction of
// a second.
std::string writeProbe(const std::string& path, int w, int h) {
    std::vector<float> px(std::size_t(w) * h * 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c)
                px[(std::size_t(y) * w + x) * 3 + c] =
                    float(0.5 + 0.4 * std::cos(6.283185307 * x / w + c) * std::sin(3.14159265 * (y + 0.5) / h) + 0.3 * y / h);
    shbake::fixtures::writeFloatImage(path, w, h, 3, px.data());
    return path;
}

// The result of a bake as far as completeness goes: the pixels of an image
// (EXR metadata holds a DateTime, see determinism_test), the bytes of
// anything else. Empty when the file does not read back whole.
std::string content(const std::string& path) {
    if (fs::path(path).extension() != ".exr") return readFile(path);
    auto in = OIIO::ImageInput::open(path);
    if (!in) return "";
    const OIIO::ImageSpec& spec = in->spec();
    std::string px(std::size_t(spec.width) * spec.height * spec.nchannels * sizeof(float), '\0');
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeFloat, px.data())) return "";
    return std::to_string(spec.width) + "x" + std::to_string(spec.height) + ":" + px;
}

std::set<std::string> listDir(const std::string& dir) {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
    return names;
}

bool hasTemporary(const std::string& dir, const std::string& target) {
    const std::string prefix = "." + target + ".shbake-";
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().filename().string().rfind(prefix, 0) == 0) return true;
    return false;
}

struct Bake {
    std::string name;
    std::vector<std::string> args;  // with {out}
    std::string target;             // output file name
    int uniformKills = 0;           // at a uniform moment in [0, 1.2 T]
    int writeKills = 0;             // at a moment after the temporary appears
};

std::vector<std::string> withOutput(const Bake& b, const std::string& out) {
    std::vector<std::string> a;
    for (const std::string& s : b.args) a.push_back(s == "{out}" ? out : s);
    return a;
}

struct Tally {
    int absentOrPrevious = 0, complete = 0, temporariesLeft = 0, finishedFirst = 0;
};

// Runs `b` to completion once (the reference, and how long its run and its
// write take), then kills it `uniformKills + writeKills` times.
void killRepeatedly(const Bake& b, std::mt19937& rng, Tally& tally) {
    SCOPED_TRACE(b.name);
    const std::string dir = tempDir("kill-" + b.name);
    const std::string target = dir + "/" + b.target;
    const std::vector<std::string> args = withOutput(b, target);

    // The reference: also measures the whole run and the write phase (from
    // the temporary's appearance to the target's; what follows the rename,
    // such as LeakSanitizer's check at exit, is not the write).
    const auto t0 = Clock::now();
    const pid_t ref = shbake::test::startShbake(args);
    std::optional<Clock::time_point> tempSeen, renamed;
    int ws = 0;
    while (::waitpid(ref, &ws, WNOHANG) == 0) {
        if (!tempSeen && hasTemporary(dir, b.target)) tempSeen = Clock::now();
        if (tempSeen && !renamed && fs::exists(target)) renamed = Clock::now();
        std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    const auto t1 = Clock::now();
    ASSERT_TRUE(WIFEXITED(ws) && WEXITSTATUS(ws) == 0) << "the reference run failed";
    const double total = std::chrono::duration<double>(t1 - t0).count();
    const double write = tempSeen ? std::chrono::duration<double>(renamed.value_or(t1) - *tempSeen).count() : 0.0;
    const std::string reference = content(target);
    ASSERT_FALSE(reference.empty()) << "the reference output does not read back";
    // What an earlier bake left at the target: distinct from any new output.
    const std::string previousBytes = "the output of an earlier bake\n";
    fs::remove(target);
    std::printf("[ kill ] %s: run %.3f s, write %.3f s\n", b.name.c_str(), total, write);

    for (int i = 0; i < b.uniformKills + b.writeKills; ++i) {
        const bool duringWrite = i >= b.uniformKills;
        const bool hadPrevious = i % 2 == 1;
        if (hadPrevious) shbake::test::writeFile(target, previousBytes);
        const pid_t pid = shbake::test::startShbake(args);
        const auto start = Clock::now();
        double delay;
        if (duringWrite) {
            // Wait for the temporary, then a moment within the write.
            while (!hasTemporary(dir, b.target) && ::waitpid(pid, &ws, WNOHANG) == 0)
                std::this_thread::sleep_for(std::chrono::microseconds(200));
            delay = std::uniform_real_distribution<double>(0, std::max(write, 1e-3))(rng);
        } else {
            delay = std::uniform_real_distribution<double>(0, 1.2 * total)(rng);
        }
        std::this_thread::sleep_for(std::chrono::duration<double>(delay));
        const bool killed = ::kill(pid, SIGKILL) == 0;
        ::waitpid(pid, &ws, 0);
        const bool finished = WIFEXITED(ws);
        if (finished) ++tally.finishedFirst;
        const double at = std::chrono::duration<double>(Clock::now() - start).count();
        const std::string trace = "kill " + std::to_string(i) + " of " + b.name + " at " + std::to_string(at) + " s" +
                                  (duringWrite ? " (during the write)" : "") + (hadPrevious ? ", previous output present" : "") +
                                  (finished ? ", the run had finished" : killed ? "" : ", kill failed");
        if (finished) {
            EXPECT_EQ(WEXITSTATUS(ws), 0) << trace;
        }

        // The folder: the target (or nothing) and this process's temporary.
        const std::regex temporary("\\." + std::regex_replace(b.target, std::regex("\\."), "\\.") + "\\.shbake-" +
                                   std::to_string(pid) + "-[0-9]+\\.tmp");
        bool leftTemporary = false;
        for (const std::string& name : listDir(dir)) {
            if (name == b.target) continue;
            if (std::regex_match(name, temporary)) {
                leftTemporary = true;
                continue;
            }
            ADD_FAILURE() << "unexpected file " << name << " after " << trace;
        }
        if (leftTemporary) ++tally.temporariesLeft;
        if (finished) {
            EXPECT_FALSE(leftTemporary) << "a finished run left its temporary: " << trace;
        }

        if (!fs::exists(target)) {
            EXPECT_FALSE(hadPrevious) << "the previous output vanished: " << trace;
            EXPECT_FALSE(finished) << "a finished run left no output: " << trace;
            ++tally.absentOrPrevious;
        } else {
            if (hadPrevious && readFile(target) == previousBytes) {
                ++tally.absentOrPrevious;
            } else {
                const std::string got = content(target);
                EXPECT_EQ(got.size(), reference.size()) << "truncated or unreadable output: " << trace;
                EXPECT_TRUE(got == reference) << "output differs from the uninterrupted run: " << trace;
                ++tally.complete;
            }
        }
        // Clean up as a user's cleanup would, for the next round.
        for (const std::string& name : listDir(dir)) fs::remove(dir + "/" + name);
    }
}

}  // namespace

TEST(Kill, OutputIsAbsentPreviousOrCompleteAfterSigkill) {
    const std::string dir = tempDir("kill-probes");
    // Probes a quarter the size under AddressSanitizer, which makes the bakes
    // ~6x slower: runs of about the same length, so kills land in the same
    // phases at the same cost.
    const int shrink = shbake::test::underAddressSanitizer() ? 2 : 1;
    const std::string small = writeProbe(dir + "/probe-small.exr", 512 / shrink, 256 / shrink);
    const std::string large = writeProbe(dir + "/probe-large.exr", 2048 / shrink, 1024 / shrink);
    const std::vector<Bake> bakes = {
        {"exact", {"-q", "irradiance", "--method", "exact", "--size", "64x32", small, "-o", "{out}"}, "irradiance.exr", 20, 0},
        {"sh-map", {"-q", "irradiance", "--size", "1024x512", small, "-o", "{out}"}, "map.exr", 10, 10},
        {"project", {"-q", "project", "--lmax", "16", large, "-o", "{out}"}, "sh.json", 10, 0},
    };
    std::mt19937 rng(20240607);  // fixed: the same moments every run, on a machine of the same speed
    Tally tally;
    for (const Bake& b : bakes) killRepeatedly(b, rng, tally);
    std::printf("[ kill ] 50 kills: %d outputs absent or previous, %d complete, %d temporaries left, %d runs finished first\n",
                tally.absentOrPrevious, tally.complete, tally.temporariesLeft, tally.finishedFirst);
    RecordProperty("absent_or_previous", tally.absentOrPrevious);
    RecordProperty("complete", tally.complete);
    RecordProperty("temporaries_left", tally.temporariesLeft);
    // The write-phase kills must have interrupted writes, or the test shows
    // nothing about them.
    EXPECT_GE(tally.temporariesLeft, 5) << "few kills landed during a write";
}
