// The glTF writer stage (gltf.h, writeGltfWithAttributes): a copy of the
// input written from its own JSON, so that everything tinygltf does not
// model (unknown extensions, extras, key order) survives, with one new
// binary buffer that holds the file's bufferViews, the decoded Draco data and
// the added attributes.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>

#include "shbake/error.h"
#include "shbake/gltf.h"
#include "shbake/transfer_format.h"
#include "shbake/output.h"
#include "tinygltf.h"

namespace shbake {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Bytes = std::vector<unsigned char>;

constexpr const char* kDraco = "KHR_draco_mesh_compression";
constexpr const char* kMeshopt = "EXT_meshopt_compression";
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

std::string str(std::int64_t v) { return std::to_string(v); }

std::string base64(const unsigned char* data, std::size_t size) {
    static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((size + 2) / 3 * 4);
    for (std::size_t i = 0; i < size; i += 3) {
        const std::uint32_t v = std::uint32_t(data[i]) << 16 | (i + 1 < size ? std::uint32_t(data[i + 1]) << 8 : 0) |
                                (i + 2 < size ? data[i + 2] : 0);
        for (std::size_t k = 0; k < 4; ++k) out += i + k <= size ? digits[(v >> (18 - 6 * k)) & 63] : '=';
    }
    return out;
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s;
}

std::string mimeTypeOf(const std::string& file) {
    const std::string ext = lower(fs::path(file).extension().string());
    if (ext == ".png") return "image/png";
    if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
    if (ext == ".webp") return "image/webp";
    if (ext == ".ktx2") return "image/ktx2";
    return "application/octet-stream";
}

// A component as stored (no normalization: accessor min/max are raw values).
double rawComponent(const unsigned char* p, int type) {
    switch (type) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); return f; }
        case TINYGLTF_COMPONENT_TYPE_BYTE: return static_cast<std::int8_t>(*p);
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return *p;
        case TINYGLTF_COMPONENT_TYPE_SHORT: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
        default: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
    }
}

// Merges the members of `add` into `target`, which becomes an object.
void mergeObject(json& target, const json& add) {
    if (!target.is_object()) target = target.is_null() ? json::object() : json{{"value", target}};
    for (const auto& [k, v] : add.items()) target[k] = v;
}

class Writer {
public:
    Writer(const GltfModel& gm, const std::string& path) : gm_(gm), path_(path), out_(gm.doc) {}

    [[noreturn]] void fail(const std::string& cause) const { throw Error(path_, cause); }

    // Appends `size` bytes as a new bufferView; returns its index.
    int addView(const unsigned char* data, std::size_t size, std::size_t phase, json fields) {
        while (bin_.size() % 4 != 0) bin_.push_back(0);
        for (std::size_t i = 0; i < phase % 4; ++i) bin_.push_back(0);
        fields["buffer"] = 0;
        fields["byteOffset"] = bin_.size();
        fields["byteLength"] = size;
        bin_.insert(bin_.end(), data, data + size);
        views_.push_back(std::move(fields));
        return int(views_.size()) - 1;
    }

    // The file's bufferViews, Draco streams dropped; references renumbered.
    void copyViews() {
        const json& views = out_.value("bufferViews", json::array());
        std::vector<int> remap(views.size(), -1);
        for (std::size_t i = 0; i < views.size(); ++i) {
            if (gm_.dracoViews.count(int(i))) continue;
            json v = views[i];
            const std::size_t offset = v.value("byteOffset", std::size_t(0)), length = v["byteLength"].get<std::size_t>();
            const Bytes& buffer = gm_.buffers[v["buffer"].get<std::size_t>()];
            v.erase("byteOffset");
            // EXT_meshopt_compression views hold their decoded bytes (gltf.cpp).
            if (v.contains("extensions") && v["extensions"].is_object()) {
                v["extensions"].erase(kMeshopt);
                if (v["extensions"].empty()) v.erase("extensions");
            }
            remap[i] = addView(buffer.data() + offset, length, offset, std::move(v));
        }
        auto repoint = [&](json& o, const std::string& where) {
            if (!o.is_object() || !o.contains("bufferView")) return;
            const std::size_t old = o["bufferView"].get<std::size_t>();
            if (old >= remap.size() || remap[old] < 0) fail(where + " refers to a Draco bufferView");
            o["bufferView"] = remap[old];
        };
        if (out_.contains("accessors"))
            for (std::size_t k = 0; k < out_["accessors"].size(); ++k) {
                json& a = out_["accessors"][k];
                repoint(a, "accessors[" + str(k) + "]");
                if (a.contains("sparse")) {
                    repoint(a["sparse"]["indices"], "accessors[" + str(k) + "].sparse.indices");
                    repoint(a["sparse"]["values"], "accessors[" + str(k) + "].sparse.values");
                }
            }
        if (out_.contains("images"))
            for (std::size_t k = 0; k < out_["images"].size(); ++k) repoint(out_["images"][k], "images[" + str(k) + "]");
    }

