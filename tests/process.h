// Running shbake (or another program) in a child process for the tests that
// drive the command line: stdout and stderr captured, a wall-clock timeout, a
// memory cap, and the child's peak memory.
//
// runShbake does not exec the binary for each command: a test process starts
// one fork server (tests/launcher.cpp, the same commands library as
// tools/shbake, loaded once) and each command is a fresh fork of it, a child
// of the test like an exec'd one. Starting the binary costs 0.21 s here (0.33
// s sanitized), nearly all of it the dynamic loader binding OpenImageIO's 260
// libraries; the suite runs commands ~1,500 times. SHBAKE_TEST_EXEC=1 in the
// environment execs the binary instead, for every command.
#pragma once
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <sys/types.h>

#include "test_util.h"

namespace shbake::test {

struct RunOptions {
    // Killed (SIGKILL) after this long and reported as timedOut: a hang is a
    // failure, not a stuck CI job.
    double timeoutSeconds = 300;
    // Caps the child's memory so that an input claiming a huge size fails
    // fast instead of taking the machine down: RLIMIT_AS, or under
    // AddressSanitizer (which reserves terabytes of address space) ASan's
    // max_allocation_size_mb, where one allocation above it is a reported
    // error. 0 = no cap.
    long long memoryCapMiB = 8192;
    std::string cwd;                                        // "" = the test's own
    std::map<std::string, std::optional<std::string>> env;  // set in the child; nullopt = unset
};

struct RunResult {
    int status = -1;          // exit status, or 128 + signal when killed
    bool signaled = false;
    bool timedOut = false;
    std::string out, err;
    long maxRssKiB = 0;       // the child's peak resident memory
    double seconds = 0;
};

// A one-paragraph description for failure messages: the command, exit
// status and the start of both streams.
std::string describe(const std::vector<std::string>& args, const RunResult& r);
std::ostream& operator<<(std::ostream& o, const RunResult& r);

// Runs `shbake args...` (the binary under test) with stdin from /dev/null.
RunResult runShbake(const std::vector<std::string>& args, const RunOptions& options = {});

// Runs `program args...` with stdin from /dev/null.
RunResult runProgram(const std::string& program, const std::vector<std::string>& args, const RunOptions& options = {});

// Starts the shbake binary (always exec'd) with `args`, stdout and stderr
// sent to /dev/null, and returns its pid (for the kill test, which waits for
// it itself).
pid_t startShbake(const std::vector<std::string>& args);

std::string readFile(const std::string& path);
void writeFile(const std::string& path, const std::string& data);

}  // namespace shbake::test
