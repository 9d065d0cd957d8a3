// fuzz_make_seeds DIR: writes the seed corpora of the harnesses into
// DIR/probe, DIR/gltf, DIR/shjson and DIR/vdb (fuzz/corpus/ holds the committed
// output). Seeds are small valid files covering each reader's branches: every
// OpenEXR compression, tiles, RGBA and luminance-only images, HDR, 8- and
// 16-bit PNG, JPEG, a cube cross; glTF with embedded and GLB buffers,
// strips, sparse accessors, KHR_mesh_quantization, a texture, instancing,
// Draco meshes from both of Draco's mesh encoders, an EXT_meshopt_compression
// mesh and glossy transfer matrices (the "glossy-matrices" encoding, mono
// float32 and interreflected RGB binary16); OpenVDB fog volumes as
// `volume --density` reads them (the library's own writer). Small seeds keep
// libFuzzer's mutations dense.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/triangle_soup_mesh_builder.h>
#include <nlohmann/json.hpp>
#include <OpenImageIO/imageio.h>

#include "../tests/fixtures.h"
#include "../tests/meshopt_fixture.h"
#include "shbake/lighting/coefficients.h"
#include "shbake/mesh/gltf.h"
#include "shbake/mesh/transfer_format.h"
#include "shbake/mesh/volume_format.h"
#include "shbake/transfer/brdf.h"
#include "shbake/transfer/volume.h"

namespace fs = std::filesystem;
using nlohmann::json;
using Bytes = std::string;

namespace {

void save(const fs::path& path, const Bytes& data) {
    std::ofstream out(path, std::ios::binary);
    out.write(data.data(), std::streamsize(data.size()));
    if (!out) throw std::runtime_error("cannot write " + path.string());
}

Bytes slurp(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void append(Bytes& b, const void* p, size_t n) { b.append(static_cast<const char*>(p), n); }

// ---- images

void image(const fs::path& path, int w, int h, int channels, OIIO::TypeDesc type, const std::string& compression = "",
           int tile = 0, std::vector<std::string> names = {}) {
    std::vector<float> px(size_t(w) * h * channels);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < channels; ++c) px[(size_t(y) * w + x) * channels + c] = 0.1f + 0.8f * x / w + 0.05f * y + 0.1f * c;
    auto out = OIIO::ImageOutput::create(path.string());
    OIIO::ImageSpec spec(w, h, channels, type);
    if (!names.empty()) spec.channelnames = names;
    if (!compression.empty()) spec.attribute("compression", compression);
    if (tile) spec.tile_width = spec.tile_height = tile;
    spec.attribute("DateTime", "");
    if (!out || !out->open(path.string(), spec) || !out->write_image(OIIO::TypeFloat, px.data()) || !out->close())
        throw std::runtime_error("cannot write " + path.string());
}

// ---- glTF

Bytes glb(const json& doc, Bytes bin) {
    std::string text = doc.dump();
    text.resize((text.size() + 3) / 4 * 4, ' ');
    bin.resize((bin.size() + 3) / 4 * 4, '\0');
    Bytes out;
    const uint32_t header[5] = {0x46546C67, 2, uint32_t(12 + 8 + text.size() + 8 + bin.size()), uint32_t(text.size()), 0x4E4F534A};
    append(out, header, sizeof header);
    out += text;
    const uint32_t binHeader[2] = {uint32_t(bin.size()), 0x004E4942};
    append(out, binHeader, sizeof binHeader);
    return out + bin;
}

Bytes embedded(json doc, const Bytes& bin) {
    doc["buffers"] = {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + shbake::fixtures::base64(bin)}}};
    return doc.dump();
}

json asset() { return {{"version", "2.0"}, {"generator", "shbake fuzz seeds"}}; }

// A tetrahedron: POSITION, NORMAL, TEXCOORD_0 and UNSIGNED_SHORT indices.
struct Tetra {
    json doc;
    Bytes bin;
};

