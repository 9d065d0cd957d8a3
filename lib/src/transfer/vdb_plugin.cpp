// libshbake-vdb.so: OpenVDB density grids in and out (vdb_plugin.h).
#include "transfer/vdb_plugin.h"

#include <cmath>
#include <filesystem>
#include <mutex>

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include "shbake/core/error.h"

namespace {

using shbake::DensityGrid;
using shbake::Error;

void initialise() {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

// The grid's index → world map, when it only scales (positive) and
// translates each axis: world = origin + scale ∘ index.
bool axisAligned(const openvdb::math::Transform& transform, openvdb::Vec3d& scale, openvdb::Vec3d& origin) {
    if (!transform.isLinear()) return false;
    origin = transform.indexToWorld(openvdb::Vec3d(0, 0, 0));
    for (int a = 0; a < 3; ++a) {
        openvdb::Vec3d unit(0, 0, 0);
        unit[a] = 1;
        const openvdb::Vec3d d = transform.indexToWorld(unit) - origin;
        for (int b = 0; b < 3; ++b)
            if (b != a && std::abs(d[b]) > 1e-9 * std::abs(d[a])) return false;
        if (!(d[a] > 0)) return false;
        scale[a] = d[a];
    }
    return true;
}

DensityGrid readVdb(const std::string& path, const std::string& gridName, std::uint64_t maxVoxels) {
    initialise();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) throw Error(path, "no such file");
    try {
        openvdb::io::File file(path);
        file.open(false);  // no delayed loading: the file is read now, and closed
        std::string name = gridName;
        if (name.empty()) {
            for (auto it = file.beginName(); it != file.endName(); ++it)
                if (file.readGridMetadata(it.gridName())->isType<openvdb::FloatGrid>()) {
                    name = it.gridName();
                    break;
                }
            if (name.empty()) throw Error(path, "holds no float grid");
        } else if (!file.hasGrid(name)) {
            throw Error(path, "has no grid named '" + name + "'");
        }
        const openvdb::GridBase::Ptr meta = file.readGridMetadata(name);
        if (!meta->isType<openvdb::FloatGrid>()) throw Error(path, "grid '" + name + "' is not a float grid");
        // The claim of the file's own metadata, before the tree is read.
        const auto lo = meta->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MIN);
        const auto hi = meta->getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MAX);
        if (lo && hi) {
            std::uint64_t claim = 1;
            for (int a = 0; a < 3; ++a) claim *= std::uint64_t(std::int64_t(hi->value()[a]) - lo->value()[a] + 1);
            if (claim > maxVoxels)
                throw Error(path, "grid '" + name + "' spans " + std::to_string(claim) + " voxels, more than " +
                                      std::to_string(maxVoxels));
        }
        const openvdb::FloatGrid::Ptr grid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid(name));
        file.close();
        openvdb::Vec3d scale, origin;
        if (!axisAligned(grid->transform(), scale, origin))
            throw Error(path, "grid '" + name + "' is not axis-aligned (its transform rotates, shears or is not linear)");
        const openvdb::CoordBBox box = grid->evalActiveVoxelBoundingBox();
        if (box.empty()) throw Error(path, "grid '" + name + "' has no active voxel");
        const openvdb::Coord dim = box.dim();
        const std::uint64_t voxels = std::uint64_t(dim[0]) * dim[1] * dim[2];
        if (voxels > maxVoxels)
            throw Error(path, "grid '" + name + "' spans " + std::to_string(voxels) + " voxels, more than " +
                                  std::to_string(maxVoxels));
        DensityGrid g;
        g.size = {dim[0], dim[1], dim[2]};
        for (int a = 0; a < 3; ++a) {
            // Voxel centres are at integer index coordinates.
            g.boundsMin[a] = float(origin[a] + scale[a] * (box.min()[a] - 0.5));
            g.boundsMax[a] = float(origin[a] + scale[a] * (box.max()[a] + 0.5));
        }
        g.density.resize(voxels);
        const auto accessor = grid->getConstAccessor();
        std::size_t k = 0;
        for (int z = 0; z < dim[2]; ++z)
            for (int y = 0; y < dim[1]; ++y)
                for (int x = 0; x < dim[0]; ++x) {
                    const float v = accessor.getValue(box.min().offsetBy(x, y, z));
                    if (!std::isfinite(v) || v < 0)
                        throw Error(path, "grid '" + name + "' has density " + std::to_string(v) + " at voxel (" +
                                              std::to_string(box.min()[0] + x) + ", " + std::to_string(box.min()[1] + y) +
                                              ", " + std::to_string(box.min()[2] + z) + "), not a finite value >= 0");
                    g.density[k++] = v;
                }
        return g;
    } catch (const openvdb::Exception& e) {
        throw Error(path, std::string("not a readable OpenVDB file: ") + e.what());
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {
        throw Error(path, std::string("not a readable OpenVDB file: ") + e.what());
    }
}

void writeVdb(const std::string& path, const std::string& tempPath, const DensityGrid& g) {
    initialise();
    try {
        const openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(0.0f);
        grid->setName("density");
        grid->setGridClass(openvdb::GRID_FOG_VOLUME);
        openvdb::Vec3d scale;
        for (int a = 0; a < 3; ++a) scale[a] = (double(g.boundsMax[a]) - g.boundsMin[a]) / g.size[a];
        // Voxel (0, 0, 0)'s centre half a cell inside boundsMin.
        openvdb::math::Transform::Ptr transform = openvdb::math::Transform::createLinearTransform(1.0);
        transform->preScale(scale);
        transform->postTranslate(openvdb::Vec3d(g.boundsMin[0] + 0.5 * scale[0], g.boundsMin[1] + 0.5 * scale[1],
                                                g.boundsMin[2] + 0.5 * scale[2]));
        grid->setTransform(transform);
        auto accessor = grid->getAccessor();
        std::size_t k = 0;
        for (int z = 0; z < g.size[2]; ++z)
            for (int y = 0; y < g.size[1]; ++y)
                for (int x = 0; x < g.size[0]; ++x, ++k)
                    accessor.setValueOn(openvdb::Coord(x, y, z), g.density[k]);  // active even where 0: the box is kept
        openvdb::io::File file(tempPath);
        file.write({grid});
        file.close();
    } catch (const openvdb::Exception& e) {
        throw Error(path, std::string("cannot write the OpenVDB file: ") + e.what());
    }
}

}  // namespace

extern "C" const shbake::detail::VdbPlugin* shbake_vdb_plugin() {
    static const shbake::detail::VdbPlugin plugin{&readVdb, &writeVdb};
    return &plugin;
}
