#include "shbake/mesh/volume_format.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <Imath/half.h>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"
#include "shbake/mesh/transfer_format.h"

namespace shbake {

using nlohmann::json;

Float3 VolumeLayout::point(int i, int j, int k) const {
    const int c[3] = {i, j, k};
    Float3 p;
    for (int a = 0; a < 3; ++a)
        p[a] = float(double(boundsMin[a]) + (double(boundsMax[a]) - boundsMin[a]) * (c[a] + 0.5) / size[a]);
    return p;
}

std::array<int, 3> parseGridSize(const std::string& text) {
    std::array<int, 3> s{0, 0, 0};
    char extra;
    if (std::sscanf(text.c_str(), "%dx%dx%d%c", &s[0], &s[1], &s[2], &extra) != 3)
        throw Error("", "takes NXxNYxNZ (e.g. 32x32x32), not '" + text + "'");
    for (int a = 0; a < 3; ++a)
        if (s[a] < 1 || s[a] > 4096) throw Error("", "each size is 1 to 4096, not " + std::to_string(s[a]));
    const std::uint64_t points = std::uint64_t(s[0]) * s[1] * s[2];
    if (points > kMaxVolumePoints)
        throw Error("", text + " is " + std::to_string(points) + " points, more than the " + std::to_string(kMaxVolumePoints) +
                            " a grid may have");
    return s;
}

void checkVolumeBounds(const std::string& path, const Float3& lo, const Float3& hi) {
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(lo[a]) || !std::isfinite(hi[a])) throw Error(path, "the grid's bounds are not finite");
        if (!(hi[a] > lo[a]))
            throw Error(path, std::string("the grid's bounds have zero volume: ") + "xyz"[a] + " from " +
                                  std::to_string(lo[a]) + " to " + std::to_string(hi[a]));
    }
}

json volumeFormatMetadata(const VolumeLayout& layout, const std::string& binName) {
    const int n = shCount(layout.lmax), V = layout.valuesPerPoint, K = layout.textures();
    json j;
    j["schema"] = kTransferSchema;
    j["encoding"] = kVolumeGridEncoding;
    j["quantity"] = layout.quantity;
    j["basis"] = "real orthonormal SH, polynomials in (x, y, z), polar axis +Z";
    j["phase"] = "no Condon-Shortley phase";
    j["indexing"] = "i = l*(l+1)+m";
    j["frame"] = "glTF world: right-handed, +Y up";
    j["lmax"] = layout.lmax;
    j["coefficients"] = n;
    j["valuesPerPoint"] = V;
    j["grid"] = {
        {"size", {layout.size[0], layout.size[1], layout.size[2]}},
        {"boundsMin", {layout.boundsMin[0], layout.boundsMin[1], layout.boundsMin[2]}},
        {"boundsMax", {layout.boundsMax[0], layout.boundsMax[1], layout.boundsMax[2]}},
        {"samples", "cell-centred: point (i, j, k) at boundsMin + (boundsMax - boundsMin) * ((i, j, k) + 0.5) / size; "
                    "3-D texture coordinate of world point p: (p - boundsMin) / (boundsMax - boundsMin)"},
        {"order", "x fastest, then y, then z: point index p = (k * ny + j) * nx + i"},
    };
    j["data"] = {
        {"uri", binName},
        {"byteLength", layout.byteLength()},
        {"precision", layout.half ? "half" : "float"},
        {"textures",
         {{"count", K},
          {"format", layout.half ? "RGBA16F (IEEE 754 binary16, little-endian)" : "RGBA32F (IEEE 754 binary32, little-endian)"},
          {"byteOffset", 0},
          {"byteStride", layout.textureBytes()},
          {"packing", "texture t holds values 4t..4t+3 of every point (zero past valuesPerPoint), texels in point order"}}},
        {"flags",
         {{"byteOffset", layout.flagsOffset()},
          {"format", "R8UI, one byte per point in point order"},
          {"bits", "1: valid (the point's own rays); 2: filled from valid neighbours (the point is inside geometry); "
                   "4, 8, 16, 32, 64, 128: the segment to the neighbour at +x, -x, +y, -y, +z, -z is clear of geometry"}}},
    };
    return j;
}

std::string encodeVolumeGrid(const VolumeLayout& layout, std::span<const float> values, std::span<const std::uint8_t> flags) {
    const std::uint64_t P = layout.points();
    const int V = layout.valuesPerPoint, K = layout.textures(), b = layout.bytesPerValue();
    std::string out(layout.byteLength(), '\0');
    for (int t = 0; t < K; ++t)
        for (std::uint64_t p = 0; p < P; ++p)
            for (int e = 0; e < 4; ++e) {
                const int v = 4 * t + e;
                const float x = v < V ? values[p * V + v] : 0.0f;
                char* dst = &out[t * layout.textureBytes() + (p * 4 + e) * b];
                if (layout.half) {
                    const unsigned short bits = Imath::half(x).bits();
                    std::memcpy(dst, &bits, 2);
                } else {
                    std::memcpy(dst, &x, 4);
                }
            }
    std::memcpy(&out[layout.flagsOffset()], flags.data(), P);
    return out;
}

