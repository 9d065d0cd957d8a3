// Writing results: "-" is stdout; a file is written to a temporary in the
// same folder and renamed over the target, so a failed or killed run never
// leaves a partial output (a SIGKILLed one leaves its temporary, which the
// next write of the same file removes). Writing over an input is refused.
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace shbake {

// JSON text with objects indented and arrays of numbers or strings on one
// line ([r, g, b] per coefficient), numbers with 17 significant digits
// (std::to_chars: a '.' whatever the locale), and a final newline.
std::string dumpJson(const nlohmann::ordered_json& j);

// Throws Error(output, ...) if `output` is the same file as one of `inputs`.
void refuseOverwritingInputs(const std::string& output, const std::vector<std::string>& inputs);

// Throws Error(path, ...) unless `path` can be written: "-", or a file in an
// existing folder that is not itself a folder. Commands call it before the
// work, so a bad -o fails at once; AtomicOutput checks it too.
void checkOutputPath(const std::string& path);

// Writes `data` to `path` atomically (or to stdout for "-").
void writeOutput(const std::string& path, const std::string& data);

// Removes the temporaries of `path` that a killed run left beside it:
// ".NAME.shbake-PID-RANDOM.tmp" (NAME the file name of `path`) whose PID
// is no running process. Temporaries of other names, and of live processes,
// are kept. Returns how many it removed; AtomicOutput calls it. (A pid names
// a process of this machine and pid namespace only: folders shared with
// another machine or container keep their temporaries until a run there.)
int removeStaleTemporaries(const std::string& path);

// A temporary path beside `path` for writers that need a file name
// (OpenImageIO, tinygltf); commit() renames it, the destructor removes it.
class AtomicOutput {
public:
    explicit AtomicOutput(const std::string& path);
    ~AtomicOutput();
    AtomicOutput(const AtomicOutput&) = delete;
    AtomicOutput& operator=(const AtomicOutput&) = delete;
    const std::string& path() const { return path_; }
    const std::string& tempPath() const { return temp_; }
    void commit();

private:
    std::string path_, temp_;
    bool committed_ = false;
};

}  // namespace shbake
