#include "shbake/core/output.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>

#include <signal.h>

#include <fcntl.h>
#include <unistd.h>

#include "core/format.h"
#include "shbake/core/error.h"

namespace fs = std::filesystem;

namespace shbake {

void refuseOverwritingInputs(const std::string& output, const std::vector<std::string>& inputs) {
    if (output == "-") return;
    for (const std::string& in : inputs) {
        std::error_code ec;
        if (fs::equivalent(output, in, ec) && !ec) throw Error(output, "refusing to write an output over its input " + in);
    }
}

namespace {

// ".NAME.shbake-": the start of every temporary of NAME; then the writer's
// pid, '-', a random number and ".tmp".
std::string tempPrefix(const fs::path& target) { return "." + target.filename().string() + ".shbake-"; }

std::string tempPathBeside(const std::string& path) {
    const fs::path p(path);
    std::random_device rd;
    const std::string name = tempPrefix(p) + std::to_string(::getpid()) + "-" + std::to_string(rd() & 0xffffff) + ".tmp";
    return (p.parent_path() / name).string();
}

// The pid in a temporary's name ".NAME.shbake-PID-RANDOM.tmp", or 0 when
// `file` is not one of NAME's temporaries.
pid_t tempOwner(const std::string& file, const std::string& prefix) {
    if (file.rfind(prefix, 0) != 0 || file.size() < prefix.size() + 7 || file.compare(file.size() - 4, 4, ".tmp") != 0) return 0;
    const std::string rest = file.substr(prefix.size(), file.size() - 4 - prefix.size());  // PID-RANDOM
    const std::size_t dash = rest.find('-');
    if (dash == 0 || dash == std::string::npos || dash + 1 == rest.size()) return 0;
    const auto digits = [](const std::string& t) { return t.find_first_not_of("0123456789") == std::string::npos; };
    const std::string pid = rest.substr(0, dash), random = rest.substr(dash + 1);
    if (!digits(pid) || !digits(random) || pid.size() > 9) return 0;
    return pid_t(std::stol(pid));
}

}  // namespace

int removeStaleTemporaries(const std::string& path) {
    if (path == "-") return 0;
    const fs::path target(path);
    const fs::path folder = target.parent_path().empty() ? fs::path(".") : target.parent_path();
    const std::string prefix = tempPrefix(target);
    int removed = 0;
    std::error_code ec;
    for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string file = it->path().filename().string();
        const pid_t pid = tempOwner(file, prefix);
        // Only a writer that no longer runs: kill(pid, 0) fails with ESRCH.
        // A live process (this one, a concurrent shbake, or a process that
        // reused the pid) keeps its file.
        if (pid <= 0 || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
        std::error_code rm;
        if (it->is_regular_file(rm) && fs::remove(it->path(), rm)) ++removed;
    }
    return removed;
}

void checkOutputPath(const std::string& path) {
    if (path == "-") return;
    const fs::path parent = fs::path(path).parent_path();
    std::error_code ec;
    if (!parent.empty() && !fs::is_directory(parent, ec)) throw Error(path, "folder " + parent.string() + " does not exist");
    if (fs::is_directory(path, ec)) throw Error(path, "is a folder");
}

AtomicOutput::AtomicOutput(const std::string& path) : path_(path), temp_(tempPathBeside(path)) {
    checkOutputPath(path);
    removeStaleTemporaries(path);
}

AtomicOutput::~AtomicOutput() {
    if (!committed_) std::remove(temp_.c_str());
}

void AtomicOutput::commit() {
    // Make the bytes durable before the name points at them.
    if (int fd = ::open(temp_.c_str(), O_RDONLY); fd >= 0) {
        ::fsync(fd);
        ::close(fd);
    }
    if (std::rename(temp_.c_str(), path_.c_str()) != 0) throw Error(path_, std::string("cannot write: ") + std::strerror(errno));
    committed_ = true;
}

void writeOutput(const std::string& path, const std::string& data) {
    if (path == "-") {
        if (std::fwrite(data.data(), 1, data.size(), stdout) != data.size() || std::fflush(stdout) != 0)
            throw Error("<stdout>", std::string("cannot write: ") + std::strerror(errno));
        return;
    }
    AtomicOutput out(path);
    std::FILE* f = std::fopen(out.tempPath().c_str(), "wb");
    if (!f) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
    const bool ok = std::fwrite(data.data(), 1, data.size(), f) == data.size();
    if (std::fclose(f) != 0 || !ok) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
    out.commit();
}

namespace {

using ojson = nlohmann::ordered_json;

void dumpInto(const ojson& j, int indent, std::string& out) {
    const std::string pad(indent + 2, ' ');
    auto scalar = [](const ojson& v) { return !v.is_object() && !v.is_array(); };
    if (j.is_object()) {
        if (j.empty()) return void(out += "{}");
        out += "{\n";
        bool first = true;
        for (auto it = j.begin(); it != j.end(); ++it) {
            if (!first) out += ",\n";
            first = false;
            out += pad + ojson(it.key()).dump() + ": ";
            dumpInto(*it, indent + 2, out);
        }
        out += "\n" + std::string(indent, ' ') + "}";
    } else if (j.is_array()) {
        const bool flat = std::all_of(j.begin(), j.end(), scalar);
        out += flat ? "[" : "[\n";
        for (std::size_t i = 0; i < j.size(); ++i) {
            if (i) out += flat ? ", " : ",\n";
            if (!flat) out += pad;
            dumpInto(j[i], indent + 2, out);
        }
        out += flat ? "]" : "\n" + std::string(indent, ' ') + "]";
    } else if (j.is_number_float()) {
        const std::string number = formatNumber("%.17g", j.get<double>());
        out += number;
        // Keep it a float in JSON's eyes ("1" would read back as an integer).
        if (number.find_first_of(".eEn") == std::string::npos) out += ".0";
    } else {
        out += j.dump();
    }
}
}  // namespace

std::string dumpJson(const ojson& j) {
    std::string out;
    dumpInto(j, 0, out);
    return out + "\n";
}

}  // namespace shbake
