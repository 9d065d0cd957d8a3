// The cameras of a glTF file (glTF 2.0 §3.10) for `evaluate --camera`.
#include <cmath>
#include <cstring>

#include "render/render_glossy.h"
#include "shbake/transfer/brdf_table.h"
#include "shbake/core/error.h"
#include "shbake/render/render.h"
#include "shbake/core/sh.h"
#include "shbake/mesh/transfer_format.h"
#include "mesh/tinygltf.h"
#include "render/render_texel.h"
#include "render/render_texel_glossy.h"
#include "shbake/transfer/texel_glossy.h"

namespace shbake {

std::vector<Camera> gltfCameras(const GltfDocument& doc) {
    const tinygltf::Model& model = doc.model().model;
    const std::string& path = doc.path();
    std::vector<Camera> cameras;
    for (const SceneNode& sn : defaultSceneNodes(model)) {
        const tinygltf::Node& n = model.nodes[sn.node];
        if (n.camera < 0) continue;
        const std::string where = "nodes[" + std::to_string(sn.node) + "]";
        const tinygltf::Camera& c = model.cameras[n.camera];
        Camera cam;
        cam.name = !c.name.empty() ? c.name : n.name;
        cam.gltfIndex = n.camera;
        // glTF cameras are rigid, but a scaled parent is allowed: the general inverse.
        if (!inverse(sn.world, cam.view)) throw Error(path, where + " has a singular world transform");
        const std::string what = "cameras[" + std::to_string(n.camera) + "]";
        if (c.type == "orthographic") {
            cam.orthographic = true;
            cam.xmag = c.orthographic.xmag, cam.ymag = c.orthographic.ymag;
            cam.znear = c.orthographic.znear, cam.zfar = c.orthographic.zfar;
            if (!(cam.ymag != 0) || !(cam.zfar > cam.znear) || cam.znear < 0)
                throw Error(path, what + ": orthographic camera needs ymag != 0 and zfar > znear >= 0");
        } else {
            cam.yfov = c.perspective.yfov;
            cam.aspect = c.perspective.aspectRatio;
            cam.znear = c.perspective.znear;
            cam.zfar = c.perspective.zfar;
            if (!(cam.yfov > 0 && cam.yfov < 3.14159) || !(cam.znear > 0) || (cam.zfar != 0 && !(cam.zfar > cam.znear)))
                throw Error(path, what + ": perspective camera needs 0 < yfov < pi, znear > 0 and zfar > znear");
        }
        cameras.push_back(cam);
    }
    return cameras;
}

}  // namespace shbake