Tetra tetrahedron() {
    Tetra t;
    const float p[4][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
    const float uv[4][2] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
    const uint16_t tri[12] = {0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2};
    append(t.bin, p, sizeof p);
    for (const auto& v : p) {
        const float s = 1 / std::sqrt(3.0f), n[3] = {v[0] * s, v[1] * s, v[2] * s};
        append(t.bin, n, sizeof n);
    }
    append(t.bin, uv, sizeof uv);
    append(t.bin, tri, sizeof tri);
    t.doc = {{"asset", asset()},
             {"bufferViews",
              {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
               {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 48}},
               {{"buffer", 0}, {"byteOffset", 96}, {"byteLength", 32}},
               {{"buffer", 0}, {"byteOffset", 128}, {"byteLength", 24}}}},
             {"accessors",
              {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}, {"min", {-1, -1, -1}}, {"max", {1, 1, 1}}},
               {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}},
               {{"bufferView", 2}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}},
               {{"bufferView", 3}, {"componentType", 5123}, {"count", 12}, {"type", "SCALAR"}}}},
             {"meshes",
              {{{"name", "tetrahedron"},
                {"primitives", {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 2}}}, {"indices", 3}}}}}}},
             {"nodes", {{{"name", "tetrahedron"}, {"mesh", 0}}}},
             {"scenes", {{{"nodes", {0}}}}},
             {"scene", 0}};
    return t;
}

