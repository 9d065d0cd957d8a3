// libFuzzer harness for the OpenVDB density reader (volume.h's
// readVdbDensity, what `shbake volume --density FILE.vdb` calls): the bytes
// as a .vdb file, read through libshbake-vdb.so, dlopen'ed as the CLI loads
// it. That is the plugin's own checks (a float grid, the claim of the file's
// bounding-box metadata before the tree is read, an axis-aligned transform,
// the active box, finite densities >= 0) around OpenVDB's reader. Every
// failure must be a shbake::Error; anything else is a finding.
#include <cstdint>
#include <cstdlib>
#include <new>
#include <string>

#include "fuzz_common.h"
#include "shbake/core/error.h"
#include "shbake/transfer/volume.h"

namespace {

// Small enough that an accepted grid never slows the fuzzer down; the reader
// must refuse larger claims before it allocates by them.
constexpr std::uint64_t kMaxVoxels = 1 << 16;

}  // namespace

// Allocations larger than kMaxAllocation throw std::bad_alloc, as operator
// new does in a normal build for a size it cannot map (the plugin reports it
// as an Error). Under ASan a throwing operator new cannot fail: it ends the
// process instead. Found by this harness (fuzz/corpus/vdb/found-openvdb-blosc-size):
// OpenVDB 10's io::bloscFromStream allocates a chunk by the size the file
// claims (0x55744bc7d154 bytes from a 10 KB input) before reading it; the
// release build refuses the same file with a one-line error. Below the
// limit the allocations are ASan's own (its nothrow operator new, which
// its operator delete matches), still checked.
constexpr std::size_t kMaxAllocation = std::size_t(1) << 28;  // 256 MiB: a legitimate input needs far less (kMaxVoxels)

void* operator new(std::size_t n) {
    void* p = n > kMaxAllocation ? nullptr : ::operator new(n, std::nothrow);
    if (!p) throw std::bad_alloc();
    return p;
}
void* operator new[](std::size_t n) {
    void* p = n > kMaxAllocation ? nullptr : ::operator new[](n, std::nothrow);
    if (!p) throw std::bad_alloc();
    return p;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    // Loads the plugin (a missing file is refused inside it), so that its
    // coverage counters are registered before the first input.
    try {
        (void)shbake::readVdbDensity((shbake::fuzz::folder() / "none.vdb").string());
    } catch (const shbake::Error&) {
    }
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string path = shbake::fuzz::writeInput("density.vdb", data, size);
    try {
        // The first float grid, as the CLI reads it, or the grid named as the
        // writer names it (the API's gridName).
        const shbake::DensityGrid g = shbake::readVdbDensity(path, size % 2 ? "density" : "", kMaxVoxels);
        if (g.density.size() != std::size_t(g.size[0]) * g.size[1] * g.size[2]) std::abort();
        for (int a = 0; a < 3; ++a)
            if (!(g.boundsMax[a] >= g.boundsMin[a])) std::abort();
    } catch (const shbake::Error&) {
    }
    return 0;
}