namespace shbake {
namespace {

using nlohmann::json;

const json& at(const json& j, const char* key) {
    static const json null;
    if (!j.is_object()) return null;
    auto it = j.find(key);
    return it == j.end() ? null : *it;
}

}  // namespace

std::vector<PrimitiveTransfer> gltfTransfer(const GltfDocument& doc, const Scene& scene) {
    const GltfModel& gm = doc.model();
    const tinygltf::Model& model = gm.model;
    const std::string& path = doc.path();
    const json* assetConventions = findTransferConventions(at(at(gm.doc, "asset"), "extras"));
    std::vector<PrimitiveTransfer> out(scene.primitives.size());
    BrdfMatrixCache lobeMatrices;  // glossy primitives that share lobes compute them once
    for (std::size_t k = 0; k < scene.primitives.size(); ++k) {
        const ScenePrimitive& sp = scene.primitives[k];
        if (sp.mesh < 0 || sp.mesh >= int(model.meshes.size()) || sp.primitive < 0 ||
            sp.primitive >= int(model.meshes[sp.mesh].primitives.size()))
            continue;
        const tinygltf::Primitive& prim = model.meshes[sp.mesh].primitives[sp.primitive];
        const std::string where = "meshes[" + std::to_string(sp.mesh) + "].primitives[" + std::to_string(sp.primitive) + "]";
        int attributes = 0;
        while (prim.attributes.count(transferAttributeName(attributes))) ++attributes;
        const json* conventions = nullptr;
        const json& meshes = at(gm.doc, "meshes");
        if (meshes.is_array() && sp.mesh < int(meshes.size())) {
            const json& prims = at(meshes[sp.mesh], "primitives");
            if (prims.is_array() && sp.primitive < int(prims.size())) conventions = findTransferConventions(at(prims[sp.primitive], "extras"));
        }
        if (conventions && isTexelGlossy(*conventions)) {  // render_texel_glossy.h
            PrimitiveTransfer t;
            t.texels = gltfTexelGlossyTransfer(gm, *conventions, scene, k, path, where);
            t.warnings = t.texels->glossy->warnings;
            t.lmax = t.texels->layout.lmax, t.channels = 3, t.visibilityOnly = true;
            t.mode = at(*conventions, "mode").is_string() ? "per-texel glossy " + at(*conventions, "mode").get<std::string>() : "per-texel glossy";
            out[k] = std::move(t);
            continue;
        }
        if (conventions && transferEncoding(*conventions) == kGlossyMatrixEncoding) {  // render_glossy.h
            PrimitiveTransfer t;
            t.glossy = gltfGlossyTransfer(gm, *conventions, sp, path, where, &lobeMatrices);
            t.warnings = t.glossy->warnings;
            t.lmax = t.glossy->lmax, t.channels = 3;
            t.mode = at(*conventions, "mode").is_string() ? "glossy " + at(*conventions, "mode").get<std::string>() : "glossy";
            out[k] = std::move(t);
            continue;
        }
        if (conventions && transferEncoding(*conventions) == kTexelEncoding) {  // render_texel.h
            PrimitiveTransfer t;
            t.texels = gltfTexelTransfer(gm, *conventions, sp, path, where);
            t.lmax = t.texels->layout.lmax, t.channels = t.texels->layout.channels;
            t.mode = at(*conventions, "mode").is_string() ? "per-texel " + at(*conventions, "mode").get<std::string>() : "per-texel";
            out[k] = std::move(t);
            continue;
        }
        if (attributes == 0) continue;
        if (!conventions) conventions = assetConventions;
        if (!conventions)
            throw Error(path, where + " has " + kTransferAttributePrefix + " attributes but no \"" + kTransferSchema +
                                  "\" conventions in its extras or the asset's");
        const TransferLayout layout = transferLayoutOf(*conventions, attributes, path, where);
        const int n = layout.coefficients();
        const std::size_t nv = sp.positions.size();
        PrimitiveTransfer t;
        t.lmax = layout.lmax, t.channels = layout.channels;
        t.mode = at(*conventions, "mode").is_string() ? at(*conventions, "mode").get<std::string>() : "";
        t.coeffs.assign(nv * layout.channels * n, 0.0f);
        const TransferQuantization quantization = transferQuantizationOf(*conventions, attributes, path, where);
        for (int a = 0; a < attributes; ++a) {
            const std::string name = transferAttributeName(a);
            const int index = prim.attributes.at(name);
            if (index < 0 || index >= int(model.accessors.size())) throw Error(path, where + "." + name + " is not a valid accessor");
            const tinygltf::Accessor& acc = model.accessors[index];
            const std::string aw = where + "." + name + " (accessors[" + std::to_string(index) + "])";
            if (acc.type != TINYGLTF_TYPE_VEC4) throw Error(path, aw + " must be VEC4");
            const TransferElementReader reader = transferElementReader(quantization, a, acc.componentType, acc.normalized, path, aw);
            const std::size_t element = reader.size();
            if (acc.sparse.isSparse) throw Error(path, aw + " is sparse, which shbake does not read for transfer");
            if (acc.count != nv) throw Error(path, aw + " has " + std::to_string(acc.count) + " values for " + std::to_string(nv) + " vertices");
            if (acc.bufferView < 0 || acc.bufferView >= int(model.bufferViews.size())) throw Error(path, aw + " has no bufferView");
            const tinygltf::BufferView& view = model.bufferViews[acc.bufferView];
            if (view.buffer < 0 || view.buffer >= int(model.buffers.size())) throw Error(path, aw + ": missing buffer");
            const std::vector<unsigned char>& data = model.buffers[view.buffer].data;
            const std::size_t stride = view.byteStride ? view.byteStride : element;
            const std::size_t start = view.byteOffset + acc.byteOffset;
            if (stride < element || (nv > 0 && start + (nv - 1) * stride + element > std::min<std::size_t>(data.size(), view.byteOffset + view.byteLength)))
                throw Error(path, aw + " lies outside its bufferView");
            for (std::size_t v = 0; v < nv; ++v) {
                float f[4];
                reader.read(&data[start + v * stride], f);
                decodeTransferAttribute(layout, a, v, f, t.coeffs);
            }
        }
        out[k] = std::move(t);
    }
    return out;
}

}  // namespace shbake
