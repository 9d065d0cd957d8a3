// The default scene of a glTF file as world-space triangles (scene.h).
//
// Accessors are read as glTF 2.0 §3.6.2 says: any byteStride, sparse
// substitution, and the normalized integer types of KHR_mesh_quantization
// turned into floats (signed c/(2^(b-1)-1) clamped at -1, unsigned c/(2^b-1));
// non-normalized integers are converted as they are (quantized positions rely
// on the node transform to scale them back).
#include "shbake/mesh/scene.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <numbers>


#include "core/format.h"
#include "probe/image_source.h"
#include "shbake/core/error.h"
#include "mesh/tinygltf.h"

namespace shbake {
namespace {

constexpr std::uint64_t kMaxTexturePixels = 1ull << 28;

std::string str(std::int64_t v) { return std::to_string(v); }

// The cofactor matrix of the upper 3×3 (the inverse transpose times the
// determinant): it maps normals, and keeps working for singular transforms.
std::array<double, 9> normalMatrix(const Mat4& m, double& det) {
    auto a = [&](int r, int c) { return m[r][c]; };
    std::array<double, 9> n;  // row-major
    n[0] = a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1);
    n[1] = a(1, 2) * a(2, 0) - a(1, 0) * a(2, 2);
    n[2] = a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0);
    n[3] = a(0, 2) * a(2, 1) - a(0, 1) * a(2, 2);
    n[4] = a(0, 0) * a(2, 2) - a(0, 2) * a(2, 0);
    n[5] = a(0, 1) * a(2, 0) - a(0, 0) * a(2, 1);
    n[6] = a(0, 1) * a(1, 2) - a(0, 2) * a(1, 1);
    n[7] = a(0, 2) * a(1, 0) - a(0, 0) * a(1, 2);
    n[8] = a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0);
    det = a(0, 0) * n[0] + a(0, 1) * n[1] + a(0, 2) * n[2];
    return n;
}

// One component of an accessor as a float (normalized integers mapped to
// [-1, 1] or [0, 1]).
double component(const unsigned char* p, int type, bool normalized) {
    switch (type) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
            float f;
            std::memcpy(&f, p, 4);
            return f;
        }
        case TINYGLTF_COMPONENT_TYPE_BYTE: {
            const double c = static_cast<int8_t>(*p);
            return normalized ? std::max(c / 127.0, -1.0) : c;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? *p / 255.0 : *p;
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
            int16_t c;
            std::memcpy(&c, p, 2);
            return normalized ? std::max(c / 32767.0, -1.0) : c;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
            uint16_t c;
            std::memcpy(&c, p, 2);
            return normalized ? c / 65535.0 : c;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
            uint32_t c;
            std::memcpy(&c, p, 4);
            return normalized ? c / 4294967295.0 : c;
        }
        default: return 0;  // gltf.cpp refuses other component types
    }
}

class Reader {
public:
    Reader(const GltfModel& m) : gm_(m), model_(m.model) {}

