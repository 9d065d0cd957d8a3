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
#include "shbake/error.h"
#include "shbake/probe.h"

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

// OpenEXR 3.1 allocates while it opens a file, before shbake can look at the
// header: each attribute at the size the file claims (a 500-byte file
// claiming a 2 GB string attribute costs 2 GB: tests/bad corpus case
// exr-huge-attribute.exr), and line and tile buffers for the claimed data
// window and tile size. Until the probe reader checks EXR headers itself
// before handing them to OpenImageIO, inputs claiming more than the file
// holds or more than kMaxPixels are skipped here: otherwise most mutated
// EXRs spend their run in memset, and the fuzzer finds only that.
bool exrClaimsTooMuch(const uint8_t* data, size_t size) {
    if (size < 8 || std::memcmp(data, "\x76\x2f\x31\x01", 4) != 0) return false;
    size_t at = 8;
    for (int part = 0; part < 64 && at < size; ++part) {
        while (at < size && data[at] != 0) {  // name\0 type\0 int32 size, value
            const auto* nameEnd = static_cast<const uint8_t*>(std::memchr(data + at, 0, size - at));
            if (!nameEnd) return false;
            const std::string name(reinterpret_cast<const char*>(data + at), nameEnd - (data + at));
            const size_t typeAt = nameEnd - data + 1;
            const auto* typeEnd = typeAt < size ? static_cast<const uint8_t*>(std::memchr(data + typeAt, 0, size - typeAt)) : nullptr;
            if (!typeEnd) return false;
            const size_t sizeAt = typeEnd - data + 1;
            if (sizeAt + 4 > size) return false;
            int32_t n;
            std::memcpy(&n, data + sizeAt, 4);
            if (n < 0 || size_t(n) > size - sizeAt - 4) return true;
            const uint8_t* value = data + sizeAt + 4;
            if ((name == "dataWindow" || name == "displayWindow") && n == 16) {
                int32_t box[4];
                std::memcpy(box, value, 16);
                const int64_t w = int64_t(box[2]) - box[0] + 1, h = int64_t(box[3]) - box[1] + 1;
                // Also a bound on each side: OpenEXR sizes its chunk offset
                // table by the height and its line buffers by the width.
                if (w > 2048 || h > 2048 || (w > 0 && h > 0 && w * h > kMaxPixels)) return true;
            }
            if (name == "tiles" && n >= 8) {
                uint32_t tile[2];
                std::memcpy(tile, value, 8);
                if (uint64_t(tile[0]) * tile[1] > uint64_t(kMaxPixels)) return true;
            }
            at = sizeAt + 4 + size_t(n);
        }
        ++at;  // the empty name that ends a header
        if (!(data[5] & 0x10)) break;  // single-part: one header
    }
    return false;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    shbake::fuzz::quietOpenImageIO();
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (exrClaimsTooMuch(data, size)) return -1;  // not added to the corpus
    const std::string path = shbake::fuzz::writeInput(std::string("probe") + extensionOf(data, size), data, size);
    shbake::ProbeOptions options;
    // Small enough that a legitimate image never slows the fuzzer down; the
    // reader must refuse larger ones before allocating.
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
