// Running shbake in a child process for the reliability tests (corpus, kill,
// determinism): stdout and stderr captured to files, a wall-clock timeout, a
// memory cap, and the child's peak memory.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include <sys/types.h>

#include "../test_util.h"

namespace shbake::test {

struct RunOptions {
    // Killed (SIGKILL) after this long and reported as timedOut: a hang is a
    // failure, not a stuck CI job.
    double timeoutSeconds = 60;
    // Caps the child's memory so that an input claiming a huge size fails
    // fast instead of taking the machine down: RLIMIT_AS, or under
    // AddressSanitizer (which reserves terabytes of address space) ASan's
    // max_allocation_size_mb, where one allocation above it is a reported
    // error. 0 = no cap.
    long long memoryCapMiB = 8192;
    std::vector<std::pair<std::string, std::string>> env;  // set in the child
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

// Runs `program args...` with stdin from /dev/null.
RunResult runProgram(const std::string& program, const std::vector<std::string>& args, const RunOptions& options = {});

// Starts `program args...` with stdout and stderr sent to /dev/null and
// returns its pid (for the kill test, which waits for it itself).
pid_t startProgram(const std::string& program, const std::vector<std::string>& args);

std::string readFile(const std::string& path);
void writeFile(const std::string& path, const std::string& data);

}  // namespace shbake::test
