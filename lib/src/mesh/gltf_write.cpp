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
#include <functional>
#include <map>
#include <set>

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <meshoptimizer.h>

#include "mesh/tinygltf.h"
#include "shbake/core/error.h"
#include "shbake/core/output.h"
#include "shbake/mesh/gltf.h"
#include "shbake/mesh/transfer_format.h"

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

// Components of an accessor type ("SCALAR", "VEC3", "MAT4", ...).
std::size_t componentsOf(const std::string& type) {
    if (type == "SCALAR") return 1;
    if (type == "MAT2") return 4;
    if (type == "MAT3") return 9;
    if (type == "MAT4") return 16;
    return type.size() == 4 && type.starts_with("VEC") ? std::size_t(type[3] - '0') : 0;
}

// Merges the members of `add` into `target`, which becomes an object.
void mergeObject(json& target, const json& add) {
    if (!target.is_object()) target = target.is_null() ? json::object() : json{{"value", target}};
    for (const auto& [k, v] : add.items()) target[k] = v;
}

// Calls f(value) for every integer member named `key` inside `j` (any depth).
template <class F>
void forEachMember(json& j, const std::string& key, F&& f) {
    if (j.is_object()) {
        for (auto& [k, v] : j.items()) {
            if (k == key && v.is_number_integer()) f(v);
            else forEachMember(v, key, f);
        }
    } else if (j.is_array()) {
        for (json& v : j) forEachMember(v, key, f);
    }
}

// The extensions whose members' accessor, texture and image indices the
// writer knows (and renumbers when it drops an earlier bake's objects), or
// that hold none: KHR_materials_* reach textures only through texture info
// objects (members named "...Texture").
bool knownReferences(const std::string& extension) {
    static const std::set<std::string> known = {
        "KHR_texture_transform", "KHR_texture_basisu", "EXT_texture_webp", "EXT_texture_avif", "MSFT_texture_dds",
        "KHR_mesh_quantization", "KHR_lights_punctual", "EXT_lights_image_based", "EXT_mesh_gpu_instancing",
        "KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_xmp_json_ld", "KHR_node_visibility"};
    return extension.starts_with("KHR_materials_") || known.count(extension) > 0;
}

class Writer {
public:
    Writer(const GltfModel& gm, const std::string& path) : gm_(gm), path_(path), out_(gm.doc) { noteEarlierBake(); }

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
            const Bytes bytes = attributeBytes(attr, where);
            const int view = addView(bytes.data(), bytes.size(), 0, {{"target", kArrayBuffer}});
            const int accessor = int(out_["accessors"].size());
            json ja = {{"bufferView", view}, {"componentType", attr.componentType}, {"count", count}, {"type", "VEC4"}};
            if (attr.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) ja["normalized"] = true;
            out_["accessors"].push_back(std::move(ja));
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

    // What an earlier bake in the input owns: the accessors of its _PRT_
    // attributes and of its extras.shbake members' "accessor" (glossy
    // matrices), the textures of their "texture" (per-texel images).
    void noteEarlierBake() {
        const int accessors = int(out_.value("accessors", json::array()).size());
        const int textures = int(out_.value("textures", json::array()).size());
        auto note = [](std::set<int>& set, int size) {
            return [&set, size](json& k) {
                if (k.get<std::int64_t>() >= 0 && k.get<std::int64_t>() < size) set.insert(k.get<int>());
            };
        };
        if (!out_.contains("meshes")) return;
        for (json& mesh : out_["meshes"]) {
            if (!mesh.contains("primitives")) continue;
            for (json& prim : mesh["primitives"]) {
                if (prim.contains("attributes") && prim["attributes"].is_object())
                    for (const auto& [name, k] : prim["attributes"].items())
                            if (transferAttributeIndex(name) && k.is_number_integer() && k.get<std::int64_t>() >= 0 &&
                            k.get<std::int64_t>() < accessors)
                            earlierAccessors_.insert(k.get<int>());
                if (!prim.contains("extras") || !prim["extras"].is_object() || !prim["extras"].contains(kTransferExtrasKey)) continue;
                json& own = prim["extras"][kTransferExtrasKey];
                forEachMember(own, "accessor", note(earlierAccessors_, accessors));
                forEachMember(own, "texture", note(earlierTextures_, textures));
            }
        }
    }

