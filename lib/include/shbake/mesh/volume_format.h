// The volume-grid encoding of the transfer format (transfer_format.h,
// schema "shbake-prt/N"): transfer at the points of a 3-D grid, as
// `shbake volume` writes it and a runtime uploads it as 3-D textures.
//
// Two files: GRID.json, the header (this format's metadata: schema,
// encoding, what the numbers are, the grid's size and bounds, the SH
// conventions, the data layout), and GRID.bin beside it (the header's
// data.uri), the raw data:
//  - grid: size (nx, ny, nz), world-frame bounds [min, max], cell-centred:
//    point (i, j, k) is at min + (max − min) ∘ ((i, j, k) + ½) / size, so a
//    3-D texture's coordinate for world point p is (p − min) / (max − min)
//    and the hardware's trilinear filter interpolates between the points;
//  - values: V per point (valuesPerPoint: n² for a matrix, 3n² for a
//    matrix per colour channel (channel-major: red's n², green's, blue's),
//    n for a vector, n = (lmax+1)²), packed as K = ⌈V/4⌉ RGBA 3-D textures: texture t holds
//    values 4t … 4t+3 of every point (zero past V), texels x fastest, then
//    y, then z: byte offset of point (i, j, k) in texture t is
//    ((t·nz + k)·ny + j)·nx + i texels of 4 values, little-endian float32,
//    or with precision "half" IEEE 754 binary16 (GL_RGBA16F / GL_RGBA32F);
//  - flags: after the textures, one byte per point in the same order
//    (a GL_R8UI texture): bit 0 valid (the point's own rays), bit 1 filled
//    (inside geometry: the value was filled from valid neighbours), bits
//    2–7: the segment to the neighbour at +x, −x, +y, −y, +z, −z is clear
//    of geometry (0 at the grid's faces). A runtime drops corners whose
//    segment is blocked to keep light from leaking through walls.
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/core/math.h"

namespace shbake {

inline constexpr const char* kVolumeGridEncoding = "volume-grid";

// Flag bits of a grid point.
enum VolumeFlag : std::uint8_t {
    kVolumeValid = 1u << 0,
    kVolumeFilled = 1u << 1,
    kVolumeClearPosX = 1u << 2,  // then −x, +y, −y, +z, −z: kVolumeClearPosX << (2·axis + (negative ? 1 : 0))
};
constexpr std::uint8_t volumeClearBit(int axis, bool negative) {
    return std::uint8_t(kVolumeClearPosX << (2 * axis + (negative ? 1 : 0)));
}

// The most grid points a header or a --grid may claim (checked before
// anything is allocated).
inline constexpr std::uint64_t kMaxVolumePoints = std::uint64_t(1) << 24;

struct VolumeLayout {
    std::array<int, 3> size{0, 0, 0};
    Float3 boundsMin{0, 0, 0}, boundsMax{0, 0, 0};
    int lmax = 2;
    int valuesPerPoint = 0;
    bool half = false;
    std::string quantity;  // what the values are (a line of prose, also in the header)
    std::uint64_t points() const { return std::uint64_t(size[0]) * size[1] * size[2]; }
    int textures() const { return (valuesPerPoint + 3) / 4; }
    int bytesPerValue() const { return half ? 2 : 4; }
    std::uint64_t textureBytes() const { return points() * 4 * bytesPerValue(); }
    std::uint64_t flagsOffset() const { return textureBytes() * textures(); }
    std::uint64_t byteLength() const { return flagsOffset() + points(); }
    // The world position of point (i, j, k).
    Float3 point(int i, int j, int k) const;
};

// The grid size "NxNxN" (each 1 … 4096, at most kMaxVolumePoints points).
// Throws Error("", cause).
std::array<int, 3> parseGridSize(const std::string& text);
// Throws Error(path, …) unless each bound is finite and max > min on every axis.
void checkVolumeBounds(const std::string& path, const Float3& boundsMin, const Float3& boundsMax);

// The header: schema, encoding, the grid, the SH conventions and the data
// layout, with data.uri = `binName`. The bake's settings are the caller's to add.
nlohmann::json volumeFormatMetadata(const VolumeLayout& layout, const std::string& binName);
// The data file's bytes: values[p·V + v] (p = (k·ny + j)·nx + i), flags[p].
std::string encodeVolumeGrid(const VolumeLayout& layout, std::span<const float> values,
                             std::span<const std::uint8_t> flags);
// The layout a header declares. Throws Error(path, …) on a header of another
// schema or encoding, a later schema version, or a malformed or absurd grid.
VolumeLayout volumeLayoutOf(const nlohmann::json& header, const std::string& path);
// The header's JSON text parsed and checked (volumeLayoutOf). Throws Error(path, …).
VolumeLayout parseVolumeHeader(const std::string& text, const std::string& path, nlohmann::json* header = nullptr);
// A grid file read back: the header at `path` and its data file.
struct VolumeGridData {
    VolumeLayout layout;
    nlohmann::json header;
    std::vector<float> values;         // points × valuesPerPoint
    std::vector<std::uint8_t> flags;   // points
};
// Throws Error(file, cause) when either file is missing, malformed, or the
// data's size is not the header's.
VolumeGridData readVolumeGrid(const std::string& path);

// The values at world point p, as a runtime should interpolate them: the
// trilinear weights of the 8 points around p (p clamped to the box of the
// grid's points), keeping only the corners connected to the nearest corner
// (the largest weight; ties: the lowest index) through clear segments
// between corners of the cell (flags bits 2–7), and among those the valid
// ones when there is any (filled corners are guesses); the kept weights are
// renormalised. So light does not leak through a wall between two points.
std::vector<double> sampleVolumeGrid(const VolumeGridData& grid, const Float3& p);
// The kept corners of sampleVolumeGrid at p and their renormalised weights
// (corner order), which blend the values there.
struct VolumeGridWeights {
    int count = 0;
    std::uint64_t index[8];
    double weight[8];
};
VolumeGridWeights volumeGridWeights(const VolumeGridData& grid, const Float3& p);
// The incident radiance's coefficients at p of a matrix grid (valuesPerPoint
// n², or 3n²: channel c's own matrix): L'_c(p) = M_c(p) L_c per colour
// channel, M(p) = sampleVolumeGrid, `lighting`
// n RGB radiance coefficients. Throws Error("", …) on a vector grid or
// another n.
std::vector<std::array<double, 3>> incidentRadianceAt(const VolumeGridData& grid,
                                                      const std::vector<std::array<double, 3>>& lighting, const Float3& p);

}  // namespace shbake