    // Accessor k as count × n doubles (n = its component count), sparse
    // values substituted. gltf.cpp checked every range read here.
    std::vector<double> floats(int k, int& n) const {
        const tinygltf::Accessor& a = model_.accessors[k];
        n = tinygltf::GetNumComponentsInType(a.type);
        const size_t size = tinygltf::GetComponentSizeInBytes(a.componentType);
        std::vector<double> out(a.count * n, 0.0);
        if (a.bufferView >= 0) {
            const tinygltf::BufferView& v = model_.bufferViews[a.bufferView];
            const unsigned char* base = model_.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset;
            const size_t stride = v.byteStride ? v.byteStride : size * n;
            for (size_t i = 0; i < a.count; ++i)
                for (int c = 0; c < n; ++c) out[i * n + c] = component(base + i * stride + c * size, a.componentType, a.normalized);
        }
        if (a.sparse.isSparse) {
            const auto& s = a.sparse;
            const tinygltf::BufferView& iv = model_.bufferViews[s.indices.bufferView];
            const tinygltf::BufferView& vv = model_.bufferViews[s.values.bufferView];
            const unsigned char* ip = model_.buffers[iv.buffer].data.data() + iv.byteOffset + s.indices.byteOffset;
            const unsigned char* vp = model_.buffers[vv.buffer].data.data() + vv.byteOffset + s.values.byteOffset;
            const size_t isize = tinygltf::GetComponentSizeInBytes(s.indices.componentType);
            for (int j = 0; j < s.count; ++j) {
                uint32_t index = 0;
                std::memcpy(&index, ip + j * isize, isize);
                if (index >= a.count) throw Error(gm_.path, "accessors[" + str(k) + "].sparse index " + str(index) + " is out of range");
                for (int c = 0; c < n; ++c)
                    out[index * n + c] = component(vp + (j * n + c) * size, a.componentType, a.normalized);
            }
        }
        return out;
    }

    // The index list of a primitive (checked against the vertex count by gltf.cpp).
    std::vector<uint32_t> indices(int k) const {
        const tinygltf::Accessor& a = model_.accessors[k];
        int n = 0;
        const std::vector<double> v = floats(k, n);  // integer values are exact in double
        std::vector<uint32_t> out(v.size());
        for (size_t i = 0; i < v.size(); ++i) out[i] = static_cast<uint32_t>(v[i]);
        (void)a;
        return out;
    }

private:
    const GltfModel& gm_;
    const tinygltf::Model& model_;
};

const char* kModeNames[] = {"points", "lines", "line_loop", "line_strip", "triangles", "triangle_strip", "triangle_fan"};

// The corners of each triangle of a primitive, as glTF 2.0 §3.7.2.1 orders
// them for lists, strips and fans.
std::vector<uint32_t> triangleCorners(int mode, const std::vector<uint32_t>& e) {
    std::vector<uint32_t> t;
    const size_t n = e.size();
    if (mode == TINYGLTF_MODE_TRIANGLES) {
        t.assign(e.begin(), e.begin() + n / 3 * 3);
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        for (size_t i = 0; i + 2 < n; ++i) {
            const size_t odd = i % 2;
            t.insert(t.end(), {e[i], e[i + 1 + odd], e[i + 2 - odd]});
        }
    } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
        for (size_t i = 0; i + 2 < n; ++i) t.insert(t.end(), {e[i + 1], e[i + 2], e[0]});
    }
    return t;
}

// Angle-weighted vertex normals (Thürmer & Wüthrich 1998): each triangle
// adds its unit normal times its angle at the vertex. `sign` is -1 under a
// mirroring transform, where glTF's front faces turn clockwise.
std::vector<Vec3> angleWeightedNormals(const std::vector<Float3>& p, const std::vector<uint32_t>& tri, double sign) {
    std::vector<Vec3> n(p.size(), Vec3{0, 0, 0});
    for (size_t t = 0; t < tri.size(); t += 3) {
        const Vec3 v[3] = {toVec3(p[tri[t]]), toVec3(p[tri[t + 1]]), toVec3(p[tri[t + 2]])};
        Vec3 f = cross(sub(v[1], v[0]), sub(v[2], v[0]));
        const double len = length(f);
        if (!(len > 0)) continue;
        for (double& c : f) c *= sign / len;
        for (int k = 0; k < 3; ++k) {
            const Vec3 e1 = sub(v[(k + 1) % 3], v[k]), e2 = sub(v[(k + 2) % 3], v[k]);
            const double angle = std::atan2(length(cross(e1, e2)), dot(e1, e2));
            for (int c = 0; c < 3; ++c) n[tri[t + k]][c] += angle * f[c];
        }
    }
    return n;
}

