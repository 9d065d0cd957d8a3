// shbake's one error type. The library never prints or exits: it throws
// shbake::Error, and the CLI turns it into one line and an exit code.
#pragma once
#include <stdexcept>
#include <string>

namespace shbake {

class Error : public std::runtime_error {
public:
    // `file` is the path the problem is about ("" when none); `what()` is
    // "FILE: CAUSE" so every message leads with the file, as pbrt's do.
    Error(const std::string& file, const std::string& cause);
    const std::string& file() const { return file_; }
    const std::string& cause() const { return cause_; }

private:
    std::string file_, cause_;
};

// The version string compiled into the library ("0.1.0").
const char* version();

}  // namespace shbake