    // Decoded Draco data into plain accessors; the extension removed, and
    // EXT_meshopt_compression's too (copyViews wrote its bufferViews decoded).
    void undraco() {
        const tinygltf::Model& model = gm_.model;
        for (std::size_t m = 0; m < model.meshes.size(); ++m)
            for (std::size_t p = 0; p < model.meshes[m].primitives.size(); ++p) {
                const tinygltf::Primitive& prim = model.meshes[m].primitives[p];
                if (!prim.extensions.count(kDraco)) continue;
                json& jp = out_["meshes"][m]["primitives"][p];
                if (prim.indices >= 0) writeDecoded(prim.indices, true);
                for (const std::string& name : prim.extensions.at(kDraco).Get("attributes").Keys())
                    if (auto it = prim.attributes.find(name); it != prim.attributes.end()) writeDecoded(it->second, false);
                jp["extensions"].erase(kDraco);
                if (jp["extensions"].empty()) jp.erase("extensions");
            }
        for (const char* list : {"extensionsUsed", "extensionsRequired"}) {
            if (!out_.contains(list) || !out_[list].is_array()) continue;
            json kept = json::array();
            for (const json& e : out_[list])
                if (e != kDraco && e != kMeshopt) kept.push_back(e);
            if (kept.empty()) out_.erase(list);
            else out_[list] = kept;
        }
    }

    void writeDecoded(int k, bool indices) {
        if (!decoded_.insert(k).second) return;
        const tinygltf::Model& model = gm_.model;
        const tinygltf::Accessor& a = model.accessors[k];
        const tinygltf::BufferView& v = model.bufferViews[a.bufferView];
        const std::size_t element = std::size_t(tinygltf::GetComponentSizeInBytes(a.componentType)) *
                                    tinygltf::GetNumComponentsInType(a.type);
        const std::size_t from = v.byteStride ? v.byteStride : element;
        // Vertex attribute elements start on 4-byte boundaries (glTF 2.0 §3.6.2.4).
        const std::size_t to = indices ? element : (element + 3) / 4 * 4;
        const unsigned char* src = model.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset;
        Bytes data(a.count * to, 0);
        for (std::size_t i = 0; i < a.count; ++i) std::memcpy(&data[i * to], src + i * from, element);
        json fields = {{"target", indices ? kElementArrayBuffer : kArrayBuffer}};
        if (!indices) fields["byteStride"] = to;
        json& ja = out_["accessors"][k];
        ja["bufferView"] = addView(data.data(), data.size(), 0, fields);
        ja.erase("byteOffset");
        // Draco quantizes: the decoded values need not match the min/max the
        // encoder wrote, and the validator wants them exact.
        if (ja.contains("min") || ja.contains("max")) {
            const int n = tinygltf::GetNumComponentsInType(a.type);
            const std::size_t size = tinygltf::GetComponentSizeInBytes(a.componentType);
            std::vector<double> lo(n, INFINITY), hi(n, -INFINITY);
            for (std::size_t i = 0; i < a.count; ++i)
                for (int c = 0; c < n; ++c) {
                    const double x = rawComponent(&data[i * to + c * size], a.componentType);
                    lo[c] = std::min(lo[c], x), hi[c] = std::max(hi[c], x);
                }
            if (a.count > 0) ja["min"] = lo, ja["max"] = hi;
        }
    }