struct Builder {
    const GltfModel& gm;
    const tinygltf::Model& model;
    Reader reader;
    Scene scene;
    int defaultMaterial = 0;   // primitive instances without a material
    int metallicTextures = 0;  // ... with a metallicRoughnessTexture that is not read

    [[noreturn]] void fail(const std::string& cause) const { throw Error(gm.path, cause); }

    void primitive(int nodeIndex, const Mat4& world, int meshIndex, int primIndex) {
        const tinygltf::Node& node = model.nodes[nodeIndex];
        const tinygltf::Primitive& prim = model.meshes[meshIndex].primitives[primIndex];
        const std::string where = "meshes[" + str(meshIndex) + "].primitives[" + str(primIndex) + "]";
        if (prim.mode < TINYGLTF_MODE_TRIANGLES) {
            ++scene.skippedPrimitives;
            scene.warnings.push_back(gm.path + ": " + where + " (node " + str(nodeIndex) + ") is " + kModeNames[prim.mode] +
                                     ", not triangles: skipped");
            return;
        }
        auto position = prim.attributes.find("POSITION");
        if (position == prim.attributes.end()) {
            ++scene.skippedPrimitives;
            scene.warnings.push_back(gm.path + ": " + where + " has no POSITION: skipped");
            return;
        }
        ScenePrimitive out;
        out.node = nodeIndex, out.mesh = meshIndex, out.primitive = primIndex;
        out.nodeName = node.name;
        out.world = world;
        int n = 0;
        const std::vector<double> pos = reader.floats(position->second, n);
        if (n != 3) fail(where + ": POSITION is not VEC3");
        const size_t count = pos.size() / 3;
        out.positions.resize(count);
        for (size_t i = 0; i < count; ++i) {
            const Vec3 w = transformPoint(world, {pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]});
            for (int c = 0; c < 3; ++c) {
                if (!std::isfinite(w[c]) || std::abs(w[c]) > 3.0e38)
                    fail(where + ": vertex " + str(i) + " has a non-finite world position");
                out.positions[i][c] = static_cast<float>(w[c]);
            }
        }

        // Triangles, without the degenerate ones.
        std::vector<uint32_t> elements;
        if (prim.indices >= 0) elements = reader.indices(prim.indices);
        else {
            elements.resize(count);
            for (size_t i = 0; i < count; ++i) elements[i] = static_cast<uint32_t>(i);
        }
        const std::vector<uint32_t> corners = triangleCorners(prim.mode, elements);
        out.triangles.reserve(corners.size());
        for (size_t t = 0; t < corners.size(); t += 3) {
            const uint32_t a = corners[t], b = corners[t + 1], c = corners[t + 2];
            const bool repeated = a == b || b == c || a == c;
            if (repeated ||
                !(length(cross(sub(toVec3(out.positions[b]), toVec3(out.positions[a])),
                               sub(toVec3(out.positions[c]), toVec3(out.positions[a])))) > 0)) {
                ++scene.degenerateTriangles;
                continue;
            }
            out.triangles.insert(out.triangles.end(), {a, b, c});
        }