    // Drops what the earlier bake owned (noteEarlierBake) and nothing in the
    // output reaches any more (re-baking replaced it): its accessors, its
    // textures, their images and samplers, and their bufferViews' bytes. Not
    // when the file uses an extension whose indices the writer does not know
    // (knownReferences): dropping renumbers the lists.
    void dropEarlierBake() {
        for (const json& e : out_.value("extensionsUsed", json::array()))
            if (!e.is_string() || !knownReferences(e.get<std::string>())) return;
        std::set<int> views;  // bufferViews of what is dropped
        auto viewOf = [&](const json& o) {
            if (o.is_object() && o.contains("bufferView") && o["bufferView"].is_number_integer()) views.insert(o["bufferView"].get<int>());
        };
        for (const json& a : drop("accessors", earlierAccessors_)) {
            viewOf(a);
            if (a.contains("sparse")) viewOf(a["sparse"].value("indices", json())), viewOf(a["sparse"].value("values", json()));
        }
        std::set<int> images, samplers;
        for (const json& t : drop("textures", earlierTextures_)) {
            if (t.contains("source") && t["source"].is_number_integer()) images.insert(t["source"].get<int>());
            if (t.contains("sampler") && t["sampler"].is_number_integer()) samplers.insert(t["sampler"].get<int>());
        }
        for (const json& image : drop("images", images)) viewOf(image);
        drop("samplers", samplers);
        if (!views.empty()) dropUnusedViews(&views);
    }

    // Removes the entries of out_[list] among `candidates` that nothing
    // refers to (forEachReference), renumbering the references; returns the
    // removed entries.
    std::vector<json> drop(const std::string& list, const std::set<int>& candidates) {
        std::vector<json> removed;
        if (candidates.empty() || !out_.contains(list)) return removed;
        json& entries = out_[list];
        std::vector<bool> used(entries.size(), false);
        forEachReference(list, [&](json& k) {
            const std::int64_t i = k.get<std::int64_t>();
            if (i >= 0 && i < std::int64_t(used.size())) used[std::size_t(i)] = true;
        });
        std::vector<int> remap(entries.size());
        json kept = json::array();
        for (std::size_t i = 0; i < entries.size(); ++i) {
            if (candidates.count(int(i)) && !used[i]) {
                remap[i] = -1;
                removed.push_back(std::move(entries[i]));
            } else {
                remap[i] = int(kept.size());
                kept.push_back(std::move(entries[i]));
            }
        }
        if (removed.empty()) {
            entries = std::move(kept);
            return removed;
        }
        forEachReference(list, [&](json& k) {
            const std::int64_t i = k.get<std::int64_t>();
            if (i >= 0 && i < std::int64_t(remap.size())) k = remap[std::size_t(i)];
        });
        if (kept.empty()) out_.erase(list);
        else entries = std::move(kept);
        return removed;
    }

