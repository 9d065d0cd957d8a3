// The tests' fork server (tests/process.h says why, process.cpp holds the
// other end of the protocol): linked with the commands library as
// tools/shbake is, it loads once, then runs each command it is sent as a
// fresh fork of itself, in which shbake::cli::run gets the arguments, the
// environment, the working folder and the stdio of the request. It never
// runs a command itself, so each one starts from the state of a process
// that has just started, and ends as main() returning would.
//
//   shbake_launcher FD     (FD: the SOCK_SEQPACKET socket of the requests)
//
// Exits when the test closes its end.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <dlfcn.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cli.h"

extern char** environ;

namespace {

// fork() copies only the calling thread: a thread of the launcher would be
// missing from every command, and one holding a lock at that moment would
// leave it held forever there. The one library that starts threads at load
// time is log4cplus (OpenImageIO -> DCMTK), an idle pool of 4 that shbake
// never uses; it is stopped here with its own shutdownThreadPool() (looked
// up by name: linked indirectly, and absent from other builds of
// OpenImageIO). Then the command's exit() finds nothing to wait for.
int threadsAfterStoppingLog4cplus() {
    using Shutdown = void (*)();
    if (auto shutdown = reinterpret_cast<Shutdown>(::dlsym(RTLD_DEFAULT, "_ZN9log4cplus18shutdownThreadPoolEv")))
        shutdown();
    // A joined thread leaves the count a moment after join returns.
    int threads = -1;
    for (int attempt = 0; attempt < 100 && threads != 1; ++attempt) {
        if (attempt > 0) ::usleep(10000);
        std::ifstream status("/proc/self/status");
        for (std::string line; std::getline(status, line);)
            if (line.rfind("Threads:", 0) == 0) threads = std::atoi(line.c_str() + 8);
    }
    return threads;
}

struct Request {
    std::string cwd;
    long long rlimitBytes = 0;
    std::vector<std::string> args, env;
    int fds[4] = {-1, -1, -1, -1};  // stdin, stdout, stderr, answer
};

bool malformed() {
    std::fprintf(stderr, "shbake_launcher: malformed request\n");
    return false;
}

// Reads one request; false at the end (the test closed its socket).
bool receive(int control, Request& r, std::vector<char>& buffer) {
    alignas(cmsghdr) char cmsg[CMSG_SPACE(sizeof r.fds)];
    for (;;) {
        iovec iov{buffer.data(), buffer.size()};
        msghdr msg{};
        msg.msg_iov = &iov, msg.msg_iovlen = 1;
        // The size first (a peek without the descriptors, which a peek
        // would install as copies).
        const ssize_t n = ::recvmsg(control, &msg, MSG_PEEK | MSG_TRUNC);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        if (std::size_t(n) > buffer.size()) {
            buffer.resize(std::size_t(n));
            continue;
        }
        msg.msg_control = cmsg, msg.msg_controllen = sizeof cmsg;
        if (::recvmsg(control, &msg, MSG_CMSG_CLOEXEC) != n) return false;
        const cmsghdr* c = CMSG_FIRSTHDR(&msg);
        if (!c || c->cmsg_type != SCM_RIGHTS || c->cmsg_len != CMSG_LEN(sizeof r.fds)) return malformed();
        std::memcpy(r.fds, CMSG_DATA(c), sizeof r.fds);
        std::vector<std::string> fields;
        for (const char *p = buffer.data(), *end = p + n; p < end; p += fields.back().size() + 1) fields.emplace_back(p);
        if (fields.size() < 3) return malformed();
        r.cwd = fields[0];
        r.rlimitBytes = std::atoll(fields[1].c_str());
        const std::size_t argc = std::strtoull(fields[2].c_str(), nullptr, 10);
        if (argc < 1 || 3 + argc > fields.size()) return malformed();
        r.args.assign(fields.begin() + 3, fields.begin() + 3 + std::ptrdiff_t(argc));
        r.env.assign(fields.begin() + 3 + std::ptrdiff_t(argc), fields.end());
        return true;
    }
}

std::vector<char*> pointersTo(std::vector<std::string>& strings) {
    std::vector<char*> p;
    for (std::string& s : strings) p.push_back(s.data());
    p.push_back(nullptr);
    return p;
}

// In the command's process: its stdio, folder, environment and limit, then
// the command, exiting as main() would.
[[noreturn]] void runCommand(int control, Request& r) {
    ::dup2(r.fds[0], 0), ::dup2(r.fds[1], 1), ::dup2(r.fds[2], 2);
    for (int fd : r.fds)
        if (fd > 2) ::close(fd);
    ::close(control);
    if (!r.cwd.empty() && ::chdir(r.cwd.c_str()) != 0) {
        std::fprintf(stderr, "shbake_launcher: cannot enter %s: %s\n", r.cwd.c_str(), std::strerror(errno));
        ::_exit(126);
    }
    // Never destroyed: libraries read the environment in their destructors
    // at exit, after a function-local static object would be gone.
    static auto* const env = new std::vector<char*>(pointersTo(r.env));
    environ = env->data();
    if (r.rlimitBytes > 0) {
        const rlimit limit{rlim_t(r.rlimitBytes), rlim_t(r.rlimitBytes)};
        ::setrlimit(RLIMIT_AS, &limit);
    }
    std::vector<char*> argv = pointersTo(r.args);
    std::exit(shbake::cli::run(int(r.args.size()), argv.data()));
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: shbake_launcher FD (started by the tests, tests/process.cpp)\n");
        return 2;
    }
    const int control = std::atoi(argv[1]);
    if (const int n = threadsAfterStoppingLog4cplus(); n != 1) {
        std::fprintf(stderr, "shbake_launcher: %d threads after start-up, cannot fork safely\n", n);
        return 1;
    }
    std::vector<char> buffer(1 << 16);
    for (;;) {
        Request r;
        if (!receive(control, r, buffer)) ::_exit(0);
        // An intermediate process forks the command and exits, so that the
        // command is reparented to the test (a subreaper), which waits for it.
        const pid_t middle = ::fork();
        if (middle == 0) {
            const pid_t command = ::fork();
            if (command == 0) runCommand(control, r);
            (void)!::write(r.fds[3], &command, sizeof command);
            ::_exit(0);
        }
        int ws;
        while (middle > 0 && ::waitpid(middle, &ws, 0) < 0 && errno == EINTR) {
        }
        // Now the command is the test's child: tell it so.
        const char ready = middle > 0 ? 1 : 0;
        (void)!::write(r.fds[3], &ready, 1);
        for (int fd : r.fds) ::close(fd);
    }
}