        // Normals: the file's, mapped by the cofactor matrix; computed where
        // missing, zero or non-finite.
        double det = 0;
        const std::array<double, 9> nm = normalMatrix(world, det);
        const double sign = det < 0 ? -1.0 : 1.0;
        std::vector<Vec3> computed;
        auto computedNormal = [&](size_t i) {
            if (computed.empty()) computed = angleWeightedNormals(out.positions, out.triangles, sign);
            const Vec3& v = computed[i];
            const double len = length(v);
            return len > 0 ? Float3{float(v[0] / len), float(v[1] / len), float(v[2] / len)} : Float3{0, 1, 0};
        };
        out.normals.resize(count);
        auto normal = prim.attributes.find("NORMAL");
        if (normal != prim.attributes.end()) {
            const std::vector<double> nv = reader.floats(normal->second, n);
            if (n != 3) fail(where + ": NORMAL is not VEC3");
            for (size_t i = 0; i < count; ++i) {
                const Vec3 l{nv[3 * i], nv[3 * i + 1], nv[3 * i + 2]};
                const Vec3 w{nm[0] * l[0] + nm[1] * l[1] + nm[2] * l[2], nm[3] * l[0] + nm[4] * l[1] + nm[5] * l[2],
                             nm[6] * l[0] + nm[7] * l[1] + nm[8] * l[2]};
                const double len = length(w);
                if (len > 0 && std::isfinite(len)) {
                    // The cofactor matrix is the inverse transpose times det;
                    // dividing by the length removes |det|, not its sign.
                    const double s = (det < 0 ? -1.0 : 1.0) / len;
                    out.normals[i] = {float(w[0] * s), float(w[1] * s), float(w[2] * s)};
                } else {
                    out.normals[i] = computedNormal(i);
                    ++scene.zeroNormals;
                }
            }
        } else {
            out.normalsComputed = true;
            for (size_t i = 0; i < count; ++i) out.normals[i] = computedNormal(i);
        }

