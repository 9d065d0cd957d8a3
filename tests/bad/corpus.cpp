// The bad-input corpus: how each file is made. Images are written with
// OpenImageIO and then cut or patched at known places of their format
// (OpenEXR's header attributes, offset table and chunks; PNG's chunks and
// CRCs; Radiance's RLE scanlines); meshes are small glTF documents built
// here, or samples/suzanne-draco.glb with its Draco stream edited.
#include "corpus.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <OpenImageIO/imageio.h>

#include "../fixtures.h"
#include "../meshopt_fixture.h"
#include "../texel_fixture.h"
#include "shbake/lighting/coefficients.h"
#include "shbake/transfer/volume.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace shbake::corpus {

const char* kindName(Kind k) {
    switch (k) {
        case Kind::Probe: return "probe";
        case Kind::Sh: return "sh";
        case Kind::Gltf: return "gltf";
        case Kind::Density: return "density";
        case Kind::Texel: return "texel";
        case Kind::Brdf: return "brdf";
    }
    return "?";
}

const char* expectName(Expect e) {
    switch (e) {
        case Expect::Error: return "error";
        case Expect::Warning: return "warning";
        case Expect::Reads: return "reads";
        case Expect::Survives: return "survives";
    }
    return "?";
}

namespace {

using Bytes = std::string;  // file contents

Bytes slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot read " + path);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void save(const std::string& path, const Bytes& data) {
    std::ofstream out(path, std::ios::binary);
    out.write(data.data(), std::streamsize(data.size()));
    if (!out) throw std::runtime_error("cannot write " + path);
}

template <class T>
void put(Bytes& b, std::size_t at, T v) {
    if (at + sizeof v > b.size()) throw std::runtime_error("patch outside the file");
    std::memcpy(&b[at], &v, sizeof v);
}

template <class T>
T get(const Bytes& b, std::size_t at) {
    T v;
    if (at + sizeof v > b.size()) throw std::runtime_error("read outside the file");
    std::memcpy(&v, &b[at], sizeof v);
    return v;
}

// ---------------------------------------------------------------------------
// Images

// A smooth, positive lat-long-shaped test pattern.
std::vector<float> pattern(int w, int h, int channels = 3) {
    std::vector<float> px(std::size_t(w) * h * channels);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < channels; ++c)
                px[(std::size_t(y) * w + x) * channels + c] = 0.2f + 0.6f * float(x) / w + 0.3f * float(y) / h + 0.1f * c;
    return px;
}

struct ImageSettings {
    OIIO::TypeDesc type = OIIO::TypeFloat;
    std::string compression;   // "" = the format's default
    int tile = 0;              // > 0: tiled (EXR)
};

void writeImage(const std::string& path, int w, int h, const std::vector<float>& px, const ImageSettings& s = {},
                int channels = 3) {
    auto out = OIIO::ImageOutput::create(path);
    if (!out) throw std::runtime_error("no writer for " + path);
    OIIO::ImageSpec spec(w, h, channels, s.type);
    if (!s.compression.empty()) spec.attribute("compression", s.compression);
    if (s.tile > 0) spec.tile_width = spec.tile_height = s.tile;
    spec.attribute("DateTime", "");  // reproducible corpus files
    if (!out->open(path, spec) || !out->write_image(OIIO::TypeFloat, px.data()) || !out->close())
        throw std::runtime_error("cannot write " + path + ": " + out->geterror());
}

// The parts of an OpenEXR file (single-part): where each header attribute's
// value is, where the header ends, and the chunk offset table after it.
struct Exr {
    struct Attribute {
        std::size_t value = 0, size = 0;
    };
    std::map<std::string, Attribute> attributes;
    std::size_t headerEnd = 0;  // first byte of the offset table
    std::vector<std::uint64_t> offsets;
};

Exr parseExr(const Bytes& b, int chunks) {
    Exr e;
    std::size_t at = 8;  // magic, version
    for (;;) {
        const std::size_t nameEnd = b.find('\0', at);
        if (nameEnd == std::string::npos) throw std::runtime_error("not an EXR header");
        if (nameEnd == at) {
            e.headerEnd = at + 1;
            break;
        }
        const std::string name = b.substr(at, nameEnd - at);
        const std::size_t typeEnd = b.find('\0', nameEnd + 1);
        const auto size = get<std::int32_t>(b, typeEnd + 1);
        e.attributes[name] = {typeEnd + 5, std::size_t(size)};
        at = typeEnd + 5 + size;
    }
    for (int i = 0; i < chunks; ++i) e.offsets.push_back(get<std::uint64_t>(b, e.headerEnd + 8 * i));
    return e;
}

// Rewrites dataWindow and displayWindow (box2i: xmin, ymin, xmax, ymax).
Bytes withWindow(Bytes b, std::int32_t xmin, std::int32_t ymin, std::int32_t xmax, std::int32_t ymax) {
    const Exr e = parseExr(b, 0);
    for (const char* name : {"dataWindow", "displayWindow"}) {
        const std::size_t at = e.attributes.at(name).value;
        put(b, at, xmin), put(b, at + 4, ymin), put(b, at + 8, xmax), put(b, at + 12, ymax);
    }
    return b;
}

// Puts an attribute (name, type, the size it states, its bytes) first in
// the header.
Bytes withAttribute(const Bytes& exr, const Bytes& name, const Bytes& type, std::int32_t size, const Bytes& value) {
    Bytes attribute = name + '\0' + type + '\0' + "size" + value;
    put(attribute, name.size() + type.size() + 2, size);
    return exr.substr(0, 8) + attribute + exr.substr(8);
}

std::uint32_t crc32(const unsigned char* p, std::size_t n) {
    std::uint32_t c = 0xffffffffu;
    for (std::size_t i = 0; i < n; ++i) {
        c ^= p[i];
        for (int k = 0; k < 8; ++k) c = c & 1 ? 0xedb88320u ^ (c >> 1) : c >> 1;
    }
    return ~c;
}

std::uint32_t be32(const Bytes& b, std::size_t at) {
    const auto* p = reinterpret_cast<const unsigned char*>(&b[at]);
    return std::uint32_t(p[0]) << 24 | p[1] << 16 | p[2] << 8 | p[3];
}

void putBe32(Bytes& b, std::size_t at, std::uint32_t v) {
    for (int k = 0; k < 4; ++k) b[at + k] = char(v >> (24 - 8 * k));
}

// PNG: the first chunk of `type` (offset of its length field), or npos.
std::size_t pngChunk(const Bytes& b, const char* type) {
    for (std::size_t at = 8; at + 12 <= b.size(); at += 12 + be32(b, at))
        if (b.compare(at + 4, 4, type) == 0) return at;
    return std::string::npos;
}

// PNG with IHDR's width and height replaced (and its CRC recomputed, so the
// file is well formed apart from the size).
Bytes pngWithSize(Bytes b, std::uint32_t w, std::uint32_t h) {
    const std::size_t ihdr = pngChunk(b, "IHDR");
    putBe32(b, ihdr + 8, w);
    putBe32(b, ihdr + 12, h);
    putBe32(b, ihdr + 8 + 13, crc32(reinterpret_cast<const unsigned char*>(&b[ihdr + 4]), 17));
    return b;
}

// ---------------------------------------------------------------------------
// glTF

// A document and the bytes of its one buffer.
struct Gltf {
    json doc;
    Bytes bin;
};

void append(Bytes& b, const void* p, std::size_t n) { b.append(static_cast<const char*>(p), n); }

// A closed tetrahedron: 4 vertices with POSITION and NORMAL, 4 triangles of
// UNSIGNED_SHORT indices. bufferViews/accessors 0 POSITION, 1 NORMAL,
// 2 indices.
Gltf tetrahedron() {
    Gltf g;
    const float p[4][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
    const std::uint16_t tri[12] = {0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2};
    append(g.bin, p, sizeof p);
    for (const auto& v : p) {
        const float s = 1 / std::sqrt(3.0f), n[3] = {v[0] * s, v[1] * s, v[2] * s};
        append(g.bin, n, sizeof n);
    }
    append(g.bin, tri, sizeof tri);
    g.doc = {{"asset", {{"version", "2.0"}, {"generator", "shbake bad corpus"}}},
             {"buffers", {{{"byteLength", g.bin.size()}}}},
             {"bufferViews",
              {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
               {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 48}},
               {{"buffer", 0}, {"byteOffset", 96}, {"byteLength", 24}}}},
             {"accessors",
              {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"},
                {"min", {-1, -1, -1}}, {"max", {1, 1, 1}}},
               {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}},
               {{"bufferView", 2}, {"componentType", 5123}, {"count", 12}, {"type", "SCALAR"}}}},
             {"meshes", {{{"name", "tetrahedron"}, {"primitives", {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}, {"indices", 2}}}}}}},
             {"nodes", {{{"name", "tetrahedron"}, {"mesh", 0}}}},
             {"scenes", {{{"nodes", {0}}}}},
             {"scene", 0}};
    return g;
}

// TEXCOORD_0 on the tetrahedron's primitive: the corners of the unit square.
void addTexcoord0(Gltf& t) {
    const std::size_t at = t.bin.size();
    const float uv[4][2] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}};
    append(t.bin, uv, sizeof uv);
    t.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", sizeof uv}});
    t.doc["accessors"].push_back(
        {{"bufferView", t.doc["bufferViews"].size() - 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}});
    t.doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = t.doc["accessors"].size() - 1;
}