// An icosahedron through Draco's mesh encoder, as a GLB with
// KHR_draco_mesh_compression (indices, POSITION and NORMAL decoded from the
// one stream).
Bytes dracoGlb(int method) {
    const double g = (1 + std::sqrt(5.0)) / 2;
    const float v[12][3] = {{-1, float(g), 0}, {1, float(g), 0}, {-1, float(-g), 0}, {1, float(-g), 0},
                            {0, -1, float(g)}, {0, 1, float(g)}, {0, -1, float(-g)}, {0, 1, float(-g)},
                            {float(g), 0, -1}, {float(g), 0, 1}, {float(-g), 0, -1}, {float(-g), 0, 1}};
    const int f[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                          {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                          {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    draco::TriangleSoupMeshBuilder builder;
    builder.Start(20);
    const int pos = builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
    const int nrm = builder.AddAttribute(draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32);
    float normals[12][3];
    for (int i = 0; i < 12; ++i) {
        const float len = std::sqrt(v[i][0] * v[i][0] + v[i][1] * v[i][1] + v[i][2] * v[i][2]);
        for (int c = 0; c < 3; ++c) normals[i][c] = v[i][c] / len;
    }
    for (int i = 0; i < 20; ++i) {
        builder.SetAttributeValuesForFace(pos, draco::FaceIndex(i), v[f[i][0]], v[f[i][1]], v[f[i][2]]);
        builder.SetAttributeValuesForFace(nrm, draco::FaceIndex(i), normals[f[i][0]], normals[f[i][1]], normals[f[i][2]]);
    }
    std::unique_ptr<draco::Mesh> mesh = builder.Finalize();
    draco::Encoder encoder;
    encoder.SetEncodingMethod(method);
    encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 12);
    encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, 8);
    draco::EncoderBuffer buffer;
    if (!encoder.EncodeMeshToBuffer(*mesh, &buffer).ok()) throw std::runtime_error("Draco encoding failed");
    const Bytes stream(buffer.data(), buffer.size());

    // The counts and attribute ids the accessors must state: the decoder's.
    draco::DecoderBuffer in;
    in.Init(stream.data(), stream.size());
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&in);
    if (!decoded.ok()) throw std::runtime_error("Draco decoding failed");
    const draco::Mesh& m = *decoded.value();
    const int posId = m.GetNamedAttribute(draco::GeometryAttribute::POSITION)->unique_id();
    const int nrmId = m.GetNamedAttribute(draco::GeometryAttribute::NORMAL)->unique_id();
    const json doc = {
        {"asset", asset()},
        {"extensionsUsed", {"KHR_draco_mesh_compression"}},
        {"extensionsRequired", {"KHR_draco_mesh_compression"}},
        {"buffers", {{{"byteLength", (stream.size() + 3) / 4 * 4}}}},
        {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", stream.size()}}}},
        {"accessors",
         {{{"componentType", 5123}, {"count", 3 * m.num_faces()}, {"type", "SCALAR"}},
          {{"componentType", 5126}, {"count", m.num_points()}, {"type", "VEC3"}, {"min", {-g, -g, -g}}, {"max", {g, g, g}}},
          {{"componentType", 5126}, {"count", m.num_points()}, {"type", "VEC3"}}}},
        {"meshes",
         {{{"primitives",
            {{{"attributes", {{"POSITION", 1}, {"NORMAL", 2}}},
              {"indices", 0},
              {"extensions",
               {{"KHR_draco_mesh_compression", {{"bufferView", 0}, {"attributes", {{"POSITION", posId}, {"NORMAL", nrmId}}}}}}}}}}}}},
        {"nodes", {{{"mesh", 0}}}},
        {"scenes", {{{"nodes", {0}}}}},
        {"scene", 0}};
    return glb(doc, stream);
}

// ---- SH coefficient files

Bytes shJson(int lmax, shbake::Quantity q, bool rotated) {
    shbake::SHCoefficients sh;
    sh.lmax = lmax;
    sh.quantity = q;
    for (int i = 0; i < (lmax + 1) * (lmax + 1); ++i) sh.rgb.push_back({1.0 / (i + 1), 0.5 / (i + 1), -0.25 / (i + 1)});
    sh.rgb[0] = {3, 2, 1};
    if (rotated) sh.rotation = shbake::Rotation{30, 10, 5}.matrix();
    return shbake::toJson(sh, shbake::minIrradiance(sh, 256));
}

// The tetrahedron `gltf` (a file) with glossy transfer matrices at lmax 1,
// written by the glTF writer as `prt --brdf phong=32` writes them (the
// format's metadata, a Phong BRDF's lobes, the matrices as an added buffer).
// The matrices are I minus a vertex-dependent term, not a bake (the
// tetrahedron is convex): what the seed covers is the encoding.
void glossySeed(const fs::path& gltf, const fs::path& out, int channels, bool half) {
    const shbake::GltfDocument doc(gltf.string(), {});
    const shbake::GlossyLayout layout{1, false, half, channels};
    const int n = layout.coefficients();
    std::vector<float> m(4 * layout.valuesPerVertex());
    for (size_t v = 0; v < 4; ++v)
        for (int c = 0; c < channels; ++c)
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j)
                    m[((v * channels + c) * n + i) * n + j] = float(i == j) - 0.05f * float((v + 1) * (c + 1)) / float(1 + i + j);
    json conventions = shbake::glossyFormatMetadata(layout);
    conventions["mode"] = channels == 3 ? "interreflected" : "shadowed";
    json lobes = json::array();
    for (const shbake::BrdfLobe& lobe : shbake::brdfLobes(shbake::BrdfSpec(shbake::BrdfModel::Phong, 32), 1)) lobes.push_back(lobe.describe());
    conventions["brdf"] = {{"model", "phong=32"}, {"lobes", lobes}};
    shbake::InstanceAttributes a;
    a.node = 0, a.mesh = 0, a.primitive = 0;
    a.extras = {{"shbake", conventions}};
    shbake::AddedBuffer b;
    b.member = shbake::kGlossyMatricesMember;
    b.componentType = layout.componentType();
    b.count = m.size();
    b.bytes = shbake::encodeGlossyMatrices(layout, m, 0, 4);
    a.buffers.push_back(std::move(b));
    shbake::writeGltfWithAttributes(doc, {a}, conventions, out.string());
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: fuzz_make_seeds DIR\n");
        return 2;
    }
    try {
        const fs::path root = argv[1], probe = root / "probe", gltf = root / "gltf", sh = root / "shjson", vdb = root / "vdb";
        for (const fs::path& d : {probe, gltf, sh, vdb}) fs::create_directories(d);

        for (const char* c : {"none", "rle", "zip", "zips", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab"})
            image(probe / (std::string("exr-") + c + ".exr"), 16, 8, 3, OIIO::TypeHalf, c);
        image(probe / "exr-float-zip.exr", 16, 8, 3, OIIO::TypeFloat, "zip");
        image(probe / "exr-tiled.exr", 16, 8, 3, OIIO::TypeHalf, "zip", 8);
        image(probe / "exr-rgba.exr", 16, 8, 4, OIIO::TypeHalf, "zip");
        image(probe / "exr-luminance.exr", 16, 8, 1, OIIO::TypeHalf, "zip", 0, {"Y"});
        image(probe / "exr-hcross.exr", 16, 12, 3, OIIO::TypeHalf, "zip");
        image(probe / "hdr.hdr", 16, 8, 3, OIIO::TypeFloat);
        image(probe / "png8.png", 16, 8, 3, OIIO::TypeUInt8);
        image(probe / "png16.png", 16, 8, 3, OIIO::TypeUInt16);
        image(probe / "png-grey-alpha.png", 16, 8, 2, OIIO::TypeUInt8, "", 0, {"Y", "A"});
        image(probe / "jpeg.jpg", 16, 8, 3, OIIO::TypeUInt8);

        Tetra t = tetrahedron();
        save(gltf / "tetra-embedded.gltf", embedded(t.doc, t.bin));
        {
            json d = t.doc;
            d["buffers"] = {{{"byteLength", t.bin.size()}}};
            save(gltf / "tetra.glb", glb(d, t.bin));
        }
        {
            json d = t.doc;  // the same positions as a strip and as a fan, no indices
            d["meshes"][0]["primitives"] = {{{"attributes", {{"POSITION", 0}}}, {"mode", 5}}, {{"attributes", {{"POSITION", 0}}}, {"mode", 6}}};
            save(gltf / "tetra-strip-fan.gltf", embedded(d, t.bin));
        }
        {
            Tetra s = tetrahedron();  // a sparse accessor moving vertex 2
            const size_t at = s.bin.size();
            const uint16_t which = 2;
            const float value[3] = {-1, 1, -0.5f};
            append(s.bin, &which, 2), append(s.bin, "\0\0", 2), append(s.bin, value, 12);
            s.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", 2}});
            s.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at + 4}, {"byteLength", 12}});
            s.doc["accessors"][0]["sparse"] = {
                {"count", 1}, {"indices", {{"bufferView", 4}, {"componentType", 5123}}}, {"values", {{"bufferView", 5}}}};
            save(gltf / "tetra-sparse.gltf", embedded(s.doc, s.bin));
        }
        {
            // KHR_mesh_quantization: SHORT normalized positions, BYTE normalized normals.
            Bytes bin;
            const int16_t p[4][4] = {{32767, 32767, 32767, 0}, {32767, -32767, -32767, 0}, {-32767, 32767, -32767, 0}, {-32767, -32767, 32767, 0}};
            const int8_t n[4][4] = {{73, 73, 73, 0}, {73, -73, -73, 0}, {-73, 73, -73, 0}, {-73, -73, 73, 0}};
            const uint8_t tri[12] = {0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2};
            append(bin, p, sizeof p), append(bin, n, sizeof n), append(bin, tri, sizeof tri);
            const json d = {
                {"asset", asset()},
                {"extensionsUsed", {"KHR_mesh_quantization"}},
                {"extensionsRequired", {"KHR_mesh_quantization"}},
                {"bufferViews",
                 {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 32}, {"byteStride", 8}},
                  {{"buffer", 0}, {"byteOffset", 32}, {"byteLength", 16}, {"byteStride", 4}},
                  {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 12}}}},
                {"accessors",
                 {{{"bufferView", 0}, {"componentType", 5122}, {"normalized", true}, {"count", 4}, {"type", "VEC3"},
                   {"min", {-1, -1, -1}}, {"max", {1, 1, 1}}},
                  {{"bufferView", 1}, {"componentType", 5120}, {"normalized", true}, {"count", 4}, {"type", "VEC3"}},
                  {{"bufferView", 2}, {"componentType", 5121}, {"count", 12}, {"type", "SCALAR"}}}},
                {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}, {"indices", 2}}}}}}},
                {"nodes", {{{"mesh", 0}, {"scale", {2, 2, 2}}}}},
                {"scenes", {{{"nodes", {0}}}}}};
            save(gltf / "tetra-quantized.gltf", embedded(d, bin));
        }
        {
            // A base colour texture (4x4 PNG, a data URI) and a sampler.
            image(root / "texture.png", 4, 4, 3, OIIO::TypeUInt8);
            json d = t.doc;
            d["images"] = {{{"uri", "data:image/png;base64," + shbake::fixtures::base64(slurp(root / "texture.png"))}}};
            fs::remove(root / "texture.png");
            d["samplers"] = {{{"wrapS", 33648}, {"wrapT", 33071}}};
            d["textures"] = {{{"source", 0}, {"sampler", 0}}};
            d["materials"] = {{{"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.6, 0.4, 1}}, {"baseColorTexture", {{"index", 0}}}}}}};
            d["meshes"][0]["primitives"][0]["material"] = 0;
            save(gltf / "tetra-texture.gltf", embedded(d, t.bin));
        }
        {
            // KHR_materials_anisotropy on a rough metal: its tangent frame from TEXCOORD_0 (tangent_frame.h).
            json d = t.doc;
            d["extensionsUsed"] = {"KHR_materials_anisotropy"};
            d["materials"] = {{{"pbrMetallicRoughness", {{"roughnessFactor", 0.5}, {"metallicFactor", 1.0}}},
                               {"extensions", {{"KHR_materials_anisotropy", {{"anisotropyStrength", 0.6}, {"anisotropyRotation", 0.3}}}}}}};
            d["meshes"][0]["primitives"][0]["material"] = 0;
            save(gltf / "tetra-anisotropy.gltf", embedded(d, t.bin));
        }
        {
            // One mesh drawn by two nodes, one a child with a matrix, one mirrored.
            json d = t.doc;
            d["nodes"] = {{{"name", "a"}, {"mesh", 0}, {"translation", {3, 0, 0}}, {"rotation", {0, 0.7071068, 0, 0.7071068}}, {"children", {1}}},
                          {{"name", "b"}, {"mesh", 0}, {"matrix", {-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 2, 0, 1}}}};
            save(gltf / "tetra-instanced.gltf", embedded(d, t.bin));
        }
        save(gltf / "draco-edgebreaker.glb", dracoGlb(draco::MESH_EDGEBREAKER_ENCODING));
        save(gltf / "draco-sequential.glb", dracoGlb(draco::MESH_SEQUENTIAL_ENCODING));
        {
            // EXT_meshopt_compression, every mode and the octahedral filter, on a small sphere.
            const shbake::fixtures::MeshoptGlb m = shbake::fixtures::meshoptSphere(3, 4);
            save(gltf / "meshopt.glb", shbake::fixtures::glbBytes(m.doc, m.bin));
        }
        glossySeed(gltf / "tetra-embedded.gltf", gltf / "glossy-matrices.glb", 1, false);
        glossySeed(gltf / "tetra-embedded.gltf", gltf / "glossy-interreflected-half.glb", 3, true);

        save(sh / "sh-l0.json", shJson(0, shbake::Quantity::Radiance, false));
        save(sh / "sh-l2.json", shJson(2, shbake::Quantity::Radiance, false));
        save(sh / "sh-l2-irradiance-rotated.json", shJson(2, shbake::Quantity::Irradiance, true));
        save(sh / "sh-l4.json", shJson(4, shbake::Quantity::Radiance, true));
        {
            // A volume grid's header (volume_format.h), read by the same harness.
            shbake::VolumeLayout v;
            v.size = {4, 3, 2};
            v.boundsMin = {-1, -1, -1}, v.boundsMax = {1, 2, 3};
            v.valuesPerPoint = 81;
            v.half = true;
            v.quantity = "incident radiance transfer";
            const std::string text = shbake::volumeFormatMetadata(v, "grid.bin").dump(1);
            save(sh / "volume-grid.json", Bytes(text.begin(), text.end()));
            // A medium's grid: the "medium" entry as tools/volume.cpp writes it.
            v.valuesPerPoint = 9;
            v.quantity = "single-scattering transfer t_p of an isotropic medium";
            nlohmann::json medium = shbake::volumeFormatMetadata(v, "cloud.bin");
            medium["medium"] = {{"density", "cloud.raw"},
                                {"densityGrid", {4, 3, 2}},
                                {"densityBoundsMin", {-1, -1, -1}},
                                {"densityBoundsMax", {1, 2, 3}},
                                {"sigma", 1.5},
                                {"phase", "hg=0.5"},
                                {"scattering", "single"}};
            const std::string mediumText = medium.dump(1);
            save(sh / "volume-medium.json", Bytes(mediumText.begin(), mediumText.end()));
        }
        {
            // Density grids (volume.h's writeVdbDensity): a 2x2x2 box, and a
            // 3x2x1 slab with empty voxels (active, so the box is kept) at an
            // offset, with non-cubic cells.
            shbake::DensityGrid d;
            d.size = {2, 2, 2};
            d.boundsMin = {-1, -1, -1}, d.boundsMax = {1, 1, 1};
            d.density = {0.5f, 1, 1.5f, 2, 2.5f, 3, 3.5f, 4};
            shbake::writeVdbDensity((vdb / "box-2x2x2.vdb").string(), d);
            d.size = {3, 2, 1};
            d.boundsMin = {2, 0, -1}, d.boundsMax = {5, 1, 0.5f};
            d.density = {0, 1, 0, 0.25f, 0, 8};
            shbake::writeVdbDensity((vdb / "slab-3x2x1.vdb").string(), d);
        }
        std::printf("fuzz_make_seeds: seeds written under %s\n", root.c_str());
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "fuzz_make_seeds: %s\n", e.what());
        return 1;
    }
}
