// A VDB claiming 10^9 voxels is refused before anything dense is allocated
// (volume.h's readVdbDensity, issue 17). The files are written here with
// OpenVDB itself: a 1024³ box of active tiles (8³ tiles of 128³ voxels,
// no leaf node: a few kilobytes on disk and in memory) whose dense copy
// would need 4 GiB. Two paths of the check: the file's own metadata claim
// (file_bbox_min/max, which OpenVDB writes by default) before the tree is
// read, and, with that metadata off, the tree's active box after it.
#include <sys/resource.h>

#include <filesystem>

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include "shbake/core/error.h"
#include "shbake/transfer/volume.h"
#include "test_util.h"

using namespace shbake;

namespace {

// 1024³ active voxels of density 1 as tiles; `claim`: the file's bbox metadata.
void writeHugeTiles(const std::string& path, bool claim) {
    openvdb::initialize();
    const openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(0.0f);
    grid->setName("density");
    grid->sparseFill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(1023)), 1.0f, true);
    ASSERT_EQ(grid->tree().leafCount(), 0u);  // tiles only: the test itself stays small
    ASSERT_EQ(grid->activeVoxelCount(), openvdb::Index64(1) << 30);
    openvdb::io::File file(path);
    file.setGridStatsMetadataEnabled(claim);
    file.write({grid});
    file.close();
}

long maxRssKiB() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss;
}

}  // namespace

TEST(VolumeVdb, ABillionVoxelsAreRefusedBeforeAllocating) {
    const std::string dir = test::tempDir("volume_vdb");
    const std::string claimed = dir + "/huge-claimed.vdb", tiles = dir + "/huge-tiles.vdb";
    writeHugeTiles(claimed, true);
    writeHugeTiles(tiles, false);
    EXPECT_LT(std::filesystem::file_size(claimed), 100000u);
    const long before = maxRssKiB();
    for (const std::string& path : {claimed, tiles}) {
        try {
            readVdbDensity(path);
            ADD_FAILURE() << path << " was read";
        } catch (const Error& e) {
            EXPECT_EQ(e.file(), path);
            EXPECT_NE(e.cause().find("spans 1073741824 voxels, more than 16777216"), std::string::npos) << e.cause();
        }
    }
    // The dense grid would be 4 GiB; the peak grew by far less (OpenVDB's
    // tree of tiles and the plugin; 256 MiB is a wide margin over both).
    // Not under ASan, whose quarantine keeps freed blocks resident.
    if (!test::underAddressSanitizer()) {
        EXPECT_LT(maxRssKiB() - before, 256L * 1024);
    }
    // A lower limit refuses a small grid the same way (the limit is the
    // caller's): the check is a comparison, not a failed allocation.
    DensityGrid small;
    small.size = {4, 4, 4};
    small.boundsMin = {0, 0, 0}, small.boundsMax = {1, 1, 1};
    small.density.assign(64, 0.5f);
    writeVdbDensity(dir + "/small.vdb", small);
    EXPECT_EQ(readVdbDensity(dir + "/small.vdb").density.size(), 64u);
    EXPECT_THROW(readVdbDensity(dir + "/small.vdb", "", 63), Error);
}