// The buffer inside the .gltf as a base64 data URI.
Bytes embedded(Gltf g) {
    g.doc["buffers"][0]["byteLength"] = g.bin.size();
    g.doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + fixtures::base64(g.bin);
    return g.doc.dump();
}

Bytes glb(const json& doc, Bytes bin) {
    std::string text = doc.dump();
    text.resize((text.size() + 3) / 4 * 4, ' ');
    bin.resize((bin.size() + 3) / 4 * 4, '\0');
    Bytes out;
    const std::uint32_t header[5] = {0x46546C67, 2, std::uint32_t(12 + 8 + text.size() + 8 + bin.size()),
                                     std::uint32_t(text.size()), 0x4E4F534A};
    append(out, header, sizeof header);
    out += text;
    const std::uint32_t binHeader[2] = {std::uint32_t(bin.size()), 0x004E4942};
    append(out, binHeader, sizeof binHeader);
    out += bin;
    return out;
}

Gltf readGlb(const std::string& path) {
    const Bytes b = slurp(path);
    const auto jsonLength = get<std::uint32_t>(b, 12);
    const auto binLength = get<std::uint32_t>(b, 20 + jsonLength);
    return {json::parse(b.substr(20, jsonLength)), b.substr(28 + jsonLength, binLength)};
}

Bytes varint(std::uint64_t v) {
    Bytes out;
    do {
        const unsigned char c = v & 0x7f;
        v >>= 7;
        out += char(v ? c | 0x80 : c);
    } while (v);
    return out;
}

std::uint64_t readVarint(const Bytes& b, std::size_t& at) {
    std::uint64_t v = 0;
    for (int shift = 0;; shift += 7) {
        const auto c = std::uint8_t(b.at(at++));
        v |= std::uint64_t(c & 0x7f) << shift;
        if (!(c & 0x80)) return v;
    }
}

// Suzanne with its Draco stream's edgebreaker header rewritten: after the
// 11-byte "DRACO" header and the traversal type come the varints
// num_encoded_vertices, num_faces, then a byte (attribute data count) and
// num_encoded_symbols (Draco 2.2 bitstream, MeshEdgebreakerDecoderImpl::
// DecodeConnectivity).
Bytes suzanneWithDracoCounts(const std::string& samples, std::uint64_t faces, std::uint64_t symbols) {
    Gltf g = readGlb(samples + "/suzanne-draco.glb");
    const std::size_t length = g.doc["bufferViews"][0]["byteLength"];
    const Bytes stream = g.bin.substr(0, length);
    if (stream.compare(0, 5, "DRACO") != 0 || stream[7] != 1 || stream[8] != 1)
        throw std::runtime_error("suzanne-draco.glb is not an edgebreaker Draco mesh");
    std::size_t at = 12;
    const std::uint64_t vertices = readVarint(stream, at);
    readVarint(stream, at);  // faces
    const char attributeData = stream.at(at++);
    readVarint(stream, at);  // symbols
    const Bytes edited = stream.substr(0, 12) + varint(vertices) + varint(faces) + attributeData + varint(symbols) +
                         stream.substr(at);
    g.doc["bufferViews"][0]["byteLength"] = edited.size();
    g.doc["buffers"][0]["byteLength"] = edited.size();
    return glb(g.doc, edited);
}

// ---------------------------------------------------------------------------
// SH coefficient files

json goodSh() {
    SHCoefficients sh;
    sh.lmax = 2;
    for (int i = 0; i < 9; ++i) sh.rgb.push_back({1.0 / (i + 1), 0.5 / (i + 1), 0.25 / (i + 1)});
    sh.rgb[0] = {3, 2.5, 2};
    return json::parse(toJson(sh, minIrradiance(sh)));
}

// ---------------------------------------------------------------------------
// The cases

// Everything a generator needs: where to write, the samples, and the good
// base files (written first).
struct Gen {
    std::string dir, samples;
    Bytes exr, exrTiled, hdr, png, jpg;
    std::string path(const std::string& name) const { return dir + "/" + name; }
};

struct Entry {
    Case c;
    std::function<void(const Gen&, const std::string& path)> write;
};