namespace {

json::const_reference member(const json& j, const char* name, const std::string& path) {
    const auto it = j.find(name);
    if (it == j.end()) throw Error(path, std::string("the volume grid's header has no \"") + name + "\"");
    return *it;
}

Float3 triple(const json& j, const char* name, const std::string& path) {
    const json& a = member(j, name, path);
    if (!a.is_array() || a.size() != 3 || !a[0].is_number() || !a[1].is_number() || !a[2].is_number())
        throw Error(path, std::string("the volume grid's \"") + name + "\" is not three numbers");
    return {a[0].get<float>(), a[1].get<float>(), a[2].get<float>()};
}

std::string readAll(const std::string& path, std::uint64_t limit) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) throw Error(path, ec.message());
    if (size > limit) throw Error(path, "larger than the " + std::to_string(limit) + " bytes expected");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open for reading");
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

}  // namespace

VolumeLayout volumeLayoutOf(const json& header, const std::string& path) {
    if (!header.is_object()) throw Error(path, "not a volume grid header (a JSON object)");
    const int version = schemaVersion(header);
    if (version == 0) throw Error(path, std::string("not a shbake volume grid: no \"schema\": \"") + kTransferSchema + "\"");
    if (version > kTransferSchemaVersion)
        throw Error(path, "the grid is in schema shbake-prt/" + std::to_string(version) + "; this shbake reads up to " +
                              kTransferSchema);
    if (transferEncoding(header) != kVolumeGridEncoding)
        throw Error(path, "the encoding \"" + transferEncoding(header) + "\" is not " + kVolumeGridEncoding);
    VolumeLayout layout;
    const json& lmax = member(header, "lmax", path);
    if (!lmax.is_number_integer() || lmax.get<int>() < 0 || lmax.get<int>() > kMaxLmax)
        throw Error(path, "the volume grid has no valid lmax");
    layout.lmax = lmax.get<int>();
    const int n = shCount(layout.lmax);
    const json& V = member(header, "valuesPerPoint", path);
    if (!V.is_number_integer() || (V.get<int>() != n && V.get<int>() != n * n && V.get<int>() != 3 * n * n))
        throw Error(path, "valuesPerPoint is neither (lmax+1)^2, its square nor 3 times its square");
    layout.valuesPerPoint = V.get<int>();
    if (const auto q = header.find("quantity"); q != header.end() && q->is_string()) layout.quantity = *q;
    const json& grid = member(header, "grid", path);
    const json& size = member(grid, "size", path);
    if (!size.is_array() || size.size() != 3) throw Error(path, "the grid's size is not three integers");
    std::uint64_t points = 1;
    for (int a = 0; a < 3; ++a) {
        if (!size[a].is_number_integer() || size[a].get<std::int64_t>() < 1 || size[a].get<std::int64_t>() > 4096)
            throw Error(path, "the grid's size is not three integers from 1 to 4096");
        layout.size[a] = size[a].get<int>();
        points *= std::uint64_t(layout.size[a]);
    }
    if (points > kMaxVolumePoints)
        throw Error(path, "the grid claims " + std::to_string(points) + " points, more than " + std::to_string(kMaxVolumePoints));
    layout.boundsMin = triple(grid, "boundsMin", path);
    layout.boundsMax = triple(grid, "boundsMax", path);
    checkVolumeBounds(path, layout.boundsMin, layout.boundsMax);
    const json& data = member(header, "data", path);
    const json& precision = member(data, "precision", path);
    if (precision != "half" && precision != "float") throw Error(path, "the data's precision is neither \"half\" nor \"float\"");
    layout.half = precision == "half";
    const json& uri = member(data, "uri", path);
    if (!uri.is_string()) throw Error(path, "the data's uri is not a string");
    return layout;
}

VolumeLayout parseVolumeHeader(const std::string& text, const std::string& path, json* out) {
    json header = json::parse(text, nullptr, false);
    if (header.is_discarded()) throw Error(path, "not JSON");
    const VolumeLayout layout = volumeLayoutOf(header, path);
    if (out) *out = std::move(header);
    return layout;
}

VolumeGridData readVolumeGrid(const std::string& path) {
    VolumeGridData g;
    g.layout = parseVolumeHeader(readAll(path, 1u << 20), path, &g.header);
    const std::string uri = g.header["data"]["uri"].get<std::string>();
    // The data file is beside the header: a bare file name, never a path elsewhere.
    if (uri.empty() || uri.find('/') != std::string::npos || uri == "." || uri == "..")
        throw Error(path, "the data's uri must be a file name beside the header, not '" + uri + "'");
    const std::string bin = (std::filesystem::path(path).parent_path() / uri).string();
    const std::string bytes = readAll(bin, g.layout.byteLength());
    if (bytes.size() != g.layout.byteLength())
        throw Error(bin, "holds " + std::to_string(bytes.size()) + " bytes; the header says " +
                             std::to_string(g.layout.byteLength()));
    const VolumeLayout& L = g.layout;
    const std::uint64_t P = L.points();
    const int V = L.valuesPerPoint;
    g.values.resize(P * V);
    for (int t = 0; t < L.textures(); ++t)
        for (std::uint64_t p = 0; p < P; ++p)
            for (int e = 0; e < 4 && 4 * t + e < V; ++e) {
                const char* src = &bytes[t * L.textureBytes() + (p * 4 + e) * L.bytesPerValue()];
                float x;
                if (L.half) {
                    unsigned short bits;
                    std::memcpy(&bits, src, 2);
                    Imath::half h;
                    h.setBits(bits);
                    x = float(h);
                } else {
                    std::memcpy(&x, src, 4);
                }
                g.values[p * V + 4 * t + e] = x;
            }
    g.flags.assign(bytes.begin() + std::ptrdiff_t(L.flagsOffset()), bytes.end());
    return g;
}