    // Nodes drawing each mesh, in the whole file.
    void instances(const std::vector<InstanceAttributes>& added) {
        std::map<int, std::vector<int>> users;
        const json& nodes = out_.value("nodes", json::array());
        for (std::size_t n = 0; n < nodes.size(); ++n)
            if (nodes[n].contains("mesh")) users[nodes[n]["mesh"].get<int>()].push_back(int(n));
        std::map<int, std::vector<int>> baked;  // mesh → nodes with attributes, in order
        for (const InstanceAttributes& a : added) {
            auto& list = baked[a.mesh];
            if (std::find(list.begin(), list.end(), a.node) == list.end()) list.push_back(a.node);
        }
        for (auto& [mesh, nodesWith] : baked) {
            std::vector<int> all = users[mesh], with = nodesWith;
            std::sort(all.begin(), all.end());
            std::sort(with.begin(), with.end());
            // When every user is baked, the first keeps the original mesh;
            // otherwise the unbaked users keep it and each baked node gets a copy.
            const bool firstKeeps = all == with;
            for (std::size_t i = 0; i < nodesWith.size(); ++i) {
                const int node = nodesWith[i];
                if (firstKeeps && i == 0) {
                    meshOf_[node] = mesh;
                    continue;
                }
                const int copy = int(out_["meshes"].size());
                out_["meshes"].push_back(out_["meshes"][mesh]);
                out_["nodes"][node]["mesh"] = copy;
                meshOf_[node] = copy;
            }
        }
        for (const InstanceAttributes& a : added) addAttributes(a);
    }

    void addAttributes(const InstanceAttributes& a) {
        const tinygltf::Model& model = gm_.model;
        const std::string where = "meshes[" + str(a.mesh) + "].primitives[" + str(a.primitive) + "]";
        if (a.mesh < 0 || a.mesh >= int(model.meshes.size()) || a.primitive < 0 ||
            a.primitive >= int(model.meshes[a.mesh].primitives.size()))
            fail(where + " does not exist");
        const tinygltf::Primitive& prim = model.meshes[a.mesh].primitives[a.primitive];
        const auto position = prim.attributes.find("POSITION");
        const std::size_t count = position == prim.attributes.end() ? 0 : model.accessors[position->second].count;
        json& jp = out_["meshes"][meshOf_.at(a.node)]["primitives"][a.primitive];
        // A file baked before: its transfer attributes are replaced.
        for (auto it = jp["attributes"].begin(); it != jp["attributes"].end();) {
            if (transferAttributeIndex(it.key())) it = jp["attributes"].erase(it);
            else ++it;
        }
        for (const AddedAttribute& attr : a.attributes) {
            if (attr.values.size() != count)
                fail(where + ": attribute " + attr.name + " has " + str(attr.values.size()) + " values for " + str(count) +
                     " vertices");
            const auto* bytes = reinterpret_cast<const unsigned char*>(attr.values.data());
            const int view = addView(bytes, attr.values.size() * sizeof(attr.values[0]), 0, {{"target", kArrayBuffer}});
            const int accessor = int(out_["accessors"].size());
            out_["accessors"].push_back({{"bufferView", view}, {"componentType", 5126}, {"count", count}, {"type", "VEC4"}});
            jp["attributes"][attr.name] = accessor;
        }
        if (!a.extras.empty()) mergeObject(jp["extras"], a.extras);
        for (const AddedBuffer& b : a.buffers) {
            const int view = addView(b.bytes.data(), b.bytes.size(), 0, json::object());
            const int accessor = int(out_["accessors"].size());
            out_["accessors"].push_back({{"bufferView", view}, {"componentType", b.componentType}, {"count", b.count}, {"type", "SCALAR"}});
            jp["extras"][kTransferExtrasKey][b.member]["accessor"] = accessor;
        }
        for (const AddedImage& image : a.images) {
            if (!out_.contains("samplers")) out_["samplers"] = json::array();
            if (imageSampler_ < 0) {
                imageSampler_ = int(out_["samplers"].size());
                out_["samplers"].push_back({{"magFilter", 9729}, {"minFilter", 9729}, {"wrapS", 33071}, {"wrapT", 33071}});
            }
            if (!out_.contains("images")) out_["images"] = json::array();
            const int index = int(out_["images"].size());
            out_["images"].push_back({{"bufferView", addView(image.bytes.data(), image.bytes.size(), 0, json::object())},
                                      {"mimeType", image.mimeType}});
            if (!out_.contains("textures")) out_["textures"] = json::array();
            const int texture = int(out_["textures"].size());
            out_["textures"].push_back({{"sampler", imageSampler_}, {"source", index}});
            jp["extras"][kTransferExtrasKey][image.member][image.array][image.element]["texture"] = texture;
        }
    }

