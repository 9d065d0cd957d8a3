#include "shbake/core/error.h"

namespace shbake {

Error::Error(const std::string& file, const std::string& cause)
    : std::runtime_error(file.empty() ? cause : file + ": " + cause), file_(file), cause_(cause) {}

const char* version() { return SHBAKE_VERSION; }

}  // namespace shbake
