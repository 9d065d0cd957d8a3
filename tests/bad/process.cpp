#include "process.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;

extern char** environ;

namespace shbake::test {

std::string readFile(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void writeFile(const std::string& path, const std::string& data) {
    std::ofstream out(path, std::ios::binary);
    out.write(data.data(), std::streamsize(data.size()));
    if (!out) throw std::runtime_error("cannot write " + path);
}

std::string describe(const std::vector<std::string>& args, const RunResult& r) {
    std::string s = "shbake";
    for (const std::string& a : args) s += " " + a;
    s += "\n-> exit " + std::to_string(r.status) + (r.signaled ? " (killed by a signal)" : "") +
         (r.timedOut ? " (timed out)" : "") + ", " + std::to_string(r.maxRssKiB / 1024) + " MiB peak\n--- stdout ---\n" +
         r.out.substr(0, 1500) + "\n--- stderr ---\n" + r.err.substr(0, 3000);
    return s;
}

namespace {

std::vector<char*> argvOf(std::vector<std::string>& strings) {
    std::vector<char*> argv;
    for (std::string& a : strings) argv.push_back(a.data());
    argv.push_back(nullptr);
    return argv;
}

}  // namespace

RunResult runProgram(const std::string& program, const std::vector<std::string>& args, const RunOptions& options) {
    // Capture files per process and call: ctest runs tests in parallel.
    static std::atomic<int> counter{0};
    struct Folder {
        fs::path path = fs::temp_directory_path() / ("shbake-run-" + std::to_string(::getpid()));
        Folder() { fs::create_directories(path); }
        ~Folder() {
            std::error_code ec;
            fs::remove_all(path, ec);
        }
    };
    static const Folder folder;
    const fs::path& dir = folder.path;
    const int n = counter++;
    const std::string outPath = (dir / (std::to_string(n) + ".out")).string();
    const std::string errPath = (dir / (std::to_string(n) + ".err")).string();

    std::vector<std::string> strings{program};
    strings.insert(strings.end(), args.begin(), args.end());
    std::vector<char*> argv = argvOf(strings);
    // The child's environment, built before fork(): tests run children from
    // several threads, and after fork() only async-signal-safe calls are.
    const bool asan = underAddressSanitizer();
    std::vector<std::pair<std::string, std::string>> overrides = options.env;
    if (options.memoryCapMiB > 0 && asan) {
        const char* old = std::getenv("ASAN_OPTIONS");
        overrides.emplace_back("ASAN_OPTIONS",
                               std::string(old ? old : "") + ":max_allocation_size_mb=" + std::to_string(options.memoryCapMiB));
    }
    std::vector<std::string> envStrings;
    for (char** e = environ; *e; ++e) {
        const std::string entry = *e;
        const std::string name = entry.substr(0, entry.find('='));
        if (std::none_of(overrides.begin(), overrides.end(), [&](const auto& o) { return o.first == name; }))
            envStrings.push_back(entry);
    }
    for (const auto& [name, value] : overrides) envStrings.push_back(name + "=" + value);
    std::vector<char*> envp = argvOf(envStrings);
    const rlim_t cap = rlim_t(options.memoryCapMiB) << 20;
    const rlimit limit{cap, cap};

    const auto t0 = std::chrono::steady_clock::now();
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("fork failed");
    if (pid == 0) {
        const int in = ::open("/dev/null", O_RDONLY);
        const int out = ::open(outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int err = ::open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (in < 0 || out < 0 || err < 0) ::_exit(126);
        ::dup2(in, 0), ::dup2(out, 1), ::dup2(err, 2);
        if (options.memoryCapMiB > 0 && !asan) ::setrlimit(RLIMIT_AS, &limit);
        ::execve(argv[0], argv.data(), envp.data());
        ::_exit(127);
    }

    RunResult r;
    int ws = 0;
    rusage usage{};
    const auto deadline = t0 + std::chrono::duration<double>(options.timeoutSeconds);
    for (;;) {
        const pid_t done = ::wait4(pid, &ws, WNOHANG, &usage);
        if (done == pid) break;
        if (done < 0 && errno != EINTR) throw std::runtime_error("wait4 failed");
        if (std::chrono::steady_clock::now() > deadline && !r.timedOut) {
            ::kill(pid, SIGKILL);
            r.timedOut = true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (WIFEXITED(ws)) r.status = WEXITSTATUS(ws);
    else if (WIFSIGNALED(ws)) r.status = 128 + WTERMSIG(ws), r.signaled = true;
    r.maxRssKiB = usage.ru_maxrss;
    r.out = readFile(outPath);
    r.err = readFile(errPath);
    std::error_code ec;
    fs::remove(outPath, ec);
    fs::remove(errPath, ec);
    return r;
}

pid_t startProgram(const std::string& program, const std::vector<std::string>& args) {
    std::vector<std::string> strings{program};
    strings.insert(strings.end(), args.begin(), args.end());
    std::vector<char*> argv = argvOf(strings);
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("fork failed");
    if (pid == 0) {
        const int null = ::open("/dev/null", O_RDWR);
        if (null < 0) ::_exit(126);
        ::dup2(null, 0), ::dup2(null, 1), ::dup2(null, 2);
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    return pid;
}

}  // namespace shbake::test