    // External images into the output (bufferView or data URI).
    void embedImages(bool glb) {
        if (!out_.contains("images")) return;
        const fs::path dir = fs::path(gm_.path).parent_path();
        for (std::size_t i = 0; i < out_["images"].size(); ++i) {
            json& image = out_["images"][i];
            if (!image.contains("uri") || !image["uri"].is_string()) continue;
            const std::string uri = image["uri"].get<std::string>();
            if (uri.starts_with("data:")) {
                if (!glb) continue;
                // A GLB keeps data URIs as they are too: they are valid there.
                continue;
            }
            const std::string decoded = percentDecodeUri(uri);
            fs::path file(decoded.starts_with("file://") ? decoded.substr(7) : decoded);
            if (file.is_relative()) file = dir / file;
            Bytes data;
            std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(file.c_str(), "rb"), &std::fclose);
            if (!f) fail("cannot read image " + file.string() + " (images[" + str(i) + "]) to embed it");
            unsigned char chunk[1 << 16];
            while (std::size_t n = std::fread(chunk, 1, sizeof chunk, f.get())) data.insert(data.end(), chunk, chunk + n);
            const std::string mime = image.value("mimeType", mimeTypeOf(file.string()));
            image.erase("uri");
            if (glb) {
                image["bufferView"] = addView(data.data(), data.size(), 0, json::object());
                image["mimeType"] = mime;
            } else {
                image["uri"] = "data:" + mime + ";base64," + base64(data.data(), data.size());
            }
        }
    }

    std::string finish(bool glb, const json& assetExtras) {
        while (bin_.size() % 4 != 0) bin_.push_back(0);
        if (views_.empty()) {
            out_.erase("bufferViews");
            out_.erase("buffers");
        } else {
            out_["bufferViews"] = views_;
            json buffer = {{"byteLength", bin_.size()}};
            if (!glb) buffer["uri"] = "data:application/octet-stream;base64," + base64(bin_.data(), bin_.size());
            out_["buffers"] = json::array({buffer});
        }
        if (!assetExtras.empty()) mergeObject(out_["asset"]["extras"], assetExtras);
        std::string text = out_.dump();
        if (!glb) return text;
        while (text.size() % 4 != 0) text += ' ';
        const std::uint64_t total = 12 + 8 + text.size() + (bin_.empty() ? 0 : 8 + bin_.size());
        if (total > 0xFFFFFFFFull) fail("the output would be larger than 4 GiB, which GLB cannot hold");
        std::string glbBytes;
        auto u32 = [&](std::uint32_t v) { glbBytes.append(reinterpret_cast<const char*>(&v), 4); };
        u32(0x46546C67), u32(2), u32(std::uint32_t(total));
        u32(std::uint32_t(text.size())), u32(0x4E4F534A);
        glbBytes += text;
        if (!bin_.empty()) {
            u32(std::uint32_t(bin_.size())), u32(0x004E4942);
            glbBytes.append(reinterpret_cast<const char*>(bin_.data()), bin_.size());
        }
        return glbBytes;
    }

private:
    const GltfModel& gm_;
    std::string path_;
    json out_;
    json views_ = json::array();
    Bytes bin_;
    std::set<int> decoded_;
    std::map<int, int> meshOf_;  // node → the mesh its attributes go into
    int imageSampler_ = -1;      // the sampler of added images, once there is one
};

}  // namespace

void writeGltfWithAttributes(const GltfDocument& doc, const std::vector<InstanceAttributes>& added,
                             const nlohmann::json& assetExtras, const std::string& path) {
    const std::string ext = lower(fs::path(path).extension().string());
    if (ext != ".glb" && ext != ".gltf") throw Error(path, "the output must be a .gltf or a .glb file");
    const bool glb = ext == ".glb";
    std::string bytes;
    try {
        Writer w(doc.model(), path);
        w.copyViews();
        w.undraco();
        w.instances(added);
        w.embedImages(glb);
        bytes = w.finish(glb, assetExtras);
    } catch (const Error&) {
        throw;
    } catch (const std::bad_alloc&) {
        throw Error(path, "out of memory");
    } catch (const std::exception& e) {
        throw Error(path, std::string("cannot write the glTF: ") + e.what());
    }
    writeOutput(path, bytes);
}

}  // namespace shbake