VolumeGridWeights volumeGridWeights(const VolumeGridData& g, const Float3& p) {
    const VolumeLayout& L = g.layout;
    int i0[3];
    double f[3];
    for (int a = 0; a < 3; ++a) {
        const double x = (double(p[a]) - L.boundsMin[a]) / (double(L.boundsMax[a]) - L.boundsMin[a]) * L.size[a] - 0.5;
        const double c = std::clamp(std::isfinite(x) ? x : 0.0, 0.0, double(L.size[a] - 1));
        i0[a] = std::min(int(c), std::max(L.size[a] - 2, 0));
        f[a] = L.size[a] == 1 ? 0.0 : c - i0[a];
    }
    // Corner c (bit a: +1 along axis a), its point index and weight.
    std::uint64_t index[8];
    double weight[8];
    int nearest = 0;
    for (int c = 0; c < 8; ++c) {
        int q[3];
        weight[c] = 1;
        for (int a = 0; a < 3; ++a) {
            const int b = (c >> a) & 1;
            q[a] = std::min(i0[a] + b, L.size[a] - 1);
            weight[c] *= b ? f[a] : 1 - f[a];
        }
        index[c] = (std::uint64_t(q[2]) * L.size[1] + q[1]) * L.size[0] + q[0];
        if (weight[c] > weight[nearest]) nearest = c;
    }
    // Corners reached from the nearest through clear cell edges.
    bool reached[8] = {};
    reached[nearest] = true;
    for (bool grew = true; grew;) {
        grew = false;
        for (int c = 0; c < 8; ++c) {
            if (!reached[c]) continue;
            for (int a = 0; a < 3; ++a) {
                const int d = c ^ (1 << a);
                if (reached[d]) continue;
                const int lo = ((c >> a) & 1) ? d : c;  // the corner on the −a side
                // The same point (a grid of one point along a), or a clear segment.
                if (index[d] == index[c] || (g.flags[index[lo]] & volumeClearBit(a, false))) reached[d] = grew = true;
            }
        }
    }
    bool anyValid = false;
    for (int c = 0; c < 8; ++c) anyValid |= reached[c] && weight[c] > 0 && (g.flags[index[c]] & kVolumeValid);
    const auto kept = [&](int c) { return reached[c] && weight[c] > 0 && (!anyValid || (g.flags[index[c]] & kVolumeValid)); };
    // > 0: the nearest corner's weight is at least 1/8, and a valid kept corner has weight > 0.
    double total = 0;
    for (int c = 0; c < 8; ++c)
        if (kept(c)) total += weight[c];
    VolumeGridWeights out;
    for (int c = 0; c < 8; ++c) {
        if (!kept(c)) continue;
        out.index[out.count] = index[c];
        out.weight[out.count++] = weight[c] / total;
    }
    return out;
}

std::vector<double> sampleVolumeGrid(const VolumeGridData& g, const Float3& p) {
    const VolumeGridWeights w = volumeGridWeights(g, p);
    const int V = g.layout.valuesPerPoint;
    std::vector<double> out(V, 0.0);
    for (int k = 0; k < w.count; ++k)
        for (int e = 0; e < V; ++e) out[e] += w.weight[k] * g.values[w.index[k] * V + e];
    return out;
}

std::vector<std::array<double, 3>> incidentRadianceAt(const VolumeGridData& g, const std::vector<std::array<double, 3>>& lighting,
                                                      const Float3& p) {
    const int n = shCount(g.layout.lmax), V = g.layout.valuesPerPoint;
    if (V != n * n && V != 3 * n * n) throw Error("", "the grid holds vectors, not incident radiance matrices");
    if (int(lighting.size()) != n)
        throw Error("", "the lighting has " + std::to_string(lighting.size()) + " coefficients; the grid's lmax " +
                            std::to_string(g.layout.lmax) + " needs " + std::to_string(n));
    const std::vector<double> m = sampleVolumeGrid(g, p);
    const std::size_t nn = std::size_t(n) * n;
    std::vector<std::array<double, 3>> out(n, {0, 0, 0});
    for (int c = 0; c < 3; ++c) {
        const double* mc = &m[V == n * n ? 0 : c * nn];  // one matrix, or channel c's
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) out[i][c] += mc[i * n + j] * lighting[j][c];
    }
    return out;
}

}  // namespace shbake
