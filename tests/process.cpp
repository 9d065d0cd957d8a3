#include "process.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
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

std::ostream& operator<<(std::ostream& o, const RunResult& r) {
    return o << "exit " << r.status << (r.signaled ? " (signal)" : "") << (r.timedOut ? " (timed out)" : "")
             << "\n--- stdout ---\n" << r.out.substr(0, 2000) << "\n--- stderr ---\n" << r.err.substr(0, 2000);
}

namespace {

std::vector<char*> pointersTo(std::vector<std::string>& strings) {
    std::vector<char*> p;
    for (std::string& s : strings) p.push_back(s.data());
    p.push_back(nullptr);
    return p;
}

// This process's environment with `overrides` applied.
std::vector<std::string> environmentWith(const std::map<std::string, std::optional<std::string>>& overrides) {
    std::vector<std::string> env;
    for (char** e = environ; *e; ++e) {
        const std::string entry = *e;
        if (!overrides.count(entry.substr(0, entry.find('=')))) env.push_back(entry);
    }
    for (const auto& [name, value] : overrides)
        if (value) env.push_back(name + "=" + *value);
    return env;
}

// Under AddressSanitizer the memory cap is one of its options, read when a
// process starts: ASAN_OPTIONS with max_allocation_size_mb.
std::optional<std::string> asanOptionsCapping(long long capMiB) {
    const char* old = std::getenv("ASAN_OPTIONS");
    return std::string(old ? old : "") + ":max_allocation_size_mb=" + std::to_string(capMiB);
}

// stdin from /dev/null, stdout and stderr to capture files, per call and per
// process (ctest runs tests in parallel, and tests run children from several
// threads).
struct Capture {
    std::string outPath, errPath;
    int in = -1, out = -1, err = -1;
    Capture() {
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
        const std::string n = std::to_string(counter++);
        outPath = (folder.path / (n + ".out")).string();
        errPath = (folder.path / (n + ".err")).string();
        in = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
        out = ::open(outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        err = ::open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        if (in < 0 || out < 0 || err < 0) throw std::runtime_error("cannot open capture files in " + folder.path.string());
    }
    Capture(const Capture&) = delete;
    ~Capture() {
        for (int fd : {in, out, err})
            if (fd >= 0) ::close(fd);
        std::error_code ec;
        fs::remove(outPath, ec);
        fs::remove(errPath, ec);
    }
};

// fork + exec of `argv` with stdio `in`, `out`, `err`, in `cwd`, under
// RLIMIT_AS `rlimitBytes` (0: none); before fork() everything is built, since
// tests run children from several threads and after fork() only
// async-signal-safe calls are allowed.
pid_t spawn(std::vector<std::string> argv, std::vector<std::string> env, const std::string& cwd, long long rlimitBytes,
            int in, int out, int err) {
    std::vector<char*> argp = pointersTo(argv), envp = pointersTo(env);
    const rlimit limit{rlim_t(rlimitBytes), rlim_t(rlimitBytes)};
    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("fork failed");
    if (pid == 0) {
        ::dup2(in, 0), ::dup2(out, 1), ::dup2(err, 2);
        if (!cwd.empty() && ::chdir(cwd.c_str()) != 0) ::_exit(126);
        if (rlimitBytes > 0) ::setrlimit(RLIMIT_AS, &limit);
        ::execve(argp[0], argp.data(), envp.data());
        ::_exit(127);
    }
    return pid;
}

// The test's end of tests/launcher.cpp. Each request is one SOCK_SEQPACKET
// message: NUL-separated fields (cwd, RLIMIT_AS in bytes or 0, argc, the
// arguments, the environment) with four descriptors attached (stdin, stdout,
// stderr, and a socket for the answer). The launcher forks a child that
// forks the command and exits at once; the command, orphaned, becomes a
// child of this process (a subreaper), which waits for it as for any child.
// The answer is the command's pid, then one byte once it is our child.
class Launcher {
public:
    explicit Launcher(long long capMiB) {
        if (::prctl(PR_SET_CHILD_SUBREAPER, 1) != 0) throw std::runtime_error("prctl(PR_SET_CHILD_SUBREAPER) failed");
        int sv[2];
        if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) != 0) throw std::runtime_error("socketpair failed");
        std::map<std::string, std::optional<std::string>> env;
        if (capMiB > 0 && underAddressSanitizer()) env["ASAN_OPTIONS"] = asanOptionsCapping(capMiB);
        // The launcher's own end as descriptor 3 (dup2 clears close-on-exec).
        const int null = ::open("/dev/null", O_RDWR | O_CLOEXEC);
        const int end = ::fcntl(sv[1], F_DUPFD_CLOEXEC, 4);
        if (null < 0 || end < 0) throw std::runtime_error("cannot set up the launcher's descriptors");
        std::vector<std::string> argv{SHBAKE_LAUNCHER, "3"}, envStrings = environmentWith(env);
        std::vector<char*> argp = pointersTo(argv), envp = pointersTo(envStrings);
        const pid_t pid = ::fork();
        if (pid < 0) throw std::runtime_error("fork failed");
        if (pid == 0) {
            ::dup2(null, 0), ::dup2(null, 1), ::dup2(end, 3);
            ::execve(argp[0], argp.data(), envp.data());
            ::_exit(127);
        }
        ::close(null), ::close(end), ::close(sv[1]);
        control_ = sv[0];
    }
    Launcher(const Launcher&) = delete;