    // Visits every index into out_[list] that the output holds ("accessors",
    // "textures", "images" or "samplers"): core glTF's, shbake's extras',
    // and those of the extensions knownReferences() lists.
    template <class F>
    void forEachReference(const std::string& list, F&& f) {
        auto shbakeExtras = [&](json& o, const char* key) {
            if (o.is_object() && o.contains("extras") && o["extras"].is_object() && o["extras"].contains(kTransferExtrasKey))
                forEachMember(o["extras"][kTransferExtrasKey], key, f);
        };
        auto integer = [&](json& o, const char* key) {
            if (o.is_object() && o.contains(key) && o[key].is_number_integer()) f(o[key]);
        };
        auto values = [&](json& o) {
            if (o.is_object())
                for (auto& [name, k] : o.items())
                    if (k.is_number_integer()) f(k);
        };
        auto each = [&](const char* array, auto&& g) {
            if (out_.contains(array) && out_[array].is_array())
                for (json& o : out_[array]) g(o);
        };
        if (list == "accessors") {
            each("meshes", [&](json& mesh) {
                if (!mesh.contains("primitives")) return;
                for (json& prim : mesh["primitives"]) {
                    if (prim.contains("attributes")) values(prim["attributes"]);
                    integer(prim, "indices");
                    if (prim.contains("targets"))
                        for (json& target : prim["targets"]) values(target);
                    shbakeExtras(prim, "accessor");
                }
            });
            each("skins", [&](json& skin) { integer(skin, "inverseBindMatrices"); });
            each("animations", [&](json& animation) {
                if (animation.contains("samplers"))
                    for (json& sampler : animation["samplers"]) integer(sampler, "input"), integer(sampler, "output");
            });
            each("nodes", [&](json& node) {
                if (node.contains("extensions") && node["extensions"].contains("EXT_mesh_gpu_instancing") &&
                    node["extensions"]["EXT_mesh_gpu_instancing"].contains("attributes"))
                    values(node["extensions"]["EXT_mesh_gpu_instancing"]["attributes"]);
            });
            if (out_.contains("asset")) shbakeExtras(out_["asset"], "accessor");
        } else if (list == "textures") {
            // Texture info objects: members named "...Texture" holding an "index".
            std::function<void(json&)> infos = [&](json& j) {
                if (j.is_object()) {
                    for (auto& [k, v] : j.items()) {
                        if (k.ends_with("Texture") && v.is_object()) integer(v, "index");
                        infos(v);
                    }
                } else if (j.is_array()) {
                    for (json& v : j) infos(v);
                }
            };
            each("materials", infos);
            each("meshes", [&](json& mesh) {
                if (mesh.contains("primitives"))
                    for (json& prim : mesh["primitives"]) shbakeExtras(prim, "texture");
            });
            if (out_.contains("asset")) shbakeExtras(out_["asset"], "texture");
        } else if (list == "images") {
            each("textures", [&](json& texture) {
                integer(texture, "source");
                if (texture.contains("extensions") && texture["extensions"].is_object())
                    for (auto& [name, e] : texture["extensions"].items()) integer(e, "source");
            });
            if (out_.contains("extensions") && out_["extensions"].contains("EXT_lights_image_based")) {
                json& ibl = out_["extensions"]["EXT_lights_image_based"];
                if (ibl.contains("lights"))
                    for (json& light : ibl["lights"])
                        if (light.contains("specularImages"))
                            for (json& mip : light["specularImages"])
                                for (json& k : mip)
                                    if (k.is_number_integer()) f(k);
            }
        } else if (list == "samplers") {
            each("textures", [&](json& texture) { integer(texture, "sampler"); });
        }
    }

    // An added attribute's elements: 4 floats, or 4 normalized integers
    // (their values already the stored integers).
    Bytes attributeBytes(const AddedAttribute& attr, const std::string& where) const {
        const auto* floats = reinterpret_cast<const unsigned char*>(attr.values.data());
        switch (attr.componentType) {
            case TINYGLTF_COMPONENT_TYPE_FLOAT: return Bytes(floats, floats + attr.values.size() * sizeof(attr.values[0]));
            case TINYGLTF_COMPONENT_TYPE_SHORT: {
                Bytes out(attr.values.size() * 8);
                for (std::size_t v = 0; v < attr.values.size(); ++v)
                    for (int e = 0; e < 4; ++e) {
                        const std::int16_t q = std::int16_t(attr.values[v][e]);
                        std::memcpy(&out[v * 8 + e * 2], &q, 2);
                    }
                return out;
            }
            case TINYGLTF_COMPONENT_TYPE_BYTE: {
                Bytes out(attr.values.size() * 4);
                for (std::size_t v = 0; v < attr.values.size(); ++v)
                    for (int e = 0; e < 4; ++e) out[v * 4 + e] = static_cast<unsigned char>(std::int8_t(attr.values[v][e]));
                return out;
            }
            default: fail(where + ": attribute " + attr.name + " has component type " + str(attr.componentType) +
                          ", not FLOAT, SHORT or BYTE");
        }
    }