        if (auto uv = prim.attributes.find("TEXCOORD_0"); uv != prim.attributes.end()) out.uv0 = texcoords(uv->second, where);
        for (const auto& [name, accessor] : prim.attributes) {
            if (!name.starts_with("TEXCOORD_") || name.size() > 12 || name.find_first_not_of("0123456789", 9) != std::string::npos)
                continue;
            const std::size_t set = std::stoul(name.substr(9));
            if (out.uvSets.size() <= set) out.uvSets.resize(set + 1);
            out.uvSets[set] = texcoords(accessor, where);
            if (out.uvSets[set].size() != count) fail(where + ": " + name + " has a value count other than POSITION's");
        }
        if (auto tangent = prim.attributes.find("TANGENT"); tangent != prim.attributes.end()) {
            const std::vector<double> tv = reader.floats(tangent->second, n);
            if (n != 4) fail(where + ": TANGENT is not VEC4");
            out.tangents.resize(count);
            for (size_t i = 0; i < count; ++i) {
                const Vec3 w = transformDirection(world, {tv[4 * i], tv[4 * i + 1], tv[4 * i + 2]});
                const double len = length(w);
                const double k = len > 0 && std::isfinite(len) ? 1 / len : 0;  // a zero tangent stays zero
                out.tangents[i] = {float(w[0] * k), float(w[1] * k), float(w[2] * k), tv[4 * i + 3] < 0 ? -1.0f : 1.0f};
            }
        }
        out.material = prim.material;
        if (prim.material < 0) {
            // glTF 2.0 §3.9.6: the default material is metallic 1, roughness 1.
            out.metallicFactor = 1;
            ++defaultMaterial;
        } else {
            const tinygltf::Material& material = model.materials[prim.material];
            const tinygltf::PbrMetallicRoughness& pbr = material.pbrMetallicRoughness;
            for (int c = 0; c < 4 && c < int(pbr.baseColorFactor.size()); ++c) out.baseColorFactor[c] = float(pbr.baseColorFactor[c]);
            out.metallicFactor = float(std::clamp(pbr.metallicFactor, 0.0, 1.0));
            out.roughnessFactor = float(std::clamp(pbr.roughnessFactor, 0.0, 1.0));
            out.doubleSided = material.doubleSided;
            dielectricExtensions(material, "materials[" + str(prim.material) + "]", out);
            anisotropyExtension(material, "materials[" + str(prim.material) + "]", out);
            if (pbr.metallicRoughnessTexture.index >= 0 && out.metallicFactor > 0) ++metallicTextures;
            if (material.normalTexture.index >= 0 && material.normalTexture.index < int(model.textures.size())) {
                out.normalTexture = material.normalTexture.index;
                out.normalTexCoord = material.normalTexture.texCoord;
                out.normalScale = float(material.normalTexture.scale);
            }
            const int texture = pbr.baseColorTexture.index;
            if (texture >= 0 && texture < int(model.textures.size())) {
                out.baseColorTexture = texture;
                out.baseColorTexCoord = pbr.baseColorTexture.texCoord;
                const std::string name = "TEXCOORD_" + str(out.baseColorTexCoord);
                auto uv = prim.attributes.find(name);
                if (uv == prim.attributes.end()) {
                    scene.warnings.push_back(gm.path + ": " + where + " has no " + name + " for its base colour texture: ignored");
                    out.baseColorTexture = -1;
                } else if (out.baseColorTexCoord != 0) {
                    out.baseColorUv = texcoords(uv->second, where);
                }
            }
        }
        scene.primitives.push_back(std::move(out));
    }

    // KHR_materials_ior's ior and KHR_materials_specular's factors, checked
    // against the extensions' schemas (ior 0 or >= 1; specularFactor 0..1;
    // specularColorFactor three numbers >= 0).
    void dielectricExtensions(const tinygltf::Material& material, const std::string& mw, ScenePrimitive& out) const {
        auto number = [&](const tinygltf::Value& v, const std::string& what) {
            if (!v.IsNumber() || !std::isfinite(v.GetNumberAsDouble())) fail(mw + ".extensions." + what + " is not a number");
            return v.GetNumberAsDouble();
        };
        if (auto e = material.extensions.find("KHR_materials_ior"); e != material.extensions.end() && e->second.Has("ior")) {
            const double ior = number(e->second.Get("ior"), "KHR_materials_ior.ior");
            if (!(ior == 0 || ior >= 1)) fail(mw + ".extensions.KHR_materials_ior.ior is " + formatNumber("%g", ior) + ", not 0 or >= 1");
            out.ior = float(ior);
        }
        auto e = material.extensions.find("KHR_materials_specular");
        if (e == material.extensions.end()) return;
        const std::string sw = "KHR_materials_specular.";
        if (e->second.Has("specularFactor")) {
            const double f = number(e->second.Get("specularFactor"), sw + "specularFactor");
            if (!(f >= 0 && f <= 1)) fail(mw + ".extensions." + sw + "specularFactor is " + formatNumber("%g", f) + ", outside 0..1");
            out.specularFactor = float(f);
        }
        if (e->second.Has("specularColorFactor")) {
            const tinygltf::Value& c = e->second.Get("specularColorFactor");
            if (!c.IsArray() || c.ArrayLen() != 3) fail(mw + ".extensions." + sw + "specularColorFactor is not three numbers");
            for (int k = 0; k < 3; ++k) {
                const double f = number(c.Get(k), sw + "specularColorFactor[" + str(k) + "]");
                if (!(f >= 0)) fail(mw + ".extensions." + sw + "specularColorFactor[" + str(k) + "] is " + formatNumber("%g", f) + ", below 0");
                out.specularColorFactor[k] = float(f);
            }
        }
    }

    // KHR_materials_anisotropy's strength (its README: 0..1) and rotation
    // (radians); its texture is not read (a warning).
    void anisotropyExtension(const tinygltf::Material& material, const std::string& mw, ScenePrimitive& out) {
        auto e = material.extensions.find("KHR_materials_anisotropy");
        if (e == material.extensions.end()) return;
        const std::string aw = mw + ".extensions.KHR_materials_anisotropy.";
        auto number = [&](const char* name) {
            const tinygltf::Value& v = e->second.Get(name);
            if (!v.IsNumber() || !std::isfinite(v.GetNumberAsDouble())) fail(aw + name + " is not a number");
            return v.GetNumberAsDouble();
        };
        if (e->second.Has("anisotropyStrength")) {
            const double f = number("anisotropyStrength");
            if (!(f >= 0 && f <= 1)) fail(aw + "anisotropyStrength is " + formatNumber("%g", f) + ", outside 0..1");
            out.anisotropyStrength = float(f);
        }
        if (e->second.Has("anisotropyRotation")) out.anisotropyRotation = float(number("anisotropyRotation"));
        if (e->second.Has("anisotropyTexture"))
            scene.warnings.push_back(gm.path + ": " + mw + " has a KHR_materials_anisotropy anisotropyTexture: not read "
                                     "(anisotropyStrength and anisotropyRotation alone are used)");
    }

    std::vector<Float2> texcoords(int k, const std::string& where) const {
        int n = 0;
        const std::vector<double> v = reader.floats(k, n);
        if (n != 2) fail(where + ": a TEXCOORD attribute is not VEC2");
        std::vector<Float2> out(v.size() / 2);
        for (size_t i = 0; i < out.size(); ++i) out[i] = {float(v[2 * i]), float(v[2 * i + 1])};
        return out;
    }

    void node(const SceneNode& n) {
        const int mesh = model.nodes[n.node].mesh;
        if (mesh < 0) return;
        for (size_t p = 0; p < model.meshes[mesh].primitives.size(); ++p) primitive(n.node, n.world, mesh, int(p));
    }

    void textures() {
        std::vector<char> used(model.textures.size(), 0), normal(model.textures.size(), 0);
        for (const ScenePrimitive& p : scene.primitives) {
            if (p.baseColorTexture >= 0) used[p.baseColorTexture] = 1;
            if (p.normalTexture >= 0) normal[p.normalTexture] = 1;
        }
        scene.textures.resize(model.textures.size());
        scene.normalTextures.resize(model.textures.size());
        for (size_t t = 0; t < used.size(); ++t) {
            std::string why;
            if (used[t] && !decode(int(t), scene.textures[t], why, true)) {
                scene.textures[t] = SceneTexture{};
                scene.warnings.push_back(gm.path + ": textures[" + str(int64_t(t)) + "]: " + why +
                                         "; its base colour counts as white");
            }
            if (normal[t] && !decode(int(t), scene.normalTextures[t], why, false)) {
                scene.normalTextures[t] = SceneTexture{};
                scene.warnings.push_back(gm.path + ": textures[" + str(int64_t(t)) + "]: " + why +
                                         "; its normal map is ignored");
            }
        }
    }

    // `srgb`: undo the sRGB transfer function (base colour), else keep the
    // codes' linear values (normal maps, glTF 2.0 §3.9.3); `alpha`: the
    // alpha channel (1 where the image has none) in all three of rgb.
    bool decode(int t, SceneTexture& out, std::string& why, bool srgb, bool alpha = false) const {
        const tinygltf::Texture& texture = model.textures[t];
        if (texture.sampler >= 0 && texture.sampler < int(model.samplers.size())) {
            out.wrapS = model.samplers[texture.sampler].wrapS;
            out.wrapT = model.samplers[texture.sampler].wrapT;
        }
        if (texture.source < 0 || texture.source >= int(model.images.size())) {
            why = "no image (or only an image extension shbake cannot read)";
            return false;
        }
        const tinygltf::Image& image = model.images[texture.source];
        std::vector<unsigned char> fileBytes;
        const std::vector<unsigned char>* bytes = &image.image;
        std::string name = "image.png";
        if (image.mimeType == "image/jpeg") name = "image.jpg";
        if (image.image.empty()) {
            if (image.uri.empty()) {
                why = "empty image";
                return false;
            }
            const std::string decoded = percentDecodeUri(image.uri);
            std::filesystem::path path(decoded.starts_with("file://") ? decoded.substr(7) : decoded);
            if (path.is_relative()) path = std::filesystem::path(gm.path).parent_path() / path;
            name = path.string();
            std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(name.c_str(), "rb"), &std::fclose);
            if (!f) {
                why = "cannot read " + name;
                return false;
            }
            unsigned char chunk[1 << 16];
            while (size_t k = std::fread(chunk, 1, sizeof chunk, f.get())) fileBytes.insert(fileBytes.end(), chunk, chunk + k);
            bytes = &fileBytes;
        }
        std::unique_ptr<detail::ImageSource> in;
        std::vector<float> px;
        try {
            in = detail::openImage(name, bytes->data(), bytes->size(), kMaxTexturePixels);
        } catch (const Error& e) {
            why = "cannot decode the image (" + e.cause() + ")";
            return false;
        }
        const detail::ImageInfo& spec = in->info();
        if (spec.width <= 0 || spec.height <= 0 || uint64_t(spec.width) * uint64_t(spec.height) > kMaxTexturePixels) {
            why = "image size " + str(spec.width) + "x" + str(spec.height) + " is out of range";
            return false;
        }
        try {
            in->readRows(0, spec.height, px);
        } catch (const Error& e) {
            why = "cannot decode the image (" + e.cause() + ")";
            return false;
        }
        const int stride = spec.channels, channels = std::min(spec.channels, 3);
        out.width = spec.width, out.height = spec.height;
        out.rgb.resize(size_t(spec.width) * spec.height * 3);
        // glTF 2.0 §3.9.2: base colour textures are sRGB-encoded; undo the
        // sRGB transfer function (IEC 61966-2-1).
        auto linear = [srgb](float v) {
            if (!srgb) return v;
            return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
        };
        for (size_t i = 0; i < size_t(spec.width) * spec.height; ++i)
            for (int c = 0; c < 3; ++c)
                out.rgb[3 * i + c] = alpha ? (stride >= 4 ? px[i * stride + 3] : 1.0f) : linear(px[i * stride + std::min(c, channels - 1)]);
        return true;
    }
};

}  // namespace

