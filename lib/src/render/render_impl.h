// Private to the library: the state of render.h's Renderer, shared by the
// files that implement it, one per part of a frame:
//   render.cpp            set-up, one frame, read-back, the public methods
//   render_upload.cpp     the scene's buffers and textures on the GPU
//   render_pipelines.cpp  the OpenGL pipelines: forward, visibility, the GL resolve
//   render_radiance.cpp   the per-vertex PRT sum t_v = Σ_i L_i T_vi (CPU)
//   render_resolve.cpp    the visibility buffer read back and resolved on the
//                         CPU, beside its GLSL twin (kResolveShader)
//   render_background.cpp, render_camera.cpp, render_glossy.cpp, render_material.cpp, render_gl.cpp
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "render/render_background.h"
#include "render/render_gl.h"
#include "render/render_glossy.h"
#include "shbake/lighting/coefficients.h"
#include "shbake/render/render.h"
#include "render/render_lights.h"
#include "render/render_texel.h"

namespace shbake {
namespace detail {

inline constexpr double kPi = std::numbers::pi;
inline constexpr const char* kGl = "OpenGL";
inline constexpr double kMaxFramebufferBytes = 4.0 * (1 << 30);  // refuse larger framebuffers before allocating

using Clock = std::chrono::steady_clock;
inline double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The lighting turned by `r` (rotateCoefficients).
inline SHCoefficients rotated(SHCoefficients sh, const Mat3& r) {
    rotateCoefficients(sh, r);
    return sh;
}

// The visibility pipeline's GLSL resolve and read-back (render_resolve.cpp,
// beside the CPU resolve that mirrors them).
extern const char* const kResolveShader;
extern const char* const kExtractShader;

// Row-major floats for glProgramUniformMatrix*fv(..., GL_TRUE, ...).
inline std::array<float, 16> rowMajor(const Mat4& m) {
    std::array<float, 16> f;
    for (int i = 0; i < 16; ++i) f[i] = float(m[i / 4][i % 4]);
    return f;
}
inline std::array<float, 9> rowMajor(const Mat3& m) {
    std::array<float, 9> f;
    for (int i = 0; i < 9; ++i) f[i] = float(m[i / 3][i % 3]);
    return f;
}

// Uniform setters that skip locations the program does not use.
inline void setInt(const gl::Program& p, int loc, int v) {
    if (p.has(loc)) glProgramUniform1i(p.id, loc, v);
}
inline void setFloat(const gl::Program& p, int loc, float v) {
    if (p.has(loc)) glProgramUniform1f(p.id, loc, v);
}
inline void setVec2(const gl::Program& p, int loc, float x, float y) {
    if (p.has(loc)) glProgramUniform2f(p.id, loc, x, y);
}
inline void setVec4(const gl::Program& p, int loc, float x, float y, float z, float w) {
    if (p.has(loc)) glProgramUniform4f(p.id, loc, x, y, z, w);
}
inline void setMat3(const gl::Program& p, int loc, const Mat3& m) {
    const auto f = rowMajor(m);
    if (p.has(loc)) glProgramUniformMatrix3fv(p.id, loc, 1, GL_TRUE, f.data());
}
inline void setMat4(const gl::Program& p, int loc, const Mat4& m) {
    const auto f = rowMajor(m);
    if (p.has(loc)) glProgramUniformMatrix4fv(p.id, loc, 1, GL_TRUE, f.data());
}

}  // namespace detail

struct Renderer::Impl {
    struct Prim {
        GLint vertexBase = 0, vertexCount = 0;
        GLint triangleBase = 0, triangleCount = 0;
        GLint coeffs = 0, channels = 0;  // PRT: shCount(lmax) and 1 or 3
        Shading shading = Shading::Matrix;
        std::array<float, 4> baseColor{1, 1, 1, 1};  // diffuseFactor() and alpha
        GLuint texture = 0;  // 0: none
    };

    gl::Context context;
    RenderSettings settings;
    std::string scenePath;
    std::vector<Prim> prims;
    std::vector<int> samplesOffered;
    std::int64_t totalVertices = 0;

    SHCoefficients lighting;  // radiance, unrotated
    Background background;
    detail::BackgroundSampler backgroundSampler;  // the lat-long background's mip chain and the CPU lookup

    GLuint vao = 0, positions = 0, normals = 0, uvs = 0, indices = 0;
    GLuint radianceBuffer = 0;
    std::vector<GLuint> textures;
    GLuint probeTexture = 0;
    double probeLodBase = 0;  // log2(texels per radian) of the lat-long image
    gl::Program forwardProgram, visibilityProgram, backgroundProgram, resolveProgram, extractProgram;
    GLuint emptyVao = 0;
    // Framebuffers: `out` is single-sampled (read back), `ms` multisampled
    // (forward pass with samples > 1), `vis` the visibility buffer.
    GLuint outFbo = 0, outColour = 0, outDepth = 0;
    GLuint msFbo = 0, msColour = 0, msDepth = 0;
    GLuint visFbo = 0, visId = 0, visAttr = 0, visAlbedo = 0, visDepth = 0;
    bool visValid = false;
    Camera visCamera;

