// libshbake-render.so's entry point: render.h's functions as a table
// (render_plugin.h). Inside the plugin the render.h names are its own.
#include "render/render_plugin.h"

using namespace shbake;

namespace {

Renderer* self(void* r) { return static_cast<Renderer*>(r); }
const Renderer* self(const void* r) { return static_cast<const Renderer*>(r); }

}  // namespace

extern "C" const shbake::detail::RenderPlugin* shbake_render_plugin() {
    static const shbake::detail::RenderPlugin plugin{
        &gltfTransfer,
        &gltfCameras,
        &frameBounds,
        &orbitCamera,
        &projectionMatrix,
        &shBackground,
        &probeBackground,
        &unpremultiply,
        [](const RenderScene& scene, const RenderSettings& settings) -> void* { return new Renderer(scene, settings); },
        [](void* r) { delete self(r); },
        [](const void* r) { return self(r)->rendererName(); },
        [](const void* r) -> const std::vector<int>& { return self(r)->supportedSamples(); },
        [](const void* r, std::size_t k) { return self(r)->primitiveShading(k); },
        [](void* r, const SHCoefficients& radiance) { self(r)->setLighting(radiance); },
        [](void* r, const Background& background) { self(r)->setBackground(background); },
        [](void* r, const Camera& camera, const Mat3& rotation, Pipeline pipeline, FrameTiming* timing) {
            return self(r)->render(camera, rotation, pipeline, timing);
        },
        [](void* r, const Camera& camera, const Mat3& rotation, Pipeline pipeline, FrameTiming* timing) {
            self(r)->draw(camera, rotation, pipeline, timing);
        },
        [](void* r, std::vector<float> radiance) { self(r)->setVertexRadiance(std::move(radiance)); },
    };
    return &plugin;
}
