// Private to the library: the interface of libshbake-vdb.so (plugin.h),
// OpenVDB for `shbake volume --density FILE.vdb`. OpenVDB (and Blosc,
// Boost's iostreams) load only when a command reads or writes a .vdb.
#pragma once
#include <cstdint>
#include <string>

#include "shbake/transfer/volume.h"

namespace shbake::detail {

struct VdbPlugin {
    // volume.h's readVdbDensity and writeVdbDensity.
    DensityGrid (*read)(const std::string& path, const std::string& gridName, std::uint64_t maxVoxels);
    void (*write)(const std::string& path, const std::string& tempPath, const DensityGrid& grid);
};

}  // namespace shbake::detail

// The plugin's entry point.
extern "C" const shbake::detail::VdbPlugin* shbake_vdb_plugin();