    // The visibility buffer on the CPU: the pixels any sample of which the
    // mesh covers, row by row (top first; row y's are [rowCovered[y],
    // rowCovered[y+1])), their columns, and each one's fragments
    // [coveredStart[i], coveredStart[i+1]), one per triangle covering any of
    // its samples, weighted by the fraction of samples it covers.
    struct Fragment {
        std::uint32_t mode, v0, v1, v2;  // 1 PRT, 2 matrix; the triangle's vertices
        float a0, a1, a2;                // barycentrics (PRT) or the unit normal (matrix)
        float r, g, b;                   // weight × albedo
    };
    std::vector<std::uint32_t> rowCovered, coveredColumn, coveredStart;
    std::vector<Fragment> fragments;
    std::vector<float> coverage;  // Σ weights: the fraction of samples the mesh covers
    bool cpuValid = false;
    Camera cpuCamera;
    GLuint extractBuffer = 0;
    Image cpuScratch;                     // draw()'s image in the CPU pipeline

    std::vector<float> radianceScratch;
    std::vector<float> vertexRadianceGiven;  // setVertexRadiance's t_v (empty: none)
    // Per-vertex radiance t_v = Σ_i L_i T_vi on the CPU, four floats per
    // vertex, for every pipeline (the OpenGL ones read it from a storage
    // buffer): llvmpipe runs vertex shaders on the one thread that draws,
    // where a loop over the coefficients of every vertex cost more than the
    // rest of a forward frame. The transfer is transposed once, when the
    // scene is uploaded (coefficient-major, T[c][i][v])
    // so that the sum runs over blocks of vertices with the coefficient
    // outermost: plain multiply-adds along contiguous floats, which the
    // compiler vectorises without reassociating anything. Each vertex's sum
    // has a fixed order (i = 0, 1, ...), whatever the threads.
    static constexpr std::size_t kVertexBlock = 512;
    std::vector<std::vector<float>> transposed;  // per primitive, PRT only
    std::vector<std::shared_ptr<const GlossyPrimitive>> glossy;  // per primitive, glossy PRT only
    std::array<double, 4> eye{0, 0, 1, 0};  // this frame's camera (cameraEye), for glossy transfer
    // Per-texel transfer (render_texel.h): per primitive its texels and this
    // frame's radiance image; per vertex its primitive when that has texels
    // (-1 otherwise; empty when no primitive has).
    std::vector<std::shared_ptr<const TexelPrimitive>> texels;
    std::vector<std::vector<float>> texelScratch;
    std::vector<std::int32_t> vertexTexels;
    detail::TexelGl texelGl;  // their OpenGL copy, for the forward and visibility-gl pipelines

    detail::ShadowMaps shadows;  // the directional lights' (render_lights.h)

    // render.cpp
    Impl(const RenderScene& scene, const RenderSettings& s);
    ~Impl();
    void querySamples();
    void frame(const Camera& cam, const Mat3& rotation, Pipeline pipeline, FrameTiming* timing, Image* img);
    Image readBack(FrameTiming* timing);
    // render_upload.cpp
    void upload(const RenderScene& rs);
    // render_pipelines.cpp
    void buildPrograms();
    void buildVisibilityPrograms();
    GLuint attachment(GLenum format, int samples);
    void complete(GLuint fbo, const char* what);
    void buildFramebuffers();
    void buildVisibility();
    void setBackground(const Background& bg);
    double backgroundLod(const Camera& cam) const;
    void backgroundUniforms(const gl::Program& p, const Mat4& viewProj, const Camera& cam, const Mat3& rotation);
    SHCoefficients frameLighting(const Mat3& rotation, const gl::Program& program);
    void bindBuffers();
    void drawPrimitives(const gl::Program& program, const Mat4& viewProj);
    void fullScreen(const gl::Program& program);
    void forward(const Camera& cam, const Mat3& rotation, FrameTiming* timing);
    bool rasteriseVisibility(const Camera& cam, const Mat4& viewProj);
    void visibilityGl(const Camera& cam, const Mat3& rotation, FrameTiming* timing);
    // render_lights.cpp: the shadow maps of sh.lights (rendered again where a
    // direction changed; true if any did), `shaded`'s light uniforms, the
    // CPU resolve's copies and its light term of a fragment at pixel (x, y)
    bool renderShadowMaps(const SHCoefficients& sh);
    void shadowLights(const SHCoefficients& sh, const gl::Program& shaded);
    void cpuShadowLights(const SHCoefficients& sh);
    detail::Float4 fragmentLights(const Fragment& f, int x, int y, const Mat4& invViewProj) const;
    // render_radiance.cpp
    void vertexRadiance(const SHCoefficients& sh);
    void uploadVertexRadiance(const SHCoefficients& sh);
    // render_texel.cpp
    void uploadTexels(std::size_t k, std::shared_ptr<const TexelPrimitive> t, std::size_t vertexBase, std::size_t vertices);
    void texelFrameRadiance(const SHCoefficients& sh);
    bool texelFragment(const Fragment& f, detail::Float4& c) const;
    std::string texelDefines() const;  // "#define TEXELS\n" if any primitive has texels (kTexelShader)
    void buildTexelTextures();
    void uploadTexelLighting(const SHCoefficients& sh);  // this frame's weights (the textures on first use)
    void bindTexels() const;
    // render_resolve.cpp
    void extractVisibility();
    void visibilityCpu(const Camera& cam, const Mat3& rotation, FrameTiming* timing, Image& img);
};

}  // namespace shbake