const std::vector<Entry>& entries() {
    using E = Expect;
    static const std::vector<Entry> all = [] {
        std::vector<Entry> v;
        auto add = [&](Case c, std::function<void(const Gen&, const std::string&)> w) { v.push_back({std::move(c), std::move(w)}); };
        auto bytes = [](std::function<Bytes(const Gen&)> f) {
            return [f](const Gen& g, const std::string& path) { save(path, f(g)); };
        };
        const std::map<std::string, E> infoReads = {{"info", E::Reads}};

        // ---- OpenEXR -------------------------------------------------------
        // good/base.exr: 64x32 float zip, two 16-line chunks.
        add({"exr-cut-8.exr", Kind::Probe, E::Error, {"Unexpected end of file", "header cut short"}, "OpenEXR magic and version only"},
            bytes([](const Gen& g) { return g.exr.substr(0, 8); }));
        add({"exr-cut-in-header.exr", Kind::Probe, E::Error, {"Unexpected end of file", "header cut short"}, "cut halfway through the header attributes"},
            bytes([](const Gen& g) { return g.exr.substr(0, parseExr(g.exr, 2).headerEnd / 2); }));
        add({"exr-cut-in-offsets.exr", Kind::Probe, E::Error, {"Unexpected end of file", "header cut short"}, "cut inside the chunk offset table"},
            bytes([](const Gen& g) { return g.exr.substr(0, parseExr(g.exr, 2).headerEnd + 12); }));
        add({"exr-cut-mid-chunk.exr", Kind::Probe, E::Error, {"Unexpected end of file"}, "cut inside the second chunk"},
            bytes([](const Gen& g) {
                const Exr e = parseExr(g.exr, 2);
                return g.exr.substr(0, (e.offsets[1] + g.exr.size()) / 2);
            }));
        add({"exr-cut-last-byte.exr", Kind::Probe, E::Error, {"Unexpected end of file"}, "the last byte missing"},
            bytes([](const Gen& g) { return g.exr.substr(0, g.exr.size() - 1); }));
        add({"sky-cut-half.exr", Kind::Probe, E::Error, {"Unexpected end of file"}, "samples/sky.exr (dwab) cut at half its size"},
            bytes([](const Gen& g) {
                const Bytes b = slurp(g.samples + "/sky.exr");
                return b.substr(0, b.size() / 2);
            }));
        add({"exr-offsets-past-end.exr", Kind::Probe, E::Error, {"Unexpected end of file"}, "chunk offsets pointing past the end of the file"},
            bytes([](const Gen& g) {
                Bytes b = g.exr;
                const Exr e = parseExr(b, 2);
                for (int i = 0; i < 2; ++i) put<std::uint64_t>(b, e.headerEnd + 8 * i, std::uint64_t(1) << 40);
                return b;
            }));
        add({"exr-chunk-size-huge.exr", Kind::Probe, E::Error, {"Unexpected data block length"}, "first chunk's packed size says 2 GiB"},
            bytes([](const Gen& g) {
                Bytes b = g.exr;
                const Exr e = parseExr(b, 2);
                put<std::int32_t>(b, e.offsets[0] + 4, std::numeric_limits<std::int32_t>::max());
                return b;
            }));
        add({"exr-chunk-y-wrong.exr", Kind::Probe, E::Error, {"Unexpected data block y coordinate"}, "first chunk claims to hold line 1000"},
            bytes([](const Gen& g) {
                Bytes b = g.exr;
                const Exr e = parseExr(b, 2);
                put<std::int32_t>(b, e.offsets[0], 1000);
                return b;
            }));
        add({"exr-zip-garbage.exr", Kind::Probe, E::Error, {"decompression"}, "first chunk's zlib data overwritten with 0xFF"},
            bytes([](const Gen& g) {
                Bytes b = g.exr;
                const Exr e = parseExr(b, 2);
                const auto size = get<std::int32_t>(b, e.offsets[0] + 4);
                for (std::int32_t i = 0; i < size; ++i) b[e.offsets[0] + 8 + i] = char(0xFF);
                return b;
            }));
        add({"exr-huge-window.exr", Kind::Probe, E::Error, {"--max-pixels", "Unexpected end of file"},
             "dataWindow claims 200000x100000 (2e10 pixels, 240 GB as float RGB) over 64x32 of data"},
            bytes([](const Gen& g) { return withWindow(g.exr, 0, 0, 200000 - 1, 100000 - 1); }));
        // OpenEXR allocates an attribute at its claimed size before reading
        // it: the run's peak memory shows whether anything checked first.
        add({"exr-huge-attribute.exr", Kind::Probe, E::Error, {"header cut short"},
             "a string attribute claiming 2 GB in a file of 500 bytes"},
            bytes([](const Gen& g) { return withAttribute(g.exr, "comments", "string", 0x7ffffff0, Bytes(16, 'x')); }));
        // OpenEXR takes any bytes but NUL in a name.
        add({"exr-huge-attribute-binary-name.exr", Kind::Probe, E::Error, {"header cut short"},
             "an attribute named \\x07\\x0a\\xff of an unknown type claiming 2 GB"},
            bytes([](const Gen& g) { return withAttribute(g.exr, "\x07\n\xff", "blob", 0x7ffffff0, Bytes(16, 'x')); }));
        add({"exr-huge-preview.exr", Kind::Probe, E::Error, {"does not end at its stated 16 bytes"},
             "a preview image of 65535x65535 (16 GB of RGBA8) in 16 bytes"},
            bytes([](const Gen& g) {
                Bytes size(16, '\0');
                put<std::uint32_t>(size, 0, 65535), put<std::uint32_t>(size, 4, 65535);
                return withAttribute(g.exr, "preview", "preview", 16, size);
            }));
        add({"exr-huge-string-in-vector.exr", Kind::Probe, E::Error, {"does not end at its stated 16 bytes"},
             "a string vector of 16 bytes whose first string claims 2 GB"},
            bytes([](const Gen& g) {
                Bytes strings(16, 'x');
                put<std::int32_t>(strings, 0, 0x7ffffff0);
                return withAttribute(g.exr, "multiView", "stringvector", 16, strings);
            }));
        add({"exr-box-size-wrong.exr", Kind::Probe, E::Error, {"does not end at its stated 4 bytes"},
             "a box2i attribute stating 4 bytes (OpenEXR reads 16: the header out of step)"},
            bytes([](const Gen& g) { return withAttribute(g.exr, "originalDataWindow", "box2i", 4, Bytes(4, '\0')); }));
        add({"exr-channels-overrun.exr", Kind::Probe, E::Error, {"does not end at its stated"},
             "the channel list stating 2 bytes fewer than its entries take"},
            bytes([](const Gen& g) {
                Bytes b = g.exr;
                const Exr e = parseExr(b, 0);
                const std::size_t at = e.attributes.at("channels").value;
                put<std::int32_t>(b, at - 4, std::int32_t(e.attributes.at("channels").size - 2));
                return b;
            }));
        add({"exr-window-overflow.exr", Kind::Probe, E::Error, {"Invalid display window", "Invalid data window", "--max-pixels"},
             "dataWindow from INT_MIN to INT_MAX (width overflows 32 bits)"},
            bytes([](const Gen& g) {
                return withWindow(g.exr, std::numeric_limits<std::int32_t>::min(), 0, std::numeric_limits<std::int32_t>::max(), 31);
            }));
        add({"exr-window-inverted.exr", Kind::Probe, E::Error, {"Invalid display window", "Invalid data window"},
             "dataWindow with xmax < xmin"},
            bytes([](const Gen& g) { return withWindow(g.exr, 63, 0, 0, 31); }));
        add({"exr-huge-tiles.exr", Kind::Probe, E::Error, {"Tile size too large", "--max-pixels"},
             "tiled 64x32 whose tile description claims 2^30 x 2^30 tiles"},
            bytes([](const Gen& g) {
                Bytes b = g.exrTiled;
                const Exr e = parseExr(b, 0);
                const std::size_t at = e.attributes.at("tiles").value;
                put<std::uint32_t>(b, at, 1u << 30), put<std::uint32_t>(b, at + 4, 1u << 30);
                return b;
            }));
        add({"exr-tiles-overflow.exr", Kind::Probe, E::Error, {"--max-pixels"},
             "tiled 64x32 whose tiles claim 4294967295 x 4294967295 (the product overflows 64 bits; found by fuzz_probe)"},
            bytes([](const Gen& g) {
                Bytes b = g.exrTiled;
                const std::size_t at = parseExr(b, 0).attributes.at("tiles").value;
                put<std::uint32_t>(b, at, 0xffffffffu), put<std::uint32_t>(b, at + 4, 0xffffffffu);
                return b;
            }));
        add({"exr-nan-last-row.exr", Kind::Probe, E::Error, {"pixel (63, 31) G is NaN"},
             "half-float NaN in the last pixel: found only after every other row was read", infoReads},
            [](const Gen&, const std::string& path) {
                std::vector<float> px = pattern(64, 32);
                px[(31 * 64 + 63) * 3 + 1] = std::numeric_limits<float>::quiet_NaN();
                writeImage(path, 64, 32, px, {OIIO::TypeHalf, "piz"});
            });
        add({"exr-inf-tiled.exr", Kind::Probe, E::Error, {"pixel (40, 20) R is Inf"}, "tiled EXR with +Inf at (40, 20)", infoReads},
            [](const Gen&, const std::string& path) {
                std::vector<float> px = pattern(64, 32);
                px[(20 * 64 + 40) * 3] = std::numeric_limits<float>::infinity();
                writeImage(path, 64, 32, px, {OIIO::TypeFloat, "zip", 16});
            });
        add({"exr-square.exr", Kind::Probe, E::Error, {"--layout"}, "1:1 image: the layout cannot be told from the size"},
            [](const Gen&, const std::string& path) { writeImage(path, 32, 32, pattern(32, 32)); });
        add({"exr-random.exr", Kind::Probe, E::Error, {"unrecognized flags", "Cannot read image file"}, "OpenEXR magic followed by 2 KiB of pseudo-random bytes"},
            bytes([](const Gen&) {
                Bytes b = "\x76\x2f\x31\x01\x02\x00\x00\x00";
                std::uint32_t x = 12345;
                for (int i = 0; i < 2048; ++i) b += char((x = x * 1664525u + 1013904223u) >> 24);
                return b;
            }));

        // ---- Radiance HDR --------------------------------------------------
        add({"hdr-header-only.hdr", Kind::Probe, E::Error, {"Read error on scanline 0"}, "a valid 64x32 header and no pixels"},
            bytes([](const Gen&) { return Bytes("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 32 +X 64\n"); }));
        add({"hdr-cut-half.hdr", Kind::Probe, E::Error, {"Read error on scanline"}, "64x32 HDR cut at half its size"},
            bytes([](const Gen& g) { return g.hdr.substr(0, g.hdr.size() / 2); }));
        add({"hdr-absurd.hdr", Kind::Probe, E::Error, {"--max-pixels"}, "header claims 200000x100000, no data"},
            bytes([](const Gen&) { return Bytes("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 200000\n"); }));
        // 10^9 pixels pass the default --max-pixels (2^30); the layout check
        // then computes 3 * 10^9 in int (signed overflow: UBSan aborts).
        add({"hdr-wide-1e9.hdr", Kind::Probe, E::Error, {"fits no layout"}, "header claims 1000000000x1, no data"},
            bytes([](const Gen&) { return Bytes("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 1000000000\n"); }));
        add({"hdr-bad-format.hdr", Kind::Probe, E::Error, {"FORMAT"}, "FORMAT line names no known pixel format"},
            bytes([](const Gen&) { return Bytes("#?RADIANCE\nFORMAT=garbage\n\n-Y 32 +X 64\n") + Bytes(64 * 32 * 4, '\x40'); }));
        add({"hdr-bad-resolution.hdr", Kind::Probe, E::Error, {"no pixels"}, "resolution line with a negative width"},
            bytes([](const Gen&) { return Bytes("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 32 +X -64\n") + Bytes(64 * 32 * 4, '\x40'); }));
        add({"hdr-rle-overrun.hdr", Kind::Probe, E::Error, {"bad scanline"},
             "an RLE run of 127 in a 64-pixel scanline (writes past the row in a naive decoder)"},
            bytes([](const Gen&) {
                Bytes b("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 32 +X 64\n");
                for (int row = 0; row < 32; ++row) b += Bytes("\x02\x02\x00\x40", 4) + "\xff\x10" + "\xff\x10" + "\xff\x10" + "\xff\x10";
                return b;
            }));
        add({"hdr-rle-width-mismatch.hdr", Kind::Probe, E::Error, {"wrong scanline width"}, "RLE scanlines that claim a width of 1000"},
            bytes([](const Gen&) {
                Bytes b("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 32 +X 64\n");
                for (int row = 0; row < 32; ++row) b += Bytes("\x02\x02\x03\xe8", 4) + Bytes(64 * 4, '\x01');
                return b;
            }));

        // ---- PNG -----------------------------------------------------------
        add({"png-cut-in-ihdr.png", Kind::Probe, E::Error, {"hit end of file"}, "cut inside the IHDR chunk"},
            bytes([](const Gen& g) { return g.png.substr(0, 20); }));
        add({"png-cut-half.png", Kind::Probe, E::Error, {"hit end of file"}, "64x32 PNG cut at half its size"},
            bytes([](const Gen& g) { return g.png.substr(0, g.png.size() / 2); }));
        add({"png-bad-crc.png", Kind::Probe, E::Error, {"IDAT"},
             "a byte of IDAT changed (CRC mismatch)"},
            bytes([](const Gen& g) {
                Bytes b = g.png;
                const std::size_t idat = pngChunk(b, "IDAT");
                b[idat + 8 + be32(b, idat) / 2] ^= 0x55;
                return b;
            }));
        add({"png-absurd.png", Kind::Probe, E::Error, {"--max-pixels"},
             "IHDR claims 200000x100000 (CRC fixed), 64x32 of data"},
            bytes([](const Gen& g) { return pngWithSize(g.png, 200000, 100000); }));
        // The 4-byte prefix OpenImageIO takes for a PNG, then "\n" for "\r\n"
        // (found by fuzz_probe: libpng printed its own line for it).
        add({"png-ascii-converted.png", Kind::Probe, E::Error, {"ASCII conversion"},
             "the signature's CR LF turned into LF, as a text-mode transfer does"},
            bytes([](const Gen& g) { return g.png.substr(0, 4) + g.png.substr(5); }));
        add({"png-width-2g.png", Kind::Probe, E::Error, {"Invalid IHDR"},
             "IHDR claims 2^31-1 x 1 (CRC fixed)"},
            bytes([](const Gen& g) { return pngWithSize(g.png, 0x7fffffffu, 1); }));
        add({"png-zero-size.png", Kind::Probe, E::Error, {"Invalid IHDR"},
             "IHDR claims 0x0 (CRC fixed)"},
            bytes([](const Gen& g) { return pngWithSize(g.png, 0, 0); }));

        // ---- The wrong type behind a right extension ----------------------
        // OpenImageIO identifies images by content when the extension's
        // reader refuses them: a real image under another image extension is
        // read as what it is (corpus_test checks the result is the same).
        add({"png-named.exr", Kind::Probe, E::Reads, {}, "a PNG file named .exr"}, bytes([](const Gen& g) { return g.png; }));
        add({"exr-named.hdr", Kind::Probe, E::Reads, {}, "an OpenEXR file named .hdr"}, bytes([](const Gen& g) { return g.exr; }));
        add({"glb-named.exr", Kind::Probe, E::Error, {"is not an OpenEXR file"}, "a glTF binary named .exr"},
            bytes([](const Gen& g) { return slurp(g.samples + "/suzanne-draco.glb"); }));
        add({"json-named.hdr", Kind::Probe, E::Error, {"RGBE read error"}, "an SH JSON file named .hdr"},
            bytes([](const Gen&) { return goodSh().dump(); }));
        add({"empty.png", Kind::Probe, E::Error, {"Not a PNG file"}, "an empty file named .png"}, bytes([](const Gen&) { return Bytes(); }));
        add({"jpg-cut-half.jpg", Kind::Probe, E::Error, {"Premature end of JPEG file"},
             "64x32 JPEG cut at half its size (libjpeg only warns and fills the rest with grey)"},
            bytes([](const Gen& g) { return g.jpg.substr(0, g.jpg.size() / 2); }));

        // ---- SH coefficient files -----------------------------------------
        auto sh = [&](const std::string& name, const std::string& about, std::vector<std::string> causes,
                      std::function<void(json&)> edit, std::map<std::string, E> byCommand = {}) {
            add({name, Kind::Sh, E::Error, std::move(causes), about, std::move(byCommand)}, [edit](const Gen&, const std::string& path) {
                json j = goodSh();
                edit(j);
                save(path, j.dump(2));
            });
        };
        auto text = [&](const std::string& name, const std::string& about, std::vector<std::string> causes, Bytes content) {
            add({name, Kind::Sh, E::Error, std::move(causes), about}, bytes([content](const Gen&) { return content; }));
        };
        sh("sh-ten-coefficients.json", "lmax 2 with 10 coefficients", {"needs 9 coefficients, the file has 10"},
           [](json& j) { j["coefficients"].push_back({1, 1, 1}); });
        sh("sh-lmax-mismatch.json", "lmax 4 with 9 coefficients", {"needs 25 coefficients, the file has 9"}, [](json& j) { j["lmax"] = 4; });
        sh("sh-lmax-negative.json", "lmax -1", {"\"lmax\" must be an integer"}, [](json& j) { j["lmax"] = -1; });
        sh("sh-lmax-huge.json", "lmax 100000", {"\"lmax\" must be an integer"}, [](json& j) { j["lmax"] = 100000; });
        sh("sh-lmax-2e64.json", "lmax 18446744073709551615", {"\"lmax\" must be an integer"},
           [](json& j) { j["lmax"] = std::numeric_limits<std::uint64_t>::max(); });
        sh("sh-lmax-fraction.json", "lmax 2.5", {"\"lmax\" must be an integer"}, [](json& j) { j["lmax"] = 2.5; });
        sh("sh-schema-wrong.json", "schema shbake-sh/2", {"schema is not shbake-sh/1"}, [](json& j) { j["schema"] = "shbake-sh/2"; });
        sh("sh-schema-missing.json", "no schema member", {"missing \"schema\""}, [](json& j) { j.erase("schema"); });
        sh("sh-basis-complex.json", "basis: complex SH", {"\"basis\" is"}, [](json& j) { j["basis"] = "complex"; });
        sh("sh-indexing-wrong.json", "another coefficient order", {"\"indexing\" is"}, [](json& j) { j["indexing"] = "m-major"; });
        sh("sh-frame-z-up.json", "a Z-up frame", {"\"frame\" is"}, [](json& j) { j["frame"] = "right-handed, +Z up"; });
        sh("sh-quantity-unknown.json", "quantity exitance", {"quantity \"exitance\""}, [](json& j) { j["quantity"] = "exitance"; });
        sh("sh-irradiance.json", "irradiance coefficients where radiance is needed", {"holds irradiance coefficients"},
           [](json& j) { j["quantity"] = "irradiance"; }, infoReads);
        sh("sh-coefficient-pair.json", "a coefficient with two values", {"coefficient 4 is not an [R, G, B] triple"},
           [](json& j) { j["coefficients"][4] = {1, 2}; });
        sh("sh-coefficient-string.json", "a coefficient value that is a string", {"coefficient 2 has a non-finite or non-numeric value"},
           [](json& j) { j["coefficients"][2][1] = "0.5"; });
        sh("sh-rotation-not-3x3.json", "rotation.matrix of 2x2", {"\"rotation\".\"matrix\" must be 3 rows of 3 numbers"},
           [](json& j) { j["rotation"]["matrix"] = {{1, 0}, {0, 1}}; });
        sh("sh-rotation-not-orthonormal.json", "rotation.matrix that is not a rotation (all 2s)", {"not a rotation"},
           [](json& j) { j["rotation"]["matrix"] = {{2, 2, 2}, {2, 2, 2}, {2, 2, 2}}; });
        text("sh-coefficient-overflow.json", "a coefficient of 1e999 (infinite as a double)",
             {"not valid JSON", "non-finite"}, [] {
                 std::string s = goodSh().dump(2);
                 const std::size_t at = s.find("\"coefficients\"");
                 const std::size_t num = s.find_first_of("-0123456789", at);
                 const std::size_t end = s.find_first_of(",]", num);
                 return s.replace(num, end - num, "1e999");
             }());
        text("sh-rotation-overflow.json", "a rotation matrix entry of 1e999", {"not valid JSON", "not a rotation"}, [] {
            json j = goodSh();
            j["rotation"]["matrix"] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 12345}};
            std::string s = j.dump(2);
            const std::size_t at = s.find("12345");
            return s.replace(at, 5, "1e999");
        }());
        text("sh-empty.json", "an empty file", {"not valid JSON"}, "");
        text("sh-array.json", "a JSON array, not an object", {"expected a JSON object"}, "[1, 2, 3]");
        text("sh-deep-nesting.json", "100000 nested arrays", {"expected a JSON object", "not valid JSON"},
             Bytes(100000, '[') + Bytes(100000, ']'));
        text("sh-invalid-utf8.json", "a string with invalid UTF-8", {"not valid JSON"}, [] {
            std::string s = goodSh().dump(2);
            const std::size_t at = s.find("shbake-sh/1");
            return s.replace(at, 6, "\xff\xfe\xc0\x80sh");
        }());
        add({"sh-huge.json", Kind::Sh, E::Error, {"too large"}, "a 65 MiB file (sparse: no disk used)"},
            [](const Gen&, const std::string& path) {
                save(path, "");
                fs::resize_file(path, std::uintmax_t(65) << 20);
            });
        add({"sh-folder.json", Kind::Sh, E::Error, {"Is a directory"}, "a folder named .json"},
            [](const Gen&, const std::string& path) { fs::create_directories(path); });

        // ---- glTF: containers and JSON -------------------------------------
        auto gltf = [&](Case c, std::function<Bytes(const Gen&)> f) {
            c.kind = Kind::Gltf;
            add(std::move(c), bytes(std::move(f)));
        };
        const auto suzanne = [](const Gen& g) { return slurp(g.samples + "/suzanne-draco.glb"); };
        for (const std::size_t cut : {std::size_t(8), std::size_t(16), std::size_t(600), std::size_t(15000)})
            gltf({"glb-cut-" + std::to_string(cut) + ".glb", Kind::Gltf, E::Error, {"truncated GLB"},
                  "suzanne-draco.glb cut after " + std::to_string(cut) + " bytes"},
                 [cut, suzanne](const Gen& g) { return suzanne(g).substr(0, cut); });
        gltf({"glb-cut-last-4.glb", Kind::Gltf, E::Error, {"truncated GLB"}, "suzanne-draco.glb without its last 4 bytes"},
             [suzanne](const Gen& g) {
                 const Bytes b = suzanne(g);
                 return b.substr(0, b.size() - 4);
             });
        gltf({"glb-version-1.glb", Kind::Gltf, E::Error, {"unsupported GLB version 1"}, "GLB header version 1"},
             [suzanne](const Gen& g) {
                 Bytes b = suzanne(g);
                 put<std::uint32_t>(b, 4, 1);
                 return b;
             });
        gltf({"glb-chunk-huge.glb", Kind::Gltf, E::Error, {"truncated GLB"}, "JSON chunk length 0xFFFFFFF0"},
             [suzanne](const Gen& g) {
                 Bytes b = suzanne(g);
                 put<std::uint32_t>(b, 12, 0xFFFFFFF0u);
                 return b;
             });
        gltf({"gltf-invalid-json.gltf", Kind::Gltf, E::Error, {"invalid JSON"}, "JSON cut in the middle of an object"},
             [](const Gen&) { return embedded(tetrahedron()).substr(0, 200); });
        gltf({"gltf-json-array.gltf", Kind::Gltf, E::Error, {"not an object"}, "the JSON is an array"},
             [](const Gen&) { return Bytes("[{\"asset\": {\"version\": \"2.0\"}}]"); });
        gltf({"gltf-empty.gltf", Kind::Gltf, E::Error, {"empty file"}, "an empty file"}, [](const Gen&) { return Bytes(); });
        gltf({"gltf-no-asset.gltf", Kind::Gltf, E::Error, {"\"asset\""}, "no asset member (required by glTF 2.0)"},
             [](const Gen&) {
                 Gltf t = tetrahedron();
                 t.doc.erase("asset");
                 return embedded(t);
             });
        gltf({"gltf-deep-extras.gltf", Kind::Gltf, E::Error, {"nested"},
              "asset.extras nested 100000 arrays deep (tinygltf converts extras recursively)"},
             [](const Gen&) {
                 const Bytes doc = embedded(tetrahedron());
                 return doc.substr(0, doc.size() - 1) + ",\"extras\":" + Bytes(100000, '[') + Bytes(100000, ']') + "}";
             });
        gltf({"glb-over-4gib.glb", Kind::Gltf, E::Error, {"larger than 4 GiB"}, "a 4 GiB + 1 byte file (sparse: no disk used)"},
             [](const Gen&) { return Bytes(); });  // resized below

        // ---- glTF: accessors, views, buffers, indices ------------------------
        auto mesh = [&](Case c, std::function<void(Gltf&)> edit) {
            c.kind = Kind::Gltf;
            add(std::move(c), [edit](const Gen&, const std::string& path) {
                Gltf t = tetrahedron();
                edit(t);
                save(path, embedded(t));
            });
        };
        mesh({"gltf-index-out-of-range.gltf", Kind::Gltf, E::Error, {"index 99", "out of range"}, "index 99 of 4 vertices"},
             [](Gltf& t) { put<std::uint16_t>(t.bin, 96 + 2 * 5, 99); });
        mesh({"gltf-sparse-index-out-of-range.gltf", Kind::Gltf, E::Error, {"out of range"},
              "an indices accessor whose sparse substitution puts index 60000 (of 4 vertices)"},
             [](Gltf& t) {
                 const std::size_t at = t.bin.size();
                 const std::uint16_t which = 4, value = 60000;
                 append(t.bin, &which, 2), append(t.bin, &value, 2);
                 t.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", 2}});
                 t.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at + 2}, {"byteLength", 2}});
                 t.doc["accessors"][2]["sparse"] = {{"count", 1},
                                                    {"indices", {{"bufferView", 3}, {"componentType", 5123}}},
                                                    {"values", {{"bufferView", 4}}}};
             });
        mesh({"gltf-sparse-position-out-of-range.gltf", Kind::Gltf, E::Error, {"sparse", "out of range"},
              "POSITION's sparse substitution targets element 1000 of 4"},
             [](Gltf& t) {
                 const std::size_t at = t.bin.size();
                 const std::uint16_t which = 1000;
                 const float value[3] = {0, 0, 0};
                 append(t.bin, &which, 2), append(t.bin, "\0\0", 2), append(t.bin, value, 12);
                 t.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", 2}});
                 t.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at + 4}, {"byteLength", 12}});
                 t.doc["accessors"][0]["sparse"] = {{"count", 1},
                                                    {"indices", {{"bufferView", 3}, {"componentType", 5123}}},
                                                    {"values", {{"bufferView", 4}}}};
             });
        mesh({"gltf-accessor-past-view.gltf", Kind::Gltf, E::Error, {"runs past bufferView"}, "POSITION count 5 in a 48-byte view"},
             [](Gltf& t) { t.doc["accessors"][0]["count"] = 5, t.doc["accessors"][1]["count"] = 5; });
        mesh({"gltf-accessor-offset-huge.gltf", Kind::Gltf, E::Error, {"runs past bufferView", "byteOffset", "accessor"},
              "POSITION byteOffset 2^53"},
             [](Gltf& t) { t.doc["accessors"][0]["byteOffset"] = std::uint64_t(1) << 53; });
        mesh({"gltf-count-huge.gltf", Kind::Gltf, E::Error, {"runs past bufferView", "count"}, "POSITION and NORMAL count 2^32-1"},
             [](Gltf& t) { t.doc["accessors"][0]["count"] = 0xffffffffu, t.doc["accessors"][1]["count"] = 0xffffffffu; });
        mesh({"gltf-view-past-buffer.gltf", Kind::Gltf, E::Error, {"runs past buffer"}, "the indices view ends 1000 bytes past the buffer"},
             [](Gltf& t) { t.doc["bufferViews"][2]["byteLength"] = 1024; });
        mesh({"gltf-stride-too-small.gltf", Kind::Gltf, E::Error, {"byteStride"}, "byteStride 4 for VEC3 FLOAT positions"},
             [](Gltf& t) { t.doc["bufferViews"][0]["byteStride"] = 4; });
        mesh({"gltf-bad-component-type.gltf", Kind::Gltf, E::Error, {"componentType"}, "POSITION componentType 5130 (DOUBLE)"},
             [](Gltf& t) { t.doc["accessors"][0]["componentType"] = 5130; });
        mesh({"gltf-bad-mode.gltf", Kind::Gltf, E::Error, {"mode"}, "primitive mode 9"},
             [](Gltf& t) { t.doc["meshes"][0]["primitives"][0]["mode"] = 9; });
        mesh({"gltf-attribute-count-mismatch.gltf", Kind::Gltf, E::Error, {"elements, the others"},
              "NORMAL has 3 elements, POSITION 4"},
             [](Gltf& t) { t.doc["accessors"][1]["count"] = 3; });
        mesh({"gltf-bad-node-mesh.gltf", Kind::Gltf, E::Error, {"mesh is not a valid index"}, "nodes[0].mesh is 7 (one mesh)"},
             [](Gltf& t) { t.doc["nodes"][0]["mesh"] = 7; });
        mesh({"gltf-bad-scene-node.gltf", Kind::Gltf, E::Error, {"node 5", "nodes[5]"}, "the scene lists node 5 (one node)"},
             [](Gltf& t) { t.doc["scenes"][0]["nodes"] = {5}; });
        mesh({"gltf-data-uri-bad.gltf", Kind::Gltf, E::Error, {"data URI"}, "a data URI that is not base64"},
             [](Gltf&) {});  // edited after embedding, below
        mesh({"gltf-data-uri-short.gltf", Kind::Gltf, E::Error, {"data URI"}, "a data URI with fewer bytes than byteLength"},
             [](Gltf&) {});  // edited after embedding, below
        // info sorts a baked primitive's _PRT_<n> attributes by n with
        // std::stoi, which throws std::invalid_argument on _PRT_X: the
        // message is then "stoi", naming neither the file nor the cause.
        // Ignoring the odd attribute or refusing the file are both fine; an
        // error must still name the file.
        mesh({"gltf-prt-attribute-name.gltf", Kind::Gltf, E::Survives, {},
              "a primitive marked as baked by shbake (extras.shbake) with attributes _PRT_0 and _PRT_X (not _PRT_<n>)",
              {{"prt", E::Reads}}},
             [](Gltf& t) {
                 t.doc["meshes"][0]["primitives"][0]["extras"] = {{"shbake", {{"transfer", "shadowed"}}}};
                 t.doc["meshes"][0]["primitives"][0]["attributes"]["_PRT_0"] = 1;
                 t.doc["meshes"][0]["primitives"][0]["attributes"]["_PRT_X"] = 1;
             });
        // KHR_materials_ior outside its schema (0 or >= 1): the glossy
        // BRDF's Fresnel would be that of no real dielectric (brdf.h).
        // prt, evaluate and report load the scene's materials; info
        // describes the document without them.
        mesh({"gltf-material-ior-half.gltf", Kind::Gltf, E::Error, {"KHR_materials_ior.ior is 0.5, not 0 or >= 1"},
              "a material with KHR_materials_ior ior 0.5", {{"info", E::Reads}}},
             [](Gltf& t) {
                 t.doc["materials"] = {{{"extensions", {{"KHR_materials_ior", {{"ior", 0.5}}}}}}};
                 t.doc["meshes"][0]["primitives"][0]["material"] = 0;
             });
        // KHR_materials_anisotropy outside its range (README: strength 0..1),
        // and anisotropy on a primitive with neither TANGENT nor TEXCOORD_0
        // (issue 15 item 7: no tangent frame for the anisotropy direction):
        // the corpus's prt bakes diffuse transfer (no --brdf), which needs no
        // frame, and evaluate and report read no glossy transfer of it, so
        // every command must read it (material_cli_test has prt --brdf
        // material refuse it).
        mesh({"gltf-material-anisotropy-strong.gltf", Kind::Gltf, E::Error, {"anisotropyStrength is 1.5, outside 0..1"},
              "a material with KHR_materials_anisotropy anisotropyStrength 1.5", {{"info", E::Reads}}},
             [](Gltf& t) {
                 t.doc["materials"] = {{{"extensions", {{"KHR_materials_anisotropy", {{"anisotropyStrength", 1.5}}}}}}};
                 t.doc["meshes"][0]["primitives"][0]["material"] = 0;
             });
        mesh({"gltf-anisotropy-no-tangent-frame.gltf", Kind::Gltf, E::Survives, {},
              "anisotropy 0.5 on a primitive without TANGENT or TEXCOORD_0",
              {{"info", E::Reads}, {"prt", E::Reads}}},
             [](Gltf& t) {
                 t.doc["materials"] = {{{"pbrMetallicRoughness", {{"roughnessFactor", 0.5}, {"metallicFactor", 1.0}}},
                                        {"extensions", {{"KHR_materials_anisotropy", {{"anisotropyStrength", 0.5}}}}}}};
                 t.doc["meshes"][0]["primitives"][0]["material"] = 0;
                 t.doc["meshes"][0]["primitives"][0]["attributes"].erase("TEXCOORD_0");
                 t.doc["meshes"][0]["primitives"][0]["attributes"].erase("TANGENT");
             });
        // Glossy transfer (issue 15): the matrices a glossy-matrices
        // primitive names (lmax 1: 4 × 4 per vertex, 64 floats) are short, hold
        // a NaN, or claim an lmax above 8. Only evaluate reads them; prt bakes
        // again, info and report read the mesh.
        const auto glossy = [](Gltf& t, int lmax, std::size_t count, bool nan) {
            const std::size_t at = t.bin.size();
            for (std::size_t k = 0; k < 64; ++k) {
                const float x = nan && k == 5 ? std::numeric_limits<float>::quiet_NaN() : (k % 16) % 5 == 0 ? 1.0f : 0.0f;
                append(t.bin, &x, sizeof x);
            }
            t.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", 256}});
            t.doc["accessors"].push_back({{"bufferView", 3}, {"componentType", 5126}, {"count", count}, {"type", "SCALAR"}});
            t.doc["meshes"][0]["primitives"][0]["extras"] = {
                {"shbake",
                 {{"schema", "shbake-prt/1"}, {"encoding", "glossy-matrices"}, {"lmax", lmax}, {"precision", "float"},
                  {"mode", "shadowed"}, {"matrices", {{"accessor", 3}}}, {"brdf", {{"model", "phong=20"}}}}}};
        };
        const std::map<std::string, E> glossyReaders{{"prt", E::Reads}, {"info", E::Reads}, {"report", E::Reads}};
        mesh({"gltf-glossy-matrices-short.gltf", Kind::Gltf, E::Error, {"values; 4 vertices need 64"},
              "glossy matrices: 60 values for 4 vertices of lmax 1", glossyReaders},
             [glossy](Gltf& t) { glossy(t, 1, 60, false); });
        mesh({"gltf-glossy-matrices-nan.gltf", Kind::Gltf, E::Error, {"non-finite"}, "glossy matrices holding a NaN",
              glossyReaders},
             [glossy](Gltf& t) { glossy(t, 1, 64, true); });
        mesh({"gltf-glossy-lmax-huge.gltf", Kind::Gltf, E::Error, {"glossy transfer of lmax 40", "4 vertices need 11303044"},
              "glossy matrices claiming lmax 40 (1681 x 1681 per vertex)", glossyReaders},
             [glossy](Gltf& t) { glossy(t, 40, 64, false); });
        // Textured glossy materials (render_material.h): unshadowed glossy
        // transfer (M_p = I) with --brdf material whose metallicRoughnessTexture
        // names a texture the file does not have, or an image cut at half its
        // size. Only evaluate reads the textures for glossy transfer.
        const auto glossyTextured = [](Gltf& t, int texture) {
            t.doc["meshes"][0]["primitives"][0]["extras"] = {
                {"shbake",
                 {{"schema", "shbake-prt/1"}, {"encoding", "glossy-matrices"}, {"lmax", 1}, {"mode", "unshadowed"},
                  {"matrices", "identity"}, {"brdf", {{"model", "material"}}}}}};
            addTexcoord0(t);
            t.doc["materials"] = {{{"pbrMetallicRoughness", {{"metallicRoughnessTexture", {{"index", texture}}}}}}};
            t.doc["meshes"][0]["primitives"][0]["material"] = 0;
        };
        mesh({"gltf-glossy-texture-index.gltf", Kind::Gltf, E::Error, {"names texture 3, outside the file's 0 textures"},
              "glossy material transfer whose metallicRoughnessTexture index is 3 (no textures)", glossyReaders},
             [glossyTextured](Gltf& t) { glossyTextured(t, 3); });
        add({"gltf-glossy-texture-cut.gltf", Kind::Gltf, E::Error, {"metallicRoughnessTexture: textures[0]"},
             "glossy material transfer whose metallicRoughnessTexture is a data-URI PNG cut at half its size", glossyReaders},
            [glossyTextured](const Gen& g, const std::string& path) {
                Gltf t = tetrahedron();
                glossyTextured(t, 0);
                t.doc["images"] = {{{"uri", "data:image/png;base64," + fixtures::base64(g.png.substr(0, g.png.size() / 2))}}};
                t.doc["textures"] = {{{"source", 0}}};
                save(path, embedded(t));
            });
        // prt has nothing to bake; evaluate renders an empty frame and says why.
        mesh({"gltf-no-triangles.gltf", Kind::Gltf, E::Error, {"no triangle", "points"}, "only a points primitive",
              {{"info", E::Reads}, {"evaluate", E::Warning}}},
             [](Gltf& t) { t.doc["meshes"][0]["primitives"][0]["mode"] = 0; });
        mesh({"gltf-nan-position.gltf", Kind::Gltf, E::Error, {"non-finite"}, "a NaN vertex position", infoReads},
             [](Gltf& t) { put<float>(t.bin, 4, std::numeric_limits<float>::quiet_NaN()); });
        mesh({"gltf-node-cycle.gltf", Kind::Gltf, E::Error, {"cycle"},
              "node 0 -> node 1 -> node 0"},
             [](Gltf& t) { t.doc["nodes"] = {{{"mesh", 0}, {"children", {1}}}, {{"children", {0}}}}; });
        mesh({"gltf-node-two-parents.gltf", Kind::Gltf, E::Error, {"parent"},
              "40 levels of 2 nodes, each the child of both nodes above: 2^40 paths to the mesh (glTF 2.0 §3.5.3: "
              "nodes form strict trees)"},
             [](Gltf& t) {
                 json nodes = json::array();
                 for (int level = 0; level < 40; ++level)
                     for (int k = 0; k < 2; ++k)
                         nodes.push_back(level < 39 ? json{{"children", {2 * level + 2, 2 * level + 3}}} : json{{"mesh", 0}});
                 t.doc["nodes"] = nodes;
                 t.doc["scenes"][0]["nodes"] = {0, 1};
             });
        mesh({"gltf-node-chain.gltf", Kind::Gltf, E::Survives, {}, "a chain of 100000 nested nodes above the mesh"},
             [](Gltf& t) {
                 json nodes = json::array();
                 for (int i = 0; i < 100000 - 1; ++i) nodes.push_back({{"children", {i + 1}}});
                 nodes.push_back({{"mesh", 0}});
                 t.doc["nodes"] = nodes;
             });

        // ---- glTF: tolerated oddities (SPEC §4: skipped and counted) ---------
        mesh({"gltf-degenerate-triangles.gltf", Kind::Gltf, E::Warning, {"degenerate"},
              "two extra triangles: one repeats a vertex, one has three collinear vertices", infoReads},
             [](Gltf& t) {
                 // Vertices 4-6 on a line; triangles (0 0 1) and (4 5 6).
                 Gltf fresh;
                 const float p[7][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}, {0, 0, 0}, {0.5f, 0, 0}, {1, 0, 0}};
                 const std::uint16_t tri[18] = {0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2, 0, 0, 1, 4, 5, 6};
                 append(fresh.bin, p, sizeof p);
                 append(fresh.bin, tri, sizeof tri);
                 t.bin = fresh.bin;
                 t.doc["bufferViews"] = {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 84}},
                                         {{"buffer", 0}, {"byteOffset", 84}, {"byteLength", 36}}};
                 t.doc["accessors"] = {{{"bufferView", 0}, {"componentType", 5126}, {"count", 7}, {"type", "VEC3"}},
                                       {{"bufferView", 1}, {"componentType", 5123}, {"count", 18}, {"type", "SCALAR"}}};
                 t.doc["meshes"][0]["primitives"][0] = {{"attributes", {{"POSITION", 0}}}, {"indices", 1}};
             });
        mesh({"gltf-zero-normals.gltf", Kind::Gltf, E::Warning, {"normals"}, "two NORMAL values are (0, 0, 0), one is NaN",
              infoReads},
             [](Gltf& t) {
                 for (int k = 0; k < 3; ++k) put<float>(t.bin, 48 + 4 * k, 0.0f), put<float>(t.bin, 60 + 4 * k, 0.0f);
                 put<float>(t.bin, 72, std::numeric_limits<float>::quiet_NaN());
             });

        // ---- glTF: files and URIs -------------------------------------------
        // Each URI that leaves the folder names a file that exists (written
        // beside the corpus folder), so refusing it is the policy, not a
        // missing file.
        auto external = [&](const std::string& name, const std::string& about, std::vector<std::string> causes,
                            std::function<std::string(const Gen&)> uri) {
            add({name, Kind::Gltf, E::Error, std::move(causes), about}, [uri](const Gen& g, const std::string& path) {
                Gltf t = tetrahedron();
                t.doc["buffers"][0]["uri"] = uri(g);
                save(path, t.doc.dump());
            });
        };
        const std::vector<std::string> leaves = {"leaves the input's folder"};
        external("gltf-missing-buffer.gltf", "the buffer file does not exist", {"missing buffer file"},
                 [](const Gen&) { return "no-such-file.bin"; });
        external("gltf-buffer-short.gltf", "the buffer file is shorter than byteLength", {"byteLength says"},
                 [](const Gen&) { return "good/short.bin"; });
        external("gltf-uri-parent.gltf", "buffer uri ../outside.bin (the file exists)", leaves,
                 [](const Gen&) { return "../outside.bin"; });
        external("gltf-uri-nested-parent.gltf", "buffer uri good/../../outside.bin", leaves,
                 [](const Gen&) { return "good/../../outside.bin"; });
        external("gltf-uri-percent-parent.gltf", "buffer uri %2E%2E/outside.bin (../ percent-encoded)", leaves,
                 [](const Gen&) { return "%2E%2E/outside.bin"; });
        external("gltf-uri-absolute.gltf", "buffer uri is the absolute path of outside.bin", leaves, [](const Gen& g) {
            return fs::absolute(fs::path(g.dir).parent_path() / "outside.bin").lexically_normal().string();
        });
        external("gltf-uri-file-scheme.gltf", "buffer uri file:///.../outside.bin", leaves, [](const Gen& g) {
            return "file://" + fs::absolute(fs::path(g.dir).parent_path() / "outside.bin").lexically_normal().string();
        });
        external("gltf-uri-http.gltf", "buffer uri http://example.com/tetrahedron.bin (never fetched)", {"unsupported URI"},
                 [](const Gen&) { return "http://example.com/tetrahedron.bin"; });
        mesh({"gltf-image-uri-parent.gltf", Kind::Gltf, E::Error, leaves, "an image uri ../outside.png (the file exists)"},
             [](Gltf& t) {
                 t.doc["images"] = {{{"uri", "../outside.png"}}};
                 t.doc["textures"] = {{{"source", 0}}};
                 t.doc["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
                 t.doc["meshes"][0]["primitives"][0]["material"] = 0;
             });

        // OpenImageIO's PNG reader lets libpng print its own stderr line and
        // leak on a damaged PNG (found by fuzz_gltf); textures are checked
        // with libpng first and skipped with a warning.
        add({"gltf-texture-png-cut.gltf", Kind::Gltf, E::Warning, {"PNG read error"},
             "a data-URI PNG base colour texture cut at half its size",
             {{"info", E::Reads}, {"prt", E::Reads}}},
            [](const Gen& g, const std::string& path) {
                Gltf t = tetrahedron();
                addTexcoord0(t);
                t.doc["images"] = {{{"uri", "data:image/png;base64," + fixtures::base64(g.png.substr(0, g.png.size() / 2))}}};
                t.doc["textures"] = {{{"source", 0}}};
                t.doc["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
                t.doc["meshes"][0]["primitives"][0]["material"] = 0;
                save(path, embedded(t));
            });

        // ---- glTF: Draco ----------------------------------------------------
        gltf({"draco-corrupt.glb", Kind::Gltf, E::Error, {"corrupt Draco data", "Draco"},
              "suzanne-draco.glb with 256 bytes of its Draco stream's symbol data zeroed"},
             [](const Gen& g) {
                 Gltf s = readGlb(g.samples + "/suzanne-draco.glb");
                 for (int i = 0; i < 256; ++i) s.bin[4000 + i] = 0;
                 return glb(s.doc, s.bin);
             });
        gltf({"draco-truncated.glb", Kind::Gltf, E::Error, {"corrupt Draco data"}, "suzanne's Draco bufferView cut to 100 bytes"},
             [](const Gen& g) {
                 Gltf s = readGlb(g.samples + "/suzanne-draco.glb");
                 s.doc["bufferViews"][0]["byteLength"] = 100;
                 return glb(s.doc, s.bin);
             });
        gltf({"draco-huge-faces.glb", Kind::Gltf, E::Error, {"--max-vertices", "Draco stream claims"},
              "suzanne's Draco header claims 10^9 triangles (its accessors say 14842); decoding allocates ~21 GB "
              "before finding the data short"},
             [](const Gen& g) { return suzanneWithDracoCounts(g.samples, 1000000000, 1000000000); });
        gltf({"draco-index-count-mismatch.glb", Kind::Gltf, E::Error, {"accessors[0]"},
              "suzanne's indices accessor says 999 indices, the Draco mesh has 44526"},
             [](const Gen& g) {
                 Gltf s = readGlb(g.samples + "/suzanne-draco.glb");
                 s.doc["accessors"][0]["count"] = 999;
                 return glb(s.doc, s.bin);
             });
        gltf({"draco-vertex-count-mismatch.glb", Kind::Gltf, E::Error, {"accessors[1]", "accessors[2]"},
              "suzanne's POSITION and NORMAL accessors say 100 vertices, the Draco mesh has 7503"},
             [](const Gen& g) {
                 Gltf s = readGlb(g.samples + "/suzanne-draco.glb");
                 s.doc["accessors"][1]["count"] = 100;
                 s.doc["accessors"][2]["count"] = 100;
                 return glb(s.doc, s.bin);
             });

        // ---- glTF: EXT_meshopt_compression (tests/meshopt_fixture.h) --------
        auto meshopt = [&](Case c, std::function<void(fixtures::MeshoptGlb&)> edit) {
            c.kind = Kind::Gltf;
            add(std::move(c), [edit](const Gen&, const std::string& path) {
                fixtures::MeshoptGlb m = fixtures::meshoptSphere();
                edit(m);
                save(path, fixtures::glbBytes(m.doc, m.bin));
            });
        };
        auto meshoptExt = [](fixtures::MeshoptGlb& m, int view) -> json& {
            return m.doc["bufferViews"][view]["extensions"]["EXT_meshopt_compression"];
        };
        meshopt({"meshopt-sphere.glb", Kind::Gltf, E::Reads, {}, "a sphere compressed with EXT_meshopt_compression, every mode"},
                [](fixtures::MeshoptGlb&) {});
        meshopt({"meshopt-claims-256mib.glb", Kind::Gltf, E::Error, {"64:1"},
                 "a meshopt vertex stream of 16 bytes claiming 2^20 vertices of 256 bytes"},
                [meshoptExt](fixtures::MeshoptGlb& m) {
                    json& e = meshoptExt(m, 2);
                    e["byteLength"] = 16, e["count"] = 1 << 20, e["byteStride"] = 256;
                    m.doc["bufferViews"][2]["byteLength"] = std::uint64_t(1) << 28;
                    m.doc["bufferViews"][2]["byteStride"] = 252;
                });
        meshopt({"meshopt-fallback-huge.glb", Kind::Gltf, E::Error, {"more than its compressed bufferViews decode to"},
                 "the fallback buffer claims 2^40 bytes"},
                [](fixtures::MeshoptGlb& m) { m.doc["buffers"][1]["byteLength"] = std::uint64_t(1) << 40; });
        meshopt({"meshopt-corrupt.glb", Kind::Gltf, E::Error, {"corrupt EXT_meshopt_compression data"},
                 "the position stream's header byte says codec version 1"},
                [meshoptExt](fixtures::MeshoptGlb& m) { m.bin[meshoptExt(m, 0)["byteOffset"].get<std::size_t>()] = char(0xa1); });
        meshopt({"meshopt-truncated.glb", Kind::Gltf, E::Error, {"corrupt EXT_meshopt_compression data"},
                 "the triangle stream cut to 8 bytes"},
                [meshoptExt](fixtures::MeshoptGlb& m) { meshoptExt(m, 3)["byteLength"] = 8; });
        meshopt({"meshopt-bad-mode.glb", Kind::Gltf, E::Error, {"mode"}, "mode \"LINES\""},
                [meshoptExt](fixtures::MeshoptGlb& m) { meshoptExt(m, 0)["mode"] = "LINES"; });
        meshopt({"meshopt-plain-view-in-fallback.glb", Kind::Gltf, E::Error, {"fallback buffer without data"},
                 "an uncompressed bufferView in the fallback buffer"},
                [](fixtures::MeshoptGlb& m) { m.doc["bufferViews"][2].erase("extensions"); });
        meshopt({"gltf-requires-basisu.glb", Kind::Gltf, E::Error, {"requires the extension KHR_texture_basisu"},
                 "extensionsRequired names KHR_texture_basisu, which shbake cannot read"},
                [](fixtures::MeshoptGlb& m) { m.doc["extensionsRequired"].push_back("KHR_texture_basisu"); });

        // ---- OpenVDB density grids (volume --density, issue 17) ------------
        auto vdb = [](std::vector<float> density) {
            return [density](const Gen&, const std::string& path) {
                DensityGrid d;
                d.size = {2, 2, 2};
                d.boundsMax = {1, 1, 1};
                d.density = density;
                writeVdbDensity(path, d);
            };
        };
        const float nan = std::numeric_limits<float>::quiet_NaN();
        add({"vdb-negative.vdb", Kind::Density, E::Error, {"not a finite value >= 0"}, "a voxel of density -1"},
            vdb({1, 1, 1, -1, 1, 1, 1, 1}));
        add({"vdb-nan.vdb", Kind::Density, E::Error, {"not a finite value >= 0"}, "a NaN voxel"}, vdb({1, 1, 1, 1, nan, 1, 1, 1}));
        add({"vdb-zero.vdb", Kind::Density, E::Reads, {}, "2x2x2 voxels of density 0 (nothing to shadow)"},
            vdb(std::vector<float>(8, 0.0f)));
        add({"vdb-text.vdb", Kind::Density, E::Error, {"not a readable OpenVDB file"}, "a text file named .vdb"},
            bytes([](const Gen&) { return Bytes("not an OpenVDB file, only text long enough to pass for a header\n"); }));
        add({"vdb-empty.vdb", Kind::Density, E::Error, {"not a readable OpenVDB file"}, "0 bytes"},
            bytes([](const Gen&) { return Bytes(); }));
        add({"vdb-cut.vdb", Kind::Density, E::Error, {"not a readable OpenVDB file"}, "a 2x2x2 grid cut at half its size"},
            [vdb](const Gen& g, const std::string& path) {
                vdb(std::vector<float>(8, 1.0f))(g, path);
                const Bytes whole = slurp(path);
                save(path, whole.substr(0, whole.size() / 2));
            });
        add({"exr-named.vdb", Kind::Density, E::Error, {"not a readable OpenVDB file"}, "an OpenEXR file named .vdb"},
            bytes([](const Gen& g) { return g.exr; }));

        // ---- per-texel bakes (prt --per-texel, issue 16): tests/texel_fixture.h
        auto texel = [&](Case c, fixtures::BoxOnPlaneFaults faults) {
            c.kind = Kind::Texel;
            add(std::move(c), [faults](const Gen&, const std::string& path) { fixtures::writeBoxOnPlane(path, 1, faults); });
        };
        texel({"texel-no-uvs.gltf", Kind::Texel, E::Error, {"meshes[0].primitives[0] (node 0) has no TEXCOORD_n for a per-texel bake"},
               "the box on a plane without TEXCOORD attributes"},
              {.noUvs = true});
        texel({"texel-no-uv5.gltf", Kind::Texel, E::Error, {"meshes[0].primitives[0] (node 0) has no TEXCOORD_5 for a per-texel bake"},
               "--uv 5 on a mesh with TEXCOORD_0 and _1", {}, {"--uv", "5", "--texture-size", "16", "--lmax", "1"}},
              {});
        texel({"texel-uv-outside.gltf", Kind::Texel, E::Error,
               {"TEXCOORD_1 of vertex 0 is (0.000000, 1.500000), outside [0, 1] (a per-texel bake does not wrap UVs)"},
               "TEXCOORD_1 scaled by 1.5"},
              {.uvScale = 1.5});
        texel({"texel-uv-nan.gltf", Kind::Texel, E::Error, {"TEXCOORD_1 of vertex 0 is (nan, 1.000000), outside [0, 1]"},
               "a NaN TEXCOORD_1"},
              {.nanUv = true});
        // 64 instances of the box and the ground at 16384² and lmax 8 (81
        // coefficients): 65 × 2^28 texels × at least 1048 bytes, over 16 TiB,
        // more than any machine's memory.
        texel({"texel-oversize.gltf", Kind::Texel, E::Error, {"MiB of memory: use a smaller --texture-size or --lmax"},
               "--texture-size 16384 --lmax 8 on 64 instances", {}, {"--texture-size", "16384", "--lmax", "8"}},
              {.boxInstances = 64});
        // Glossy per texel (texel_glossy.h): 81² floats a texel at lmax 8,
        // 2 × 2^28 texels at 16384², over 10 PiB, refused before the
        // samples are made.
        texel({"texel-glossy-oversize.gltf", Kind::Texel, E::Error,
               {"a glossy per-texel bake at --texture-size 16384 needs"}, "--brdf phong=20 --texture-size 16384 --lmax 8", {},
               {"--texture-size", "16384", "--lmax", "8", "--brdf", "phong=20"}},
              {});
        // ---- MERL measured BRDFs (prt --brdf measured=FILE, issue 15) -----
        auto merl = [](std::vector<std::int32_t> dims, std::size_t doubles, double fill, std::size_t nanAt = SIZE_MAX) {
            return [=](const Gen&, const std::string& path) {
                Bytes b;
                for (std::int32_t d : dims) b.append(reinterpret_cast<const char*>(&d), 4);
                std::vector<double> v(doubles, fill);
                if (nanAt < v.size()) v[nanAt] = std::numeric_limits<double>::quiet_NaN();
                b.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
                save(path, b);
            };
        };
        const std::size_t merlValues = 3 * 90 * 90 * 180;
        add({"merl-empty.binary", Kind::Brdf, E::Error, {"shorter than its 12-byte header"}, "0 bytes"}, merl({}, 0, 0));
        add({"merl-header-cut.binary", Kind::Brdf, E::Error, {"shorter than its 12-byte header"}, "8 of the 12 header bytes"},
            merl({90, 90}, 0, 0));
        add({"merl-dims.binary", Kind::Brdf, E::Error, {"dimensions 90x90x360"}, "dimensions 90x90x360 (not the format's)"},
            merl({90, 90, 360}, 64, 1));
        add({"merl-huge-dims.binary", Kind::Brdf, E::Error, {"dimensions 2147483647x90x180"}, "an absurd first dimension"},
            merl({2147483647, 90, 180}, 64, 1));
        add({"merl-cut.binary", Kind::Brdf, E::Error, {"truncated"}, "the table cut at half its size"},
            merl({90, 90, 180}, merlValues / 2, 1));
        add({"merl-long.binary", Kind::Brdf, E::Error, {"bytes after"}, "one double more than the table"},
            merl({90, 90, 180}, merlValues + 1, 1));
        add({"merl-nan.binary", Kind::Brdf, E::Error, {"is not finite"}, "a NaN in the blue table"},
            merl({90, 90, 180}, merlValues, 1, merlValues - 5));
        add({"merl-text.binary", Kind::Brdf, E::Error, {"dimensions"}, "a text file"},
            bytes([](const Gen&) { return Bytes("not a MERL BRDF, only text long enough to pass for a header\n"); }));
        return v;
    }();
    return all;
}

}  // namespace

