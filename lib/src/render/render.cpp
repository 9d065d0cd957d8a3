// The renderer of render.h: set-up, one frame and its read-back, and the
// public methods. render_impl.h lists the files with the rest.
#include "shbake/render/render.h"

#include <algorithm>
#include <cstring>
#include <iterator>

#include "render/render_impl.h"
#include "shbake/core/error.h"
#include "shbake/core/sh.h"

namespace shbake {
using namespace detail;

void unpremultiply(Image& image) {
    for (std::size_t i = 0; i + 3 < image.rgba.size(); i += 4) {
        const float a = image.rgba[i + 3];
        for (int c = 0; c < 3; ++c) image.rgba[i + c] = a > 0 ? image.rgba[i + c] / a : 0.0f;
    }
}

Renderer::Impl::Impl(const RenderScene& scene, const RenderSettings& s) : context(s.threads), settings(s), scenePath(scene.scene.path) {
    lighting.rgb = {RGB{0, 0, 0}};  // black until setLighting
    if (s.width < 1 || s.height < 1 || s.width > 16384 || s.height > 16384)
        throw Error(kGl, "image size " + std::to_string(s.width) + "x" + std::to_string(s.height) +
                             " is out of range (1 to 16384)");
    // Framebuffer memory, checked before anything is allocated: the
    // output (RGBA32F + depth, 20 bytes a pixel) and, multisampled, as
    // much again per sample.
    const double bytes = double(s.width) * s.height * 20 * (s.samples > 1 ? 1 + s.samples : 1);
    if (bytes > kMaxFramebufferBytes)
        throw Error(kGl, "a " + std::to_string(s.width) + "x" + std::to_string(s.height) + " image with " +
                             std::to_string(s.samples) + " samples needs " + std::to_string(int(bytes / (1 << 20))) +
                             " MiB of framebuffers, more than " + std::to_string(int(kMaxFramebufferBytes / (1 << 20))) + " MiB");
    querySamples();
    if (std::find(samplesOffered.begin(), samplesOffered.end(), s.samples) == samplesOffered.end()) {
        std::string list;
        for (int n : samplesOffered) list += (list.empty() ? "" : ", ") + std::to_string(n);
        throw Error(kGl, std::to_string(s.samples) + " samples per pixel are not offered by " + context.renderer() +
                             " (offered: " + list + ")");
    }
    upload(scene);
    shadows.setBounds(scene.scene.boundsMin, scene.scene.boundsMax);
    buildPrograms();
    buildFramebuffers();
    glCreateVertexArrays(1, &emptyVao);
    gl::check("setting up the renderer");
}

Renderer::Impl::~Impl() {
    shadows.release();
    for (const gl::Program* p : {&forwardProgram, &visibilityProgram, &backgroundProgram, &resolveProgram, &extractProgram})
        glDeleteProgram(p->id);
    glDeleteBuffers(1, &extractBuffer);
    const GLuint buffers[] = {positions, normals, uvs, indices, radianceBuffer};
    glDeleteBuffers(GLsizei(std::size(buffers)), buffers);
    glDeleteVertexArrays(1, &vao);
    glDeleteVertexArrays(1, &emptyVao);
    if (!textures.empty()) glDeleteTextures(GLsizei(textures.size()), textures.data());
    const GLuint more[] = {probeTexture, outColour, outDepth, msColour, msDepth, visId, visAttr, visAlbedo, visDepth};
    glDeleteTextures(GLsizei(std::size(more)), more);
    const GLuint fbos[] = {outFbo, msFbo, visFbo};
    glDeleteFramebuffers(3, fbos);
}

void Renderer::Impl::querySamples() {
    samplesOffered = {1};
    // Every attachment format used must offer the count.
    std::vector<int> common;
    bool first = true;
    for (GLenum format : {GL_RGBA32F, GL_RGBA32UI, GL_DEPTH_COMPONENT32F}) {
        GLint n = 0;
        glGetInternalformativ(GL_TEXTURE_2D_MULTISAMPLE, format, GL_NUM_SAMPLE_COUNTS, 1, &n);
        std::vector<GLint> counts(std::size_t(std::max(n, 0)));
        if (n > 0) glGetInternalformativ(GL_TEXTURE_2D_MULTISAMPLE, format, GL_SAMPLES, n, counts.data());
        std::vector<int> these(counts.begin(), counts.end());
        std::sort(these.begin(), these.end());
        if (first) common = these;
        else {
            std::vector<int> both;
            std::set_intersection(common.begin(), common.end(), these.begin(), these.end(), std::back_inserter(both));
            common = both;
        }
        first = false;
    }
    for (int n : common)
        if (n > 1) samplesOffered.push_back(n);
    gl::check("querying sample counts");
}

// One frame into `img` (read back from OpenGL unless the CPU made it).
void Renderer::Impl::frame(const Camera& cam, const Mat3& rotation, Pipeline pipeline, FrameTiming* timing, Image* img) {
    eye = cameraEye(cam);
    if (pipeline != Pipeline::Visibility &&
        std::any_of(texels.begin(), texels.end(), [](const auto& t) { return t && t->glossy; }))
        throw Error(scenePath, "glossy per-texel transfer renders in the visibility pipeline only (--pipeline visibility or auto)");
    if (pipeline == Pipeline::Visibility) {
        visibilityCpu(cam, rotation, timing, img ? *img : cpuScratch);
        return;
    }
    if (pipeline == Pipeline::Forward) forward(cam, rotation, timing);
    else visibilityGl(cam, rotation, timing);
    if (img) {
        *img = readBack(timing);
    } else {
        const auto t0 = Clock::now();
        glFinish();
        gl::check("finishing the frame");
        if (timing) timing->readback += secondsSince(t0);
    }
}

Image Renderer::Impl::readBack(FrameTiming* timing) {
    const auto t0 = Clock::now();
    Image img;
    img.width = settings.width, img.height = settings.height;
    const std::size_t row = std::size_t(img.width) * 4;
    std::vector<float> raw(row * img.height);
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glNamedFramebufferReadBuffer(outFbo, GL_COLOR_ATTACHMENT0);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, outFbo);
    glReadPixels(0, 0, img.width, img.height, GL_RGBA, GL_FLOAT, raw.data());
    gl::check("reading the image back");
    img.rgba.resize(raw.size());
    for (int y = 0; y < img.height; ++y)  // OpenGL's first row is the bottom one
        std::memcpy(&img.rgba[std::size_t(y) * row], &raw[std::size_t(img.height - 1 - y) * row], row * sizeof(float));
    if (timing) timing->readback += secondsSince(t0);
    return img;
}