    // GltfRootAdditions: images, root and scene extensions, nodes.
    void addRoot(const GltfRootAdditions& root) {
        for (const std::string& name : root.extensionsUsed)
            if (out_.contains("extensions") && out_["extensions"].contains(name))
                fail("the input already has " + name + " at its root; shbake adds its own only to a file without one");
        if (!out_.contains("images") && !root.pngImages.empty()) out_["images"] = json::array();
        const int first = int(out_.value("images", json::array()).size());
        for (const std::vector<unsigned char>& png : root.pngImages)
            out_["images"].push_back({{"bufferView", addView(png.data(), png.size(), 0, json::object())}, {"mimeType", "image/png"}});
        if (root.extensions) mergeObject(out_["extensions"], root.extensions(first));
        const int scene = out_.value("scene", 0);
        const bool hasScene = out_.contains("scenes") && scene < int(out_["scenes"].size());
        if ((!root.nodes.empty() || !root.sceneExtensions.empty()) && !hasScene) fail("has no default scene to add lights to");
        for (const json& node : root.nodes) {
            if (!out_.contains("nodes")) out_["nodes"] = json::array();
            out_["scenes"][scene]["nodes"].push_back(out_["nodes"].size());
            out_["nodes"].push_back(node);
        }
        if (!root.sceneExtensions.empty()) mergeObject(out_["scenes"][scene]["extensions"], root.sceneExtensions);
        for (const std::string& name : root.extensionsUsed) {
            json& used = out_["extensionsUsed"];
            if (!used.is_array()) used = json::array();
            if (std::find(used.begin(), used.end(), name) == used.end()) used.push_back(name);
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

    // EXT_meshopt_compression (GltfCompression::Meshopt): the compressible
    // bufferViews' bytes replaced by their encoding; they decode into
    // buffers[1], which has no data.
    void compressMeshopt() {
        // What reads each bufferView: vertex attributes (their element
        // sizes), indices (their component types), or anything else.
        struct Use {
            std::set<std::size_t> elementSizes, indexTypes;
            int accessors = 0;
            bool other = false;
        };
        std::vector<Use> uses(views_.size());
        std::set<std::size_t> attributeAccessors, indexAccessors;
        for (const json& mesh : out_.value("meshes", json::array()))
            for (const json& prim : mesh.value("primitives", json::array())) {
                if (prim.contains("attributes"))
                    for (const auto& [name, k] : prim["attributes"].items()) attributeAccessors.insert(k.get<std::size_t>());
                for (const json& target : prim.value("targets", json::array()))
                    for (const auto& [name, k] : target.items()) attributeAccessors.insert(k.get<std::size_t>());
                if (prim.contains("indices")) indexAccessors.insert(prim["indices"].get<std::size_t>());
            }
        const json& accessors = out_.value("accessors", json::array());
        for (std::size_t k = 0; k < accessors.size(); ++k) {
            const json& a = accessors[k];
            if (a.contains("sparse")) {
                for (const char* part : {"indices", "values"})
                    if (a["sparse"][part].contains("bufferView")) uses[a["sparse"][part]["bufferView"].get<std::size_t>()].other = true;
            }
            if (!a.contains("bufferView")) continue;
            Use& u = uses[a["bufferView"].get<std::size_t>()];
            ++u.accessors;
            const int type = a["componentType"].get<int>();
            const std::size_t size = std::size_t(tinygltf::GetComponentSizeInBytes(type)) * componentsOf(a["type"].get<std::string>());
            const bool attribute = attributeAccessors.count(k) > 0, index = indexAccessors.count(k) > 0;
            if (attribute && !index) u.elementSizes.insert(size);
            else if (index && !attribute && (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT || type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
                u.indexTypes.insert(size);
            else u.other = true;
        }
        for (const json& image : out_.value("images", json::array()))
            if (image.contains("bufferView")) uses[image["bufferView"].get<std::size_t>()].other = true;

        Bytes bin;
        std::size_t fallback = 0;
        bool any = false;
        for (std::size_t i = 0; i < views_.size(); ++i) {
            json& v = views_[i];
            const Use& u = uses[i];
            const std::size_t offset = v.value("byteOffset", std::size_t(0)), length = v["byteLength"].get<std::size_t>();
            const unsigned char* data = bin_.data() + offset;
            std::size_t stride = 0;
            std::string mode;
            if (!u.other && u.indexTypes.empty() && !u.elementSizes.empty()) {
                stride = v.contains("byteStride") ? v["byteStride"].get<std::size_t>()
                         : u.accessors == 1       ? *u.elementSizes.begin()
                                                  : 0;
                mode = "ATTRIBUTES";
            } else if (!u.other && u.elementSizes.empty() && u.indexTypes.size() == 1 && length % *u.indexTypes.begin() == 0) {
                stride = *u.indexTypes.begin();
                mode = "INDICES";
            }
            while (bin.size() % 4 != 0) bin.push_back(0);
            if (stride == 0 || stride % (mode == "INDICES" ? 2 : 4) != 0 || stride > 256) {
                for (std::size_t k = 0; k < offset % 4; ++k) bin.push_back(0);  // the view's alignment, as addView kept it
                v["byteOffset"] = bin.size();
                bin.insert(bin.end(), data, data + length);
                continue;
            }
            // ATTRIBUTES decodes whole elements: the view grows to count × stride.
            const std::size_t count = (length + stride - 1) / stride;
            Bytes raw(data, data + length);
            raw.resize(count * stride, 0);
            Bytes encoded;
            if (mode == "ATTRIBUTES") {
                encoded.resize(meshopt_encodeVertexBufferBound(count, stride));
                encoded.resize(meshopt_encodeVertexBuffer(encoded.data(), encoded.size(), raw.data(), count, stride));
            } else {
                std::vector<unsigned int> indices(count);
                for (std::size_t k = 0; k < count; ++k) {
                    if (stride == 2) {
                        std::uint16_t x;
                        std::memcpy(&x, &raw[2 * k], 2);
                        indices[k] = x;
                    } else {
                        std::memcpy(&indices[k], &raw[4 * k], 4);
                    }
                }
                std::size_t vertices = 0;
                for (unsigned int x : indices) vertices = std::max<std::size_t>(vertices, std::size_t(x) + 1);
                encoded.resize(meshopt_encodeIndexSequenceBound(count, vertices));
                encoded.resize(meshopt_encodeIndexSequence(encoded.data(), encoded.size(), indices.data(), count));
            }
            if (encoded.empty()) fail("bufferViews[" + str(i) + "]: libmeshoptimizer could not encode it");
            const std::size_t at = bin.size();
            bin.insert(bin.end(), encoded.begin(), encoded.end());
            fallback = (fallback + 3) / 4 * 4;
            v["buffer"] = 1;
            v["byteOffset"] = fallback;
            v["byteLength"] = count * stride;
            fallback += count * stride;
            v["extensions"][kMeshopt] = {{"buffer", 0}, {"byteOffset", at}, {"byteLength", encoded.size()},
                                         {"byteStride", stride}, {"count", count}, {"mode", mode}};
            any = true;
        }
        if (!any) return;
        bin_ = std::move(bin);
        fallbackLength_ = (fallback + 3) / 4 * 4;
        for (const char* list : {"extensionsUsed", "extensionsRequired"}) {
            if (!out_.contains(list)) out_[list] = json::array();
            if (std::find(out_[list].begin(), out_[list].end(), kMeshopt) == out_[list].end()) out_[list].push_back(kMeshopt);
        }
    }

    // KHR_draco_mesh_compression (GltfCompression::Draco).
    void compressDraco() {
        json& accessors = out_["accessors"];
        json& meshes = out_["meshes"];
        // Who reads each accessor: primitives (mesh, primitive) or anything else.
        std::map<std::size_t, std::set<std::pair<std::size_t, std::size_t>>> readers;
        std::set<std::size_t> elsewhere;
        std::set<std::pair<std::size_t, std::size_t>> candidates;
        for (std::size_t m = 0; m < meshes.size(); ++m)
            for (std::size_t p = 0; p < meshes[m]["primitives"].size(); ++p) {
                const json& prim = meshes[m]["primitives"][p];
                bool ok = prim.value("mode", 4) == 4 && !prim.contains("targets") && prim.contains("attributes") &&
                          prim["attributes"].contains("POSITION");
                auto use = [&](std::size_t k) {
                    readers[k].insert({m, p});
                    if (k >= accessors.size() || !accessors[k].contains("bufferView") || accessors[k].contains("sparse")) ok = false;
                };
                if (prim.contains("attributes"))
                    for (const auto& [name, k] : prim["attributes"].items()) use(k.get<std::size_t>());
                for (const json& target : prim.value("targets", json::array()))
                    for (const auto& [name, k] : target.items()) elsewhere.insert(k.get<std::size_t>());
                if (prim.contains("indices")) use(prim["indices"].get<std::size_t>());
                if (ok) candidates.insert({m, p});
            }
        for (const json& animation : out_.value("animations", json::array()))
            for (const json& sampler : animation.value("samplers", json::array()))
                for (const char* key : {"input", "output"})
                    if (sampler.contains(key)) elsewhere.insert(sampler[key].get<std::size_t>());
        for (const json& skin : out_.value("skins", json::array()))
            if (skin.contains("inverseBindMatrices")) elsewhere.insert(skin["inverseBindMatrices"].get<std::size_t>());
        // A primitive is compressed when every reader of its accessors is.
        for (bool changed = true; changed;) {
            changed = false;
            for (auto it = candidates.begin(); it != candidates.end();) {
                const json& prim = meshes[it->first]["primitives"][it->second];
                bool ok = true;
                auto check = [&](std::size_t k) {
                    if (elsewhere.count(k)) ok = false;
                    for (const auto& r : readers[k]) if (!candidates.count(r)) ok = false;
                };
                for (const auto& [name, k] : prim["attributes"].items()) check(k.get<std::size_t>());
                if (prim.contains("indices")) check(prim["indices"].get<std::size_t>());
                if (ok) ++it;
                else it = candidates.erase(it), changed = true;
            }
        }
        if (candidates.empty()) return;
        std::set<std::size_t> compressed;  // accessors whose data is now in Draco streams
        for (const auto& [m, p] : candidates) {
            json& prim = meshes[m]["primitives"][p];
            const std::string where = "meshes[" + str(std::int64_t(m)) + "].primitives[" + str(std::int64_t(p)) + "]";
            const std::size_t count = accessors[prim["attributes"]["POSITION"].get<std::size_t>()]["count"].get<std::size_t>();
            draco::Mesh mesh;
            mesh.set_num_points(std::uint32_t(count));
            std::vector<std::uint32_t> indices;
            if (prim.contains("indices")) {
                const std::size_t k = prim["indices"].get<std::size_t>();
                const Bytes data = accessorBytes(k);
                const int type = accessors[k]["componentType"].get<int>();
                const std::size_t size = std::size_t(tinygltf::GetComponentSizeInBytes(type));
                for (std::size_t i = 0; i < data.size() / size; ++i) {
                    std::uint32_t x = 0;
                    std::memcpy(&x, &data[i * size], size);  // little-endian
                    indices.push_back(x);
                }
            } else {
                for (std::uint32_t i = 0; i < count; ++i) indices.push_back(i);
            }
            if (indices.size() % 3 != 0) fail(where + ": " + str(std::int64_t(indices.size())) + " indices is not whole triangles");
            for (std::size_t t = 0; t + 2 < indices.size(); t += 3) {
                draco::Mesh::Face f;
                for (int c = 0; c < 3; ++c) {
                    if (indices[t + c] >= count) fail(where + ": index " + str(indices[t + c]) + " past the vertex count");
                    f[c] = draco::PointIndex(indices[t + c]);
                }
                mesh.AddFace(f);
            }
            json ids = json::object();
            for (const auto& [name, kj] : prim["attributes"].items()) {
                const std::size_t k = kj.get<std::size_t>();
                const json& a = accessors[k];
                const int type = a["componentType"].get<int>();
                const std::size_t comps = componentsOf(a["type"].get<std::string>());
                const std::size_t element = std::size_t(tinygltf::GetComponentSizeInBytes(type)) * comps;
                if (a["count"].get<std::size_t>() != count) fail(where + "." + name + " has another count than POSITION");
                const Bytes data = accessorBytes(k);
                draco::GeometryAttribute::Type dtype = draco::GeometryAttribute::GENERIC;
                if (name == "POSITION") dtype = draco::GeometryAttribute::POSITION;
                else if (name == "NORMAL") dtype = draco::GeometryAttribute::NORMAL;
                else if (name.starts_with("TEXCOORD_")) dtype = draco::GeometryAttribute::TEX_COORD;
                else if (name.starts_with("COLOR_")) dtype = draco::GeometryAttribute::COLOR;
                draco::GeometryAttribute ga;
                ga.Init(dtype, nullptr, std::uint8_t(comps), dracoType(type), a.value("normalized", false), std::int64_t(element), 0);
                const int id = mesh.AddAttribute(ga, true, std::uint32_t(count));
                draco::PointAttribute* pa = mesh.attribute(id);
                for (std::size_t i = 0; i < count; ++i) pa->SetAttributeValue(draco::AttributeValueIndex(std::uint32_t(i)), &data[i * element]);
                ids[name] = pa->unique_id();
            }
            Bytes stream;
            for (const int method : {draco::MESH_EDGEBREAKER_ENCODING, draco::MESH_SEQUENTIAL_ENCODING}) {
                draco::Encoder encoder;
                encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 14);
                encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, 10);
                encoder.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, 12);
                encoder.SetAttributeQuantization(draco::GeometryAttribute::COLOR, 8);
                encoder.SetEncodingMethod(method);
                draco::EncoderBuffer buffer;
                const draco::Status status = encoder.EncodeMeshToBuffer(mesh, &buffer);
                if (!status.ok()) fail(where + ": the Draco encoder failed: " + status.error_msg_string());
                // Edgebreaker may split or drop vertices; the accessors'
                // counts must hold, so a stream that changes them is not used.
                draco::DecoderBuffer in;
                in.Init(buffer.data(), buffer.size());
                draco::Decoder decoder;
                auto decoded = decoder.DecodeMeshFromBuffer(&in);
                if (decoded.ok() && decoded.value()->num_points() == count &&
                    decoded.value()->num_faces() == indices.size() / 3) {
                    stream.assign(buffer.data(), buffer.data() + buffer.size());
                    break;
                }
            }
            if (stream.empty()) fail(where + ": Draco changes its vertex count whichever way it encodes it");
            const int view = addView(stream.data(), stream.size(), 0, json::object());
            prim["extensions"][kDraco] = {{"bufferView", view}, {"attributes", ids}};
            for (const auto& [name, k] : prim["attributes"].items()) compressed.insert(k.get<std::size_t>());
            if (prim.contains("indices")) compressed.insert(prim["indices"].get<std::size_t>());
        }
        for (std::size_t k : compressed) {
            accessors[k].erase("bufferView");
            accessors[k].erase("byteOffset");
        }
        dropUnusedViews();
        for (const char* list : {"extensionsUsed", "extensionsRequired"}) {
            if (!out_.contains(list)) out_[list] = json::array();
            if (std::find(out_[list].begin(), out_[list].end(), kDraco) == out_[list].end()) out_[list].push_back(kDraco);
        }
    }

    static draco::DataType dracoType(int componentType) {
        switch (componentType) {
            case TINYGLTF_COMPONENT_TYPE_BYTE: return draco::DT_INT8;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return draco::DT_UINT8;
            case TINYGLTF_COMPONENT_TYPE_SHORT: return draco::DT_INT16;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return draco::DT_UINT16;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return draco::DT_UINT32;
            default: return draco::DT_FLOAT32;
        }
    }

    // An accessor's elements, tightly packed, from the output's bufferViews.
    Bytes accessorBytes(std::size_t k) const {
        const json& a = out_["accessors"][k];
        const json& v = views_[a["bufferView"].get<std::size_t>()];
        const int type = a["componentType"].get<int>();
        const std::size_t element = std::size_t(tinygltf::GetComponentSizeInBytes(type)) * componentsOf(a["type"].get<std::string>());
        const std::size_t stride = v.contains("byteStride") ? v["byteStride"].get<std::size_t>() : element;
        const std::size_t start = v.value("byteOffset", std::size_t(0)) + a.value("byteOffset", std::size_t(0));
        const std::size_t count = a["count"].get<std::size_t>();
        Bytes out(count * element);
        for (std::size_t i = 0; i < count; ++i) std::memcpy(&out[i * element], &bin_[start + i * stride], element);
        return out;
    }

    // Drops the bufferViews nothing refers to (after Draco took their
    // accessors; or, of those in `only`, after dropEarlierBake dropped what
    // read them), renumbering the references and repacking the bytes.
    void dropUnusedViews(const std::set<int>* only = nullptr) {
        std::vector<json*> refs;  // every member holding a bufferView index
        auto collect = [&](json& o) {
            if (o.is_object() && o.contains("bufferView")) refs.push_back(&o["bufferView"]);
        };
        if (out_.contains("accessors"))
            for (json& a : out_["accessors"]) {
                collect(a);
                if (a.contains("sparse")) collect(a["sparse"]["indices"]), collect(a["sparse"]["values"]);
            }
        if (out_.contains("images")) for (json& image : out_["images"]) collect(image);
        if (out_.contains("meshes"))
            for (json& mesh : out_["meshes"])
                for (json& prim : mesh["primitives"])
                    if (prim.contains("extensions") && prim["extensions"].contains(kDraco)) collect(prim["extensions"][kDraco]);
        std::vector<int> remap(views_.size(), -1);
        for (json* r : refs) remap[r->get<std::size_t>()] = 0;
        if (only)
            for (std::size_t i = 0; i < views_.size(); ++i)
                if (!only->count(int(i))) remap[i] = 0;
        json kept = json::array();
        Bytes bin;
        for (std::size_t i = 0; i < views_.size(); ++i) {
            if (remap[i] < 0) continue;
            json v = views_[i];
            const std::size_t offset = v.value("byteOffset", std::size_t(0)), length = v["byteLength"].get<std::size_t>();
            while (bin.size() % 4 != 0) bin.push_back(0);
            for (std::size_t k = 0; k < offset % 4; ++k) bin.push_back(0);  // the view's alignment, as addView kept it
            v["byteOffset"] = bin.size();
            bin.insert(bin.end(), bin_.begin() + std::ptrdiff_t(offset), bin_.begin() + std::ptrdiff_t(offset + length));
            remap[i] = int(kept.size());
            kept.push_back(std::move(v));
        }
        for (json* r : refs) *r = remap[r->get<std::size_t>()];
        views_ = std::move(kept);
        bin_ = std::move(bin);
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
            if (fallbackLength_ > 0)
                out_["buffers"].push_back({{"byteLength", fallbackLength_}, {"extensions", {{kMeshopt, {{"fallback", true}}}}}});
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
    std::size_t fallbackLength_ = 0;  // buffers[1]'s, when compressMeshopt compressed a bufferView
    int imageSampler_ = -1;      // the sampler of added images, once there is one
    std::set<int> earlierAccessors_, earlierTextures_;  // an earlier bake's in the input (noteEarlierBake)
};

}  // namespace

void writeGltfWithAttributes(const GltfDocument& doc, const std::vector<InstanceAttributes>& added,
                             const nlohmann::json& assetExtras, const std::string& path, GltfCompression compression,
                             const GltfRootAdditions& root) {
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
        w.addRoot(root);
        w.dropEarlierBake();
        if (compression == GltfCompression::Meshopt) w.compressMeshopt();
        if (compression == GltfCompression::Draco) w.compressDraco();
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