bool decodeSceneTexture(const GltfModel& gm, int texture, bool srgb, bool alpha, SceneTexture& out, std::string& why) {
    if (texture < 0 || texture >= int(gm.model.textures.size())) {
        why = "no such texture";
        return false;
    }
    const Builder b{gm, gm.model, Reader(gm), {}};
    return b.decode(texture, out, why, srgb, alpha);
}

Scene loadScene(const GltfDocument& doc, const SceneOptions& options) {
    const GltfModel& gm = doc.model();
    const tinygltf::Model& model = gm.model;
    Builder b{gm, model, Reader(gm), {}};
    b.scene.path = gm.path;
    try {
        for (const SceneNode& n : defaultSceneNodes(model)) b.node(n);
        if (options.loadTextures) b.textures();
        if (options.warnMaterials) {
            if (b.defaultMaterial > 0)
                b.scene.warnings.push_back(gm.path + ": " + str(b.defaultMaterial) +
                                           " primitive instance(s) have no material: glTF's default material is metallic, "
                                           "so their diffuse albedo is 0 (they reflect no light in a bake and render black)");
            if (b.metallicTextures > 0)
                b.scene.warnings.push_back(gm.path + ": " + str(b.metallicTextures) +
                                           " primitive instance(s) have a metallicRoughnessTexture, which is not read for the diffuse albedo "
                                           "(metallicFactor alone; evaluate applies it to glossy transfer)");
        }
    } catch (const Error&) {
        throw;
    } catch (const std::bad_alloc&) {
        throw Error(gm.path, "out of memory");
    }
    Scene& s = b.scene;
    bool first = true;
    for (const ScenePrimitive& p : s.primitives)
        for (const Float3& v : p.positions)
            for (int c = 0; c < 3; ++c) {
                s.boundsMin[c] = first ? v[c] : std::min(s.boundsMin[c], v[c]);
                s.boundsMax[c] = first ? v[c] : std::max(s.boundsMax[c], v[c]);
                if (c == 2) first = false;
            }
    return std::move(b.scene);
}

