// render.h's entry points in libshbake: each forwards to the renderer in
// libshbake-render.so (render_plugin.h), loaded on the first call, so that
// only a program that renders loads EGL and OpenGL.
#include "core/plugin.h"
#include "render/render_plugin.h"

namespace shbake {

namespace {

const detail::RenderPlugin& plugin() {
    static const detail::RenderPlugin* p =
        reinterpret_cast<const detail::RenderPlugin* (*)()>(detail::pluginEntry("render", "shbake_render_plugin"))();
    return *p;
}

}  // namespace

std::vector<PrimitiveTransfer> gltfTransfer(const GltfDocument& doc, const Scene& scene) {
    return plugin().gltfTransfer(doc, scene);
}
std::vector<Camera> gltfCameras(const GltfDocument& doc) { return plugin().gltfCameras(doc); }
Camera frameBounds(const Float3& boundsMin, const Float3& boundsMax, double yawDeg, double pitchDeg, double fovDeg,
                   double distance, double aspect) {
    return plugin().frameBounds(boundsMin, boundsMax, yawDeg, pitchDeg, fovDeg, distance, aspect);
}
Camera orbitCamera(const Camera& camera, const Float3& centre, double degrees) {
    return plugin().orbitCamera(camera, centre, degrees);
}
Mat4 projectionMatrix(const Camera& camera, double aspect) { return plugin().projectionMatrix(camera, aspect); }
Background shBackground(const SHCoefficients& radiance, int width, int height) {
    return plugin().shBackground(radiance, width, height);
}
Background probeBackground(ProbeReader& probe, int maxWidth) { return plugin().probeBackground(probe, maxWidth); }
void unpremultiply(Image& image) { plugin().unpremultiply(image); }

// Here a Renderer holds the plugin's Renderer.
struct Renderer::Impl {
    void* plugin = nullptr;
};

Renderer::Renderer(const RenderScene& scene, const RenderSettings& settings) : impl_(std::make_unique<Impl>()) {
    impl_->plugin = plugin().create(scene, settings);
}
Renderer::~Renderer() { plugin().destroy(impl_->plugin); }
std::string Renderer::rendererName() const { return plugin().rendererName(impl_->plugin); }
const std::vector<int>& Renderer::supportedSamples() const { return plugin().supportedSamples(impl_->plugin); }
Shading Renderer::primitiveShading(std::size_t k) const { return plugin().primitiveShading(impl_->plugin, k); }
void Renderer::setLighting(const SHCoefficients& radiance) { plugin().setLighting(impl_->plugin, radiance); }
void Renderer::setBackground(const Background& background) { plugin().setBackground(impl_->plugin, background); }
void Renderer::setVertexRadiance(std::vector<float> radiance) { plugin().setVertexRadiance(impl_->plugin, std::move(radiance)); }
Image Renderer::render(const Camera& camera, const Mat3& lightRotation, Pipeline pipeline, FrameTiming* timing) {
    return plugin().render(impl_->plugin, camera, lightRotation, pipeline, timing);
}
void Renderer::draw(const Camera& camera, const Mat3& lightRotation, Pipeline pipeline, FrameTiming* timing) {
    plugin().draw(impl_->plugin, camera, lightRotation, pipeline, timing);
}

}  // namespace shbake
