// An EXT_meshopt_compression GLB built with libmeshoptimizer's encoders, for
// the meshopt tests, the bad-input corpus and the glTF fuzzer's seeds: a
// sphere whose positions (FLOAT, filter NONE), normals (BYTE normalised,
// filter OCTAHEDRAL, KHR_mesh_quantization), one VEC4 FLOAT custom attribute _CUSTOM
// and triangles (mode TRIANGLES) are compressed into buffers[0] (the BIN
// chunk), decoding into buffers[1], a fallback buffer without data. A second
// primitive draws the same vertices through indices of mode INDICES.
// Header-only; independent of libshbake.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

#include "fixtures.h"

namespace shbake::fixtures {

struct MeshoptGlb {
    nlohmann::json doc;
    std::string bin;  // buffers[0]: the compressed streams
    // What was encoded: positions and _CUSTOM decode exactly, the
    // normals to within the octahedral filter's 8 bits.
    std::vector<float> positions, normals, custom;  // 3, 3 and 4 per vertex
    std::vector<std::uint16_t> triangles;
};

// The GLB of `doc` and `bin`.
inline std::string glbBytes(const nlohmann::json& doc, const std::string& bin) {
    std::string text = doc.dump();
    while (text.size() % 4) text += ' ';
    std::string b = bin;
    while (b.size() % 4) b += '\0';
    std::string out;
    auto u32 = [&](std::uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
    u32(0x46546C67), u32(2), u32(std::uint32_t(12 + 8 + text.size() + (b.empty() ? 0 : 8 + b.size())));
    u32(std::uint32_t(text.size())), u32(0x4E4F534A);
    out += text;
    if (!b.empty()) u32(std::uint32_t(b.size())), u32(0x004E4942), out += b;
    return out;
}

inline MeshoptGlb meshoptSphere(int stacks = 6, int slices = 8) {
    using nlohmann::json;
    const SphereMesh s = uvSphere(0, 0, 0, 1, stacks, slices);
    MeshoptGlb m;
    const std::size_t n = s.positions.size();
    for (const auto& p : s.positions) m.positions.insert(m.positions.end(), p.begin(), p.end());
    for (std::uint32_t t : s.triangles) m.triangles.push_back(std::uint16_t(t));
    std::vector<float> normal4(4 * n);
    for (std::size_t v = 0; v < n; ++v) {
        for (int c = 0; c < 3; ++c) normal4[4 * v + c] = s.normals[v][c];
        normal4[4 * v + 3] = 0;
        for (int c = 0; c < 4; ++c) m.custom.push_back(0.25f * float(c + 1) * (s.positions[v][1] + 2));
    }
    std::vector<std::int8_t> octahedral(4 * n);
    meshopt_encodeFilterOct(octahedral.data(), n, 4, 8, normal4.data());
    for (std::size_t v = 0; v < n; ++v)
        for (int c = 0; c < 3; ++c) m.normals.push_back(normal4[4 * v + c]);

    json views = json::array();
    std::size_t fallback = 0;
    auto add = [&](const std::vector<unsigned char>& packed, std::size_t count, std::size_t stride, const char* mode,
                   const char* filter, int target) {
        while (m.bin.size() % 4) m.bin += '\0';
        json ext = {{"buffer", 0}, {"byteOffset", m.bin.size()}, {"byteLength", packed.size()},
                    {"byteStride", stride}, {"count", count}, {"mode", mode}};
        if (filter) ext["filter"] = filter;
        m.bin.append(reinterpret_cast<const char*>(packed.data()), packed.size());
        json view = {{"buffer", 1}, {"byteOffset", fallback}, {"byteLength", count * stride}, {"target", target},
                     {"extensions", {{"EXT_meshopt_compression", ext}}}};
        if (target == 34962) view["byteStride"] = stride;
        fallback += (count * stride + 3) / 4 * 4;
        views.push_back(view);
    };
    auto vertices = [&](const void* data, std::size_t stride, const char* filter) {
        std::vector<unsigned char> packed(meshopt_encodeVertexBufferBound(n, stride));
        packed.resize(meshopt_encodeVertexBuffer(packed.data(), packed.size(), data, n, stride));
        add(packed, n, stride, "ATTRIBUTES", filter, 34962);
    };
    const std::vector<float>& positions = m.positions;
    vertices(positions.data(), 12, nullptr);
    vertices(octahedral.data(), 4, "OCTAHEDRAL");
    vertices(m.custom.data(), 16, nullptr);
    std::vector<unsigned char> packed(meshopt_encodeIndexBufferBound(m.triangles.size(), n));
    packed.resize(meshopt_encodeIndexBuffer(packed.data(), packed.size(), m.triangles.data(), m.triangles.size()));
    add(packed, m.triangles.size(), 2, "TRIANGLES", nullptr, 34963);
    packed.assign(meshopt_encodeIndexSequenceBound(m.triangles.size(), n), 0);
    packed.resize(meshopt_encodeIndexSequence(packed.data(), packed.size(), m.triangles.data(), m.triangles.size()));
    add(packed, m.triangles.size(), 2, "INDICES", nullptr, 34963);

    double lo[3] = {1e30, 1e30, 1e30}, hi[3] = {-1e30, -1e30, -1e30};
    for (std::size_t v = 0; v < n; ++v)
        for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], double(positions[3 * v + c])), hi[c] = std::max(hi[c], double(positions[3 * v + c]));
    const json attributes = {{"POSITION", 0}, {"NORMAL", 1}, {"_CUSTOM", 2}};
    m.doc = {{"asset", {{"version", "2.0"}}},
             {"extensionsUsed", {"EXT_meshopt_compression", "KHR_mesh_quantization"}},
             {"extensionsRequired", {"EXT_meshopt_compression", "KHR_mesh_quantization"}},
             {"scene", 0},
             {"scenes", {{{"nodes", {0}}}}},
             {"nodes", {{{"mesh", 0}}}},
             {"meshes", {{{"primitives", {{{"attributes", attributes}, {"indices", 3}},
                                          {{"attributes", attributes}, {"indices", 4}}}}}}},
             {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", n}, {"type", "VEC3"},
                             {"min", {lo[0], lo[1], lo[2]}}, {"max", {hi[0], hi[1], hi[2]}}},
                            {{"bufferView", 1}, {"componentType", 5120}, {"normalized", true}, {"count", n}, {"type", "VEC3"}},
                            {{"bufferView", 2}, {"componentType", 5126}, {"count", n}, {"type", "VEC4"}},
                            {{"bufferView", 3}, {"componentType", 5123}, {"count", m.triangles.size()}, {"type", "SCALAR"}},
                            {{"bufferView", 4}, {"componentType", 5123}, {"count", m.triangles.size()}, {"type", "SCALAR"}}}},
             {"bufferViews", views}};
    while (m.bin.size() % 4) m.bin += '\0';
    m.doc["buffers"] = {{{"byteLength", m.bin.size()}},
                        {{"byteLength", fallback}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}};
    return m;
}

}  // namespace shbake::fixtures