Scene loadScene(const std::string& path, const GltfOptions& options) { return loadScene(GltfDocument(path, options)); }

namespace {
// Texel (x, y) with a glTF wrap mode applied to each axis.
int wrap(int i, int n, int mode) {
    if (mode == 33071) return std::clamp(i, 0, n - 1);  // CLAMP_TO_EDGE
    if (mode == 33648) {                                // MIRRORED_REPEAT
        const int period = 2 * n;
        int k = ((i % period) + period) % period;
        return k < n ? k : period - 1 - k;
    }
    return ((i % n) + n) % n;  // REPEAT
}
}  // namespace

std::array<float, 3> diffuseFactor(const ScenePrimitive& prim) {
    const float diffuse = 1 - std::clamp(prim.metallicFactor, 0.0f, 1.0f);
    return {prim.baseColorFactor[0] * diffuse, prim.baseColorFactor[1] * diffuse, prim.baseColorFactor[2] * diffuse};
}

std::array<float, 3> albedoAt(const Scene& scene, const ScenePrimitive& prim, std::uint32_t triangle, float b1, float b2) {
    std::array<float, 3> rho = diffuseFactor(prim);
    if (prim.baseColorTexture < 0 || prim.baseColorTexture >= int(scene.textures.size())) return rho;
    const SceneTexture& tex = scene.textures[prim.baseColorTexture];
    const std::vector<Float2>& uv = prim.baseColorTexCoord == 0 ? prim.uv0 : prim.baseColorUv;
    if (tex.rgb.empty() || uv.empty()) return rho;
    const uint32_t* t = &prim.triangles[3 * size_t(triangle)];
    const float b0 = 1 - b1 - b2;
    const double u = b0 * uv[t[0]][0] + b1 * uv[t[1]][0] + b2 * uv[t[2]][0];
    const double v = b0 * uv[t[0]][1] + b1 * uv[t[1]][1] + b2 * uv[t[2]][1];
    const std::array<double, 3> c = sampleTexture(tex, u, v);
    for (int k = 0; k < 3; ++k) rho[k] = float(rho[k] * c[k]);
    return rho;
}