const std::vector<Case>& cases() {
    static const std::vector<Case> all = [] {
        std::vector<Case> v;
        for (const Entry& e : entries()) v.push_back(e.c);
        return v;
    }();
    return all;
}

void writeCorpus(const std::string& dir, const std::string& samples) {
    Gen g{dir, samples, {}, {}, {}, {}, {}};
    const std::string good = dir + "/good";
    fs::create_directories(good);
    writeImage(good + "/base.exr", 64, 32, pattern(64, 32), {OIIO::TypeFloat, "zip"});
    writeImage(good + "/base-tiled.exr", 64, 32, pattern(64, 32), {OIIO::TypeFloat, "zip", 16});
    writeImage(good + "/base.hdr", 64, 32, pattern(64, 32));
    writeImage(good + "/base.png", 64, 32, pattern(64, 32), {OIIO::TypeUInt8, ""});
    writeImage(good + "/base.jpg", 64, 32, pattern(64, 32), {OIIO::TypeUInt8, ""});
    g.exr = slurp(good + "/base.exr");
    g.exrTiled = slurp(good + "/base-tiled.exr");
    g.hdr = slurp(good + "/base.hdr");
    g.png = slurp(good + "/base.png");
    g.jpg = slurp(good + "/base.jpg");
    // The good inputs of two-input commands, and the files URIs point at.
    fs::copy_file(good + "/base.exr", good + "/" + kGoodProbe, fs::copy_options::overwrite_existing);
    save(good + "/" + kGoodSh, goodSh().dump(2));
    save(good + "/" + kGoodMesh, embedded(tetrahedron()));
    fixtures::writeBoxOnPlane(good + "/" + kGoodTexel, 1);
    {
        DensityGrid d;
        d.size = {2, 2, 2};
        d.boundsMax = {1, 1, 1};
        d.density.assign(8, 1.0f);
        writeVdbDensity(good + "/" + kGoodDensity, d);
    }
    {
        const std::int32_t dims[3] = {90, 90, 180};
        Bytes merl(reinterpret_cast<const char*>(dims), sizeof dims);
        const std::vector<double> v(3 * 90 * 90 * 180, 150.0);  // 0.1/sr red (scale 1/1500)
        merl.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double));
        save(good + "/" + kGoodBrdf, merl);
    }
    save(good + "/short.bin", tetrahedron().bin.substr(0, 40));
    const fs::path parent = fs::path(dir).parent_path();
    save((parent / "outside.bin").string(), tetrahedron().bin);
    fs::copy_file(good + "/base.png", parent / "outside.png", fs::copy_options::overwrite_existing);

    for (const Entry& e : entries()) {
        const std::string path = g.path(e.c.name);
        try {
            e.write(g, path);
        } catch (const std::exception& ex) {
            throw std::runtime_error("cannot make corpus case " + e.c.name + ": " + ex.what());
        }
    }
    // Edits that need the finished file.
    {
        std::string s = slurp(g.path("gltf-data-uri-bad.gltf"));
        const std::size_t at = s.find(";base64,") + 8;
        s.replace(at, 8, "!!!!****");
        save(g.path("gltf-data-uri-bad.gltf"), s);
        s = slurp(g.path("gltf-data-uri-short.gltf"));
        const std::size_t start = s.find(";base64,") + 8, end = s.find('"', start);
        s.erase(start + (end - start) / 2, (end - start) / 2 / 4 * 4);
        save(g.path("gltf-data-uri-short.gltf"), s);
    }
    fs::resize_file(g.path("glb-over-4gib.glb"), (std::uintmax_t(4) << 30) + 1);
}

}  // namespace shbake::corpus
