// What the benches share: a shell command run as a child process, with its
// exit status, wall and CPU seconds and peak memory.
#pragma once
#include <chrono>
#include <cstdio>
#include <string>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace bench {

// A shell command run to completion (`/bin/sh -c`): its exit status (-1 when
// it could not run or did not exit), wall seconds, CPU seconds (user +
// system) and peak resident memory (ru_maxrss of the child and what it
// waited for, i.e. the command's, in MB).
struct ChildRun {
    int status = -1;
    double wall = 0, cpu = 0, peakMB = 0;
};

inline ChildRun runChild(const std::string& cmd) {
    std::fflush(stdout);
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t pid = fork();
    if (pid == 0) {
        execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    ChildRun run;
    int status = 0;
    rusage u{};
    if (pid < 0 || wait4(pid, &status, 0, &u) != pid) return run;
    auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
    run.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    run.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    run.cpu = seconds(u.ru_utime) + seconds(u.ru_stime);
    run.peakMB = double(u.ru_maxrss) / 1024;
    return run;
}

}  // namespace bench