std::array<double, 3> sampleTexture(const SceneTexture& tex, double u, double v) {
    if (tex.rgb.empty() || !std::isfinite(u) || !std::isfinite(v)) return {1, 1, 1};
    // Bilinear filtering between texel centres (glTF UV (0,0) is the top left
    // corner of the image).
    const double x = u * tex.width - 0.5, y = v * tex.height - 0.5;
    const double fx = std::floor(x), fy = std::floor(y);
    const double wx = x - fx, wy = y - fy;
    const int x0 = int(std::clamp(fx, -1e9, 1e9)), y0 = int(std::clamp(fy, -1e9, 1e9));
    std::array<double, 3> c{0, 0, 0};
    for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
            const double w = (dx ? wx : 1 - wx) * (dy ? wy : 1 - wy);
            const int xi = wrap(x0 + dx, tex.width, tex.wrapS), yi = wrap(y0 + dy, tex.height, tex.wrapT);
            const float* px = &tex.rgb[(size_t(yi) * tex.width + xi) * 3];
            for (int k = 0; k < 3; ++k) c[k] += w * px[k];
        }
    return c;
}

float maxAlbedo(const Scene& scene, const ScenePrimitive& prim) {
    const std::array<float, 3> diffuse = diffuseFactor(prim);
    float texel = 1;
    const std::vector<Float2>& uv = prim.baseColorTexCoord == 0 ? prim.uv0 : prim.baseColorUv;
    if (prim.baseColorTexture >= 0 && prim.baseColorTexture < int(scene.textures.size()) &&
        !scene.textures[prim.baseColorTexture].rgb.empty() && !uv.empty()) {
        const std::vector<float>& rgb = scene.textures[prim.baseColorTexture].rgb;
        texel = *std::max_element(rgb.begin(), rgb.end());
    }
    return *std::max_element(diffuse.begin(), diffuse.end()) * texel;
}

}  // namespace shbake