Renderer::Renderer(const RenderScene& scene, const RenderSettings& settings)
    : impl_(std::make_unique<Impl>(scene, settings)) {}
Renderer::~Renderer() = default;

std::string Renderer::rendererName() const { return impl_->context.renderer(); }
const std::vector<int>& Renderer::supportedSamples() const { return impl_->samplesOffered; }
Shading Renderer::primitiveShading(std::size_t k) const { return impl_->prims.at(k).shading; }

void Renderer::setLighting(const SHCoefficients& radiance) {
    if (radiance.quantity != Quantity::Radiance) throw Error("", "rendering needs radiance coefficients L_lm");
    if (radiance.rgb.size() != std::size_t(shCount(radiance.lmax))) throw Error("", "lighting has the wrong coefficient count");
    impl_->lighting = radiance;
}

void Renderer::setBackground(const Background& background) { impl_->setBackground(background); }

void Renderer::setVertexRadiance(std::vector<float> radiance) {
    if (!radiance.empty() && radiance.size() != std::size_t(impl_->totalVertices) * 4)
        throw Error("", "per-vertex radiance for " + std::to_string(radiance.size() / 4) + " of " +
                            std::to_string(impl_->totalVertices) + " vertices");
    impl_->vertexRadianceGiven = std::move(radiance);
}

Image Renderer::render(const Camera& camera, const Mat3& lightRotation, Pipeline pipeline, FrameTiming* timing) {
    const auto t0 = Clock::now();
    Image img;
    impl_->frame(camera, lightRotation, pipeline, timing, &img);
    if (timing) timing->total += secondsSince(t0);
    return img;
}

void Renderer::draw(const Camera& camera, const Mat3& lightRotation, Pipeline pipeline, FrameTiming* timing) {
    const auto t0 = Clock::now();
    impl_->frame(camera, lightRotation, pipeline, timing, nullptr);
    if (timing) timing->total += secondsSince(t0);
}

}  // namespace shbake
