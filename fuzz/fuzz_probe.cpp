// libFuzzer harness for the probe reader (probe.h): an image file, named by
// its magic number (OpenImageIO picks the reader by extension first, then by
// content), opened with ProbeReader and read block by block as `project`
// does, then summarized as `info` does. Every failure must be a
// shbake::Error; anything else (a crash, a sanitizer report, another
// exception) is a finding.
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_common.h"
#include "shbake/core/error.h"
#include "shbake/probe/probe.h"

namespace {

const char* extensionOf(const uint8_t* data, size_t size) {
    auto starts = [&](const char* magic, size_t n) { return size >= n && std::memcmp(data, magic, n) == 0; };
    if (starts("\x76\x2f\x31\x01", 4)) return ".exr";
    if (starts("#?", 2)) return ".hdr";
    if (starts("\x89PNG", 4)) return ".png";
    if (starts("\xff\xd8", 2)) return ".jpg";
    return ".exr";
}

constexpr int64_t kMaxPixels = 1 << 16;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    shbake::fuzz::quietOpenImageIO();
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = shbake::fuzz::writeInput(std::string("probe") + extensionOf(data, size), data, size);
    shbake::ProbeOptions options;
    // Small enough that a legitimate image never slows the fuzzer down; the
    // reader must refuse larger claims (data window, tiles, attribute
    // sizes) before OpenEXR allocates by them.
    options.maxPixels = kMaxPixels;
    // Both policies: errors stop at the first NaN, zero reads everything.
    options.nonfinite = size % 2 ? shbake::NonFinite::Zero : shbake::NonFinite::Error;
    try {
        shbake::ProbeReader probe(path, options);
        if (options.nonfinite == shbake::NonFinite::Zero) {
            (void)shbake::summarizeProbe(probe);  // as `info` does
        } else {
            // As `project` does: blocks of rowsPerBlock() rows, top down.
            const shbake::ProbeHeader& h = probe.header();
            std::vector<float> rgb;
            for (int y = 0; y < h.height; y += probe.rowsPerBlock())
                probe.readRows(y, std::min(probe.rowsPerBlock(), h.height - y), rgb);
        }
    } catch (const shbake::Error&) {
    }
    return 0;
}
