// What a probe reader counted in the pixels it read (probe.h), which the
// coefficients keep as their source's metadata (coefficients.h): a header of
// its own, so that lighting does not depend on the reader.
#pragma once
#include <cstdint>

namespace shbake {

struct ProbeStats {
    std::int64_t negativeSamples = 0;    // channel values < 0 (kept)
    std::int64_t negativePixels = 0;     // pixels with any channel < 0
    std::int64_t nonfiniteReplaced = 0;  // NaN/Inf values set to 0 (NonFinite::Zero)
};

}  // namespace shbake