    // Starts `argv` as a child of this process; the descriptors are the
    // command's stdio.
    pid_t start(const std::vector<std::string>& argv, const std::vector<std::string>& env, const std::string& cwd,
                long long rlimitBytes, int in, int out, int err) {
        std::string message = cwd + '\0' + std::to_string(rlimitBytes) + '\0' + std::to_string(argv.size()) + '\0';
        for (const std::string& a : argv) message += a + '\0';
        for (const std::string& e : env) message += e + '\0';
        int answer[2];
        if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, answer) != 0) throw std::runtime_error("socketpair failed");
        const int fds[4] = {in, out, err, answer[1]};
        iovec iov{message.data(), message.size()};
        alignas(cmsghdr) char control[CMSG_SPACE(sizeof fds)] = {};
        msghdr msg{};
        msg.msg_iov = &iov, msg.msg_iovlen = 1, msg.msg_control = control, msg.msg_controllen = sizeof control;
        cmsghdr* c = CMSG_FIRSTHDR(&msg);
        c->cmsg_level = SOL_SOCKET, c->cmsg_type = SCM_RIGHTS, c->cmsg_len = CMSG_LEN(sizeof fds);
        std::memcpy(CMSG_DATA(c), fds, sizeof fds);
        ssize_t sent;
        {
            const std::lock_guard<std::mutex> lock(mutex_);
            sent = ::sendmsg(control_, &msg, MSG_NOSIGNAL);
        }
        ::close(answer[1]);
        char reply[sizeof(pid_t) + 1];
        std::size_t got = 0;
        while (sent == ssize_t(message.size()) && got < sizeof reply) {
            const ssize_t n = ::read(answer[0], reply + got, sizeof reply - got);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) break;
            got += std::size_t(n);
        }
        ::close(answer[0]);
        pid_t pid = -1;
        if (got == sizeof reply) std::memcpy(&pid, reply, sizeof pid);
        if (pid <= 0)
            throw std::runtime_error("the fork server " SHBAKE_LAUNCHER " did not start the command (its stderr says why)");
        return pid;
    }

private:
    int control_ = -1;
    std::mutex mutex_;
};

// One launcher per memory cap (under ASan the cap is fixed when it starts).
Launcher& launcherFor(long long capMiB) {
    static std::mutex mutex;
    static std::map<long long, std::unique_ptr<Launcher>> launchers;
    const std::lock_guard<std::mutex> lock(mutex);
    std::unique_ptr<Launcher>& l = launchers[capMiB];
    if (!l) l = std::make_unique<Launcher>(capMiB);
    return *l;
}

// Waits for child `pid` (SIGKILL after the timeout), then reads the capture.
RunResult waitFor(pid_t pid, const Capture& capture, double timeoutSeconds, std::chrono::steady_clock::time_point t0) {
    RunResult r;
    int ws = 0;
    rusage usage{};
    const auto deadline = t0 + std::chrono::duration<double>(timeoutSeconds);
    for (;;) {
        const pid_t done = ::wait4(pid, &ws, WNOHANG, &usage);
        if (done == pid) break;
        if (done < 0 && errno != EINTR) throw std::runtime_error("wait4 failed: " + std::string(std::strerror(errno)));
        if (std::chrono::steady_clock::now() > deadline && !r.timedOut) {
            ::kill(pid, SIGKILL);
            r.timedOut = true;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (WIFEXITED(ws)) r.status = WEXITSTATUS(ws);
    else if (WIFSIGNALED(ws)) r.status = 128 + WTERMSIG(ws), r.signaled = true;
    r.maxRssKiB = usage.ru_maxrss;
    r.out = readFile(capture.outPath);
    r.err = readFile(capture.errPath);
    return r;
}

RunResult run(bool launched, const std::string& program, const std::vector<std::string>& args, const RunOptions& options) {
    std::vector<std::string> argv{program};
    argv.insert(argv.end(), args.begin(), args.end());
    std::map<std::string, std::optional<std::string>> env = options.env;
    const bool asanCap = options.memoryCapMiB > 0 && underAddressSanitizer();
    if (asanCap && !launched) env["ASAN_OPTIONS"] = asanOptionsCapping(options.memoryCapMiB);
    const long long rlimitBytes = options.memoryCapMiB > 0 && !underAddressSanitizer() ? options.memoryCapMiB << 20 : 0;
    const Capture capture;
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t pid =
        launched ? launcherFor(asanCap ? options.memoryCapMiB : 0)
                       .start(argv, environmentWith(env), options.cwd, rlimitBytes, capture.in, capture.out, capture.err)
                 : spawn(argv, environmentWith(env), options.cwd, rlimitBytes, capture.in, capture.out, capture.err);
    return waitFor(pid, capture, options.timeoutSeconds, t0);
}

bool execEveryCommand() {
    const char* v = std::getenv("SHBAKE_TEST_EXEC");
    return v && *v && std::string(v) != "0";
}

}  // namespace

RunResult runShbake(const std::vector<std::string>& args, const RunOptions& options) {
    return run(!execEveryCommand(), SHBAKE_BIN, args, options);
}

RunResult runProgram(const std::string& program, const std::vector<std::string>& args, const RunOptions& options) {
    return run(false, program, args, options);
}

pid_t startShbake(const std::vector<std::string>& args) {
    const int null = ::open("/dev/null", O_RDWR | O_CLOEXEC);
    if (null < 0) throw std::runtime_error("cannot open /dev/null");
    std::vector<std::string> argv{SHBAKE_BIN};
    argv.insert(argv.end(), args.begin(), args.end());
    const pid_t pid = spawn(argv, environmentWith({}), "", 0, null, null, null);
    ::close(null);
    return pid;
}

}  // namespace shbake::test
