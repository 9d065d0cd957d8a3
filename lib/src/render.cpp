// The renderer of render.h: scene upload, the forward and visibility
// pipelines, cameras and the CPU side of the PRT sum.
#include "shbake/render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <numbers>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "render_background.h"
#include "render_gl.h"
#include "render_glossy.h"
#include "render_shaders.h"
#include "shbake/error.h"
#include "shbake/sh.h"

namespace shbake {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr const char* kGl = "OpenGL";
constexpr double kMaxFramebufferBytes = 4.0 * (1 << 30);  // refuse larger framebuffers before allocating

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Row-major floats for glProgramUniformMatrix*fv(..., GL_TRUE, ...).
std::array<float, 16> rowMajor(const Mat4& m) {
    std::array<float, 16> f;
    for (int i = 0; i < 16; ++i) f[i] = float(m[i / 4][i % 4]);
    return f;
}
std::array<float, 9> rowMajor(const Mat3& m) {
    std::array<float, 9> f;
    for (int i = 0; i < 9; ++i) f[i] = float(m[i / 3][i % 3]);
    return f;
}

// The lighting turned by `r` (SHRotation), radiance coefficients.
SHCoefficients rotated(const SHCoefficients& sh, const Mat3& r) {
    if (r == identityMat3()) return sh;
    SHCoefficients out = sh;
    std::vector<double> flat(sh.rgb.size() * 3);
    for (std::size_t i = 0; i < sh.rgb.size(); ++i)
        for (int c = 0; c < 3; ++c) flat[i * 3 + c] = sh.rgb[i][c];
    SHRotation(r, sh.lmax).apply(flat, 3);
    for (std::size_t i = 0; i < sh.rgb.size(); ++i)
        for (int c = 0; c < 3; ++c) out.rgb[i][c] = flat[i * 3 + c];
    return out;
}

bool sameCamera(const Camera& a, const Camera& b) {
    return a.view == b.view && a.orthographic == b.orthographic && a.yfov == b.yfov && a.aspect == b.aspect &&
           a.xmag == b.xmag && a.ymag == b.ymag && a.znear == b.znear && a.zfar == b.zfar;
}

std::string primitiveName(const ScenePrimitive& p, std::size_t k) {
    std::string s = "primitive " + std::to_string(k) + " (node " + std::to_string(p.node);
    if (!p.nodeName.empty()) s += " '" + p.nodeName + "'";
    return s + ", mesh " + std::to_string(p.mesh) + ", primitive " + std::to_string(p.primitive) + ")";
}

}  // namespace

void unpremultiply(Image& image) {
    for (std::size_t i = 0; i + 3 < image.rgba.size(); i += 4) {
        const float a = image.rgba[i + 3];
        for (int c = 0; c < 3; ++c) image.rgba[i + c] = a > 0 ? image.rgba[i + c] / a : 0.0f;
    }
}

// ---------------------------------------------------------------------------
// The renderer

namespace {
// Uniform setters that skip locations the program does not use.
void setInt(const gl::Program& p, int loc, int v) {
    if (p.has(loc)) glProgramUniform1i(p.id, loc, v);
}
void setFloat(const gl::Program& p, int loc, float v) {
    if (p.has(loc)) glProgramUniform1f(p.id, loc, v);
}
void setVec2(const gl::Program& p, int loc, float x, float y) {
    if (p.has(loc)) glProgramUniform2f(p.id, loc, x, y);
}
void setVec4(const gl::Program& p, int loc, float x, float y, float z, float w) {
    if (p.has(loc)) glProgramUniform4f(p.id, loc, x, y, z, w);
}
void setMat3(const gl::Program& p, int loc, const Mat3& m) {
    const auto f = rowMajor(m);
    if (p.has(loc)) glProgramUniformMatrix3fv(p.id, loc, 1, GL_TRUE, f.data());
}
void setMat4(const gl::Program& p, int loc, const Mat4& m) {
    const auto f = rowMajor(m);
    if (p.has(loc)) glProgramUniformMatrix4fv(p.id, loc, 1, GL_TRUE, f.data());
}
}  // namespace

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

    // The visibility buffer on the CPU: per pixel (top row first) its
    // fragments [pixelStart[p], pixelStart[p+1]), one per triangle covering
    // any of its samples, weighted by the fraction of samples it covers.
    struct Fragment {
        std::uint32_t mode, v0, v1, v2;  // 1 PRT, 2 matrix; the triangle's vertices
        float a0, a1, a2;                // barycentrics (PRT) or the unit normal (matrix)
        float r, g, b;                   // weight × albedo
    };
    std::vector<std::uint32_t> pixelStart;
    std::vector<Fragment> fragments;
    std::vector<float> coverage;  // Σ weights: the fraction of samples the mesh covers
    bool cpuValid = false;
    Camera cpuCamera;
    GLuint extractBuffer = 0;
    Image cpuScratch;                     // draw()'s image in the CPU pipeline

    std::vector<float> radianceScratch;

    Impl(const RenderScene& scene, const RenderSettings& s) : context(s.threads), settings(s), scenePath(scene.scene.path) {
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
        buildPrograms();
        buildFramebuffers();
        glCreateVertexArrays(1, &emptyVao);
        gl::check("setting up the renderer");
    }

    ~Impl() {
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

    void querySamples() {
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

    template <class T>
    static GLuint makeBuffer(const std::vector<T>& data, GLbitfield flags = 0) {
        GLuint b = 0;
        glCreateBuffers(1, &b);
        // At least 16 bytes (OpenGL refuses empty storage), zero-padded.
        const std::size_t bytes = std::max<std::size_t>(data.size() * sizeof(T), 16);
        std::vector<unsigned char> padded;
        const void* src = data.data();
        if (data.size() * sizeof(T) < bytes) {
            padded.assign(bytes, 0);
            if (!data.empty()) std::memcpy(padded.data(), data.data(), data.size() * sizeof(T));
            src = padded.data();
        }
        glNamedBufferStorage(b, GLsizeiptr(bytes), src, flags);
        return b;
    }

    void upload(const RenderScene& rs) {
        const Scene& scene = rs.scene;
        GLint maxBlock = 0;
        glGetIntegerv(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &maxBlock);
        transposed.assign(scene.primitives.size(), {});
        glossy.assign(scene.primitives.size(), nullptr);
        if (!rs.transfer.empty() && rs.transfer.size() != scene.primitives.size())
            throw Error(scene.path, "transfer given for " + std::to_string(rs.transfer.size()) + " of " +
                                        std::to_string(scene.primitives.size()) + " primitives");
        std::vector<Float3> pos, nrm;
        std::vector<Float2> uv;
        std::vector<std::uint32_t> idx;
        for (std::size_t k = 0; k < scene.primitives.size(); ++k) {
            const ScenePrimitive& p = scene.primitives[k];
            const PrimitiveTransfer* t = rs.transfer.empty() ? nullptr : &rs.transfer[k];
            const std::size_t nv = p.positions.size();
            if (p.normals.size() != nv)
                throw Error(scene.path, primitiveName(p, k) + " has " + std::to_string(p.normals.size()) + " normals for " +
                                            std::to_string(nv) + " vertices");
            if (p.triangles.size() % 3 != 0) throw Error(scene.path, primitiveName(p, k) + ": index count is not a multiple of 3");
            for (std::uint32_t i : p.triangles)
                if (i >= nv) throw Error(scene.path, primitiveName(p, k) + ": vertex index " + std::to_string(i) + " out of range");
            if (double(totalVertices) + nv > 2e9 || double(idx.size()) + p.triangles.size() > 2e9)
                throw Error(scene.path, "more than 2e9 vertices or indices");
            Prim q;
            q.vertexBase = GLint(totalVertices);
            q.vertexCount = GLint(nv);
            q.triangleBase = GLint(idx.size() / 3);
            q.triangleCount = GLint(p.triangles.size() / 3);
            const std::array<float, 3> diffuse = diffuseFactor(p);
            q.baseColor = {diffuse[0], diffuse[1], diffuse[2], p.baseColorFactor[3]};
            const bool hasTransfer = t && t->present();
            if (hasTransfer) {
                if (t->lmax > kMaxLmax || (t->channels != 1 && t->channels != 3))
                    throw Error(scene.path, primitiveName(p, k) + ": transfer must have 1 or 3 channels and lmax <= " +
                                                std::to_string(kMaxLmax));
                if (!t->glossy && t->coeffs.size() != nv * std::size_t(t->channels) * shCount(t->lmax))
                    throw Error(scene.path, primitiveName(p, k) + ": transfer holds " + std::to_string(t->coeffs.size()) +
                                                " values, " + std::to_string(nv) + " vertices need " +
                                                std::to_string(nv * t->channels * shCount(t->lmax)));
            }
            if (settings.shading == Shading::Prt && !hasTransfer)
                throw Error(scene.path, primitiveName(p, k) +
                                            " has no transfer: bake it with shbake prt, or shade with the irradiance matrices");
            q.shading = settings.shading == Shading::Matrix || !hasTransfer ? Shading::Matrix : Shading::Prt;
            if (q.shading == Shading::Prt && t->glossy) {  // render_glossy.h: the whole exit radiance per vertex
                q.coeffs = shCount(t->lmax);
                q.channels = 3;
                q.baseColor = {1, 1, 1, q.baseColor[3]};
                glossy[k] = t->glossy;
            } else if (q.shading == Shading::Prt) {
                q.coeffs = shCount(t->lmax);
                q.channels = t->channels;
                // Coefficient-major, T[c][i][v] (vertexRadiance says why).
                const std::size_t n = std::size_t(q.coeffs);
                std::vector<float>& tt = transposed[k];
                tt.resize(t->coeffs.size());
                for (std::size_t v = 0; v < nv; ++v)
                    for (int c = 0; c < t->channels; ++c)
                        for (std::size_t i = 0; i < n; ++i) tt[(c * n + i) * nv + v] = t->coeffs[(v * t->channels + c) * n + i];
            }
            const std::vector<Float2>& texUv = p.baseColorTexCoord == 0 ? p.uv0 : p.baseColorUv;
            if (p.baseColorTexture >= 0 && p.baseColorTexture < int(scene.textures.size()) &&
                !scene.textures[p.baseColorTexture].rgb.empty() && texUv.size() == nv)
                q.texture = glossy[k] ? 0 : GLuint(p.baseColorTexture) + 1;  // resolved to a GL name below
            pos.insert(pos.end(), p.positions.begin(), p.positions.end());
            nrm.insert(nrm.end(), p.normals.begin(), p.normals.end());
            if (q.texture) uv.insert(uv.end(), texUv.begin(), texUv.end());
            else uv.resize(uv.size() + nv, Float2{0, 0});
            for (std::uint32_t i : p.triangles) idx.push_back(i + std::uint32_t(totalVertices));
            totalVertices += std::int64_t(nv);
            prims.push_back(q);
        }
        if (double(pos.size()) * 12 > maxBlock) throw Error(scene.path, "too many vertices for the driver's storage buffer limit");

        positions = makeBuffer(pos);
        normals = makeBuffer(nrm);
        uvs = makeBuffer(uv);
        indices = makeBuffer(idx);
        radianceBuffer = makeBuffer(std::vector<float>(std::size_t(totalVertices) * 4), GL_DYNAMIC_STORAGE_BIT);

        glCreateVertexArrays(1, &vao);
        glVertexArrayVertexBuffer(vao, 0, positions, 0, sizeof(Float3));
        glVertexArrayVertexBuffer(vao, 1, normals, 0, sizeof(Float3));
        glVertexArrayVertexBuffer(vao, 2, uvs, 0, sizeof(Float2));
        for (GLuint a = 0; a < 3; ++a) {
            glEnableVertexArrayAttrib(vao, a);
            glVertexArrayAttribFormat(vao, a, a == 2 ? 2 : 3, GL_FLOAT, GL_FALSE, 0);
            glVertexArrayAttribBinding(vao, a, a);
        }
        glVertexArrayElementBuffer(vao, indices);
        gl::check("uploading the scene");

        // Base colour textures: linear RGB, the glTF sampler's wrap modes,
        // trilinear filtering.
        textures.assign(scene.textures.size(), 0);
        for (std::size_t t = 0; t < scene.textures.size(); ++t) {
            const SceneTexture& tex = scene.textures[t];
            if (tex.rgb.empty()) continue;
            bool used = false;
            for (const Prim& q : prims) used |= q.texture == t + 1;
            if (!used) continue;
            GLint maxSize = 0;
            glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxSize);
            if (tex.width > maxSize || tex.height > maxSize)
                throw Error(scene.path, "textures[" + std::to_string(t) + "] is larger than the driver's " +
                                            std::to_string(maxSize) + " texels");
            GLuint name = 0;
            glCreateTextures(GL_TEXTURE_2D, 1, &name);
            const int levels = 1 + int(std::floor(std::log2(std::max(tex.width, tex.height))));
            // Float texels carry the decoded linear values exactly; above 4M
            // texels half floats (relative error ≤ 2^-11) keep memory down.
            const bool big = std::int64_t(tex.width) * tex.height > (std::int64_t(1) << 22);
            glTextureStorage2D(name, levels, big ? GL_RGB16F : GL_RGB32F, tex.width, tex.height);
            glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
            glTextureSubImage2D(name, 0, 0, 0, tex.width, tex.height, GL_RGB, GL_FLOAT, tex.rgb.data());
            glGenerateTextureMipmap(name);
            glTextureParameteri(name, GL_TEXTURE_WRAP_S, tex.wrapS);
            glTextureParameteri(name, GL_TEXTURE_WRAP_T, tex.wrapT);
            glTextureParameteri(name, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
            glTextureParameteri(name, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
            textures[t] = name;
            gl::check("uploading a texture");
        }
        for (Prim& q : prims)
            if (q.texture) q.texture = textures[q.texture - 1];
    }

    void buildPrograms() {
        using namespace shaders;
        const std::string head = "#version 430 core\n";
        forwardProgram = gl::program("forward", {{GL_VERTEX_SHADER, head + "#define FORWARD\n" + kCommon + kVertex},
                                                 {GL_FRAGMENT_SHADER, head + kCommon + kAlbedo + kForwardFragment}});
        backgroundProgram = gl::program("background", {{GL_VERTEX_SHADER, head + kFullScreenVertex},
                                                       {GL_FRAGMENT_SHADER, head + kCommon + detail::kBackgroundShader + kBackgroundFragment}});
        for (const gl::Program* p : {&forwardProgram, &backgroundProgram})
            setVec2(*p, kViewport, float(settings.width), float(settings.height));
        gl::check("setting uniforms");
    }

    // The visibility pipelines' programs, compiled on first use (llvmpipe
    // compiles a shader in tens of milliseconds; a single image needs none).
    void buildVisibilityPrograms() {
        if (visibilityProgram.id) return;
        using namespace shaders;
        const std::string head = "#version 430 core\n";
        const std::string samples = "#define SAMPLES " + std::to_string(settings.samples) + "\n";
        visibilityProgram = gl::program("visibility", {{GL_VERTEX_SHADER, head + kCommon + kVertex},
                                                       {GL_FRAGMENT_SHADER, head + kCommon + kAlbedo + kVisibilityFragment}});
        resolveProgram = gl::program("resolve", {{GL_VERTEX_SHADER, head + kFullScreenVertex},
                                                 {GL_FRAGMENT_SHADER, head + samples + kCommon + detail::kBackgroundShader +
                                                                          kVisibilityInputs + kResolveFragment}});
        extractProgram = gl::program("extract", {{GL_COMPUTE_SHADER, head + samples + kVisibilityInputs + kExtractCompute}});
        for (const gl::Program* p : {&visibilityProgram, &resolveProgram, &extractProgram})
            setVec2(*p, kViewport, float(settings.width), float(settings.height));
        gl::check("setting uniforms");
    }

    GLuint attachment(GLenum format, int samples) {
        GLuint t = 0;
        if (samples > 1) {
            glCreateTextures(GL_TEXTURE_2D_MULTISAMPLE, 1, &t);
            glTextureStorage2DMultisample(t, samples, format, settings.width, settings.height, GL_TRUE);
        } else {
            glCreateTextures(GL_TEXTURE_2D, 1, &t);
            glTextureStorage2D(t, 1, format, settings.width, settings.height);
            glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
            glTextureParameteri(t, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        }
        return t;
    }

    void complete(GLuint fbo, const char* what) {
        const GLenum status = glCheckNamedFramebufferStatus(fbo, GL_DRAW_FRAMEBUFFER);
        if (status != GL_FRAMEBUFFER_COMPLETE) {
            char buf[96];
            std::snprintf(buf, sizeof buf, "the %s framebuffer is incomplete (status 0x%x)", what, unsigned(status));
            throw Error(kGl, buf);
        }
    }

    void buildFramebuffers() {
        const int n = settings.samples;
        glCreateFramebuffers(1, &outFbo);
        outColour = attachment(GL_RGBA32F, 1);
        outDepth = attachment(GL_DEPTH_COMPONENT32F, 1);
        glNamedFramebufferTexture(outFbo, GL_COLOR_ATTACHMENT0, outColour, 0);
        glNamedFramebufferTexture(outFbo, GL_DEPTH_ATTACHMENT, outDepth, 0);
        complete(outFbo, "output");
        if (n > 1) {
            glCreateFramebuffers(1, &msFbo);
            msColour = attachment(GL_RGBA32F, n);
            msDepth = attachment(GL_DEPTH_COMPONENT32F, n);
            glNamedFramebufferTexture(msFbo, GL_COLOR_ATTACHMENT0, msColour, 0);
            glNamedFramebufferTexture(msFbo, GL_DEPTH_ATTACHMENT, msDepth, 0);
            complete(msFbo, "multisampled");
        }
        gl::check("creating framebuffers");
    }

    // The visibility buffer is allocated on first use (the forward pipeline
    // never needs its memory).
    void buildVisibility() {
        buildVisibilityPrograms();
        if (visFbo) return;
        // 52 bytes a sample on OpenGL's side, as much again compacted on the CPU's.
        const double bytes = double(settings.width) * settings.height * settings.samples * 104;
        if (bytes > kMaxFramebufferBytes)
            throw Error(kGl, "the visibility buffer of a " + std::to_string(settings.width) + "x" +
                                 std::to_string(settings.height) + " image with " + std::to_string(settings.samples) +
                                 " samples needs " + std::to_string(int(bytes / (1 << 20))) + " MiB; use the forward pipeline");
        const int n = settings.samples;
        glCreateFramebuffers(1, &visFbo);
        visId = attachment(GL_RGBA32UI, n);
        visAttr = attachment(GL_RGBA32F, n);
        visAlbedo = attachment(GL_RGBA32F, n);
        visDepth = attachment(GL_DEPTH_COMPONENT32F, n);
        glNamedFramebufferTexture(visFbo, GL_COLOR_ATTACHMENT0, visId, 0);
        glNamedFramebufferTexture(visFbo, GL_COLOR_ATTACHMENT1, visAttr, 0);
        glNamedFramebufferTexture(visFbo, GL_COLOR_ATTACHMENT2, visAlbedo, 0);
        glNamedFramebufferTexture(visFbo, GL_DEPTH_ATTACHMENT, visDepth, 0);
        const GLenum draw[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
        glNamedFramebufferDrawBuffers(visFbo, 3, draw);
        complete(visFbo, "visibility");
        gl::check("creating the visibility buffer");
    }

    void setBackground(const Background& bg) {
        background = bg;
        if (probeTexture) glDeleteTextures(1, &probeTexture);
        probeTexture = 0;
        if (bg.kind != Background::Kind::LatLong) return;
        GLint maxSize = 0;
        glGetIntegerv(GL_MAX_TEXTURE_SIZE, &maxSize);
        if (bg.width < 1 || bg.height < 1 || bg.rgb.size() != std::size_t(bg.width) * bg.height * 3)
            throw Error(kGl, "background image has no pixels");
        if (bg.width > maxSize || bg.height > maxSize)
            throw Error(kGl, "background image " + std::to_string(bg.width) + "x" + std::to_string(bg.height) +
                                 " is larger than the driver's " + std::to_string(maxSize) + " texels");
        // The mip chain is made once (BackgroundSampler) and given to OpenGL
        // level by level, so that the shaders and the CPU pipeline sample the
        // same texels.
        backgroundSampler.setImage(bg);
        const auto& probeLevels = backgroundSampler.levels();
        glCreateTextures(GL_TEXTURE_2D, 1, &probeTexture);
        glTextureStorage2D(probeTexture, GLsizei(probeLevels.size()), GL_RGBA32F, bg.width, bg.height);
        glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
        for (std::size_t l = 0; l < probeLevels.size(); ++l)
            glTextureSubImage2D(probeTexture, GLint(l), 0, 0, probeLevels[l].w, probeLevels[l].h, GL_RGBA, GL_FLOAT,
                                probeLevels[l].rgba.data());
        glTextureParameteri(probeTexture, GL_TEXTURE_WRAP_S, GL_REPEAT);
        glTextureParameteri(probeTexture, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
        glTextureParameteri(probeTexture, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
        glTextureParameteri(probeTexture, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
        probeLodBase = std::log2(bg.width / (2 * kPi));
        gl::check("uploading the background");
    }

    // Mip level of the background: log2 of texels per pixel at the image
    // centre (one pixel spans 2 tan(yfov/2) / height radians there); constant
    // over the image, so the seam of atan and the poles get no derivative
    // spikes.
    double backgroundLod(const Camera& cam) const {
        const double pixelAngle = cam.orthographic ? 0 : 2 * std::tan(cam.yfov / 2) / settings.height;
        return pixelAngle > 0 ? std::max(0.0, probeLodBase + std::log2(pixelAngle)) : 0.0;
    }

    // Uniforms of the background lookup for this camera and rotation, in the
    // background and resolve programs.
    void backgroundUniforms(const gl::Program& p, const Mat4& viewProj, const Camera& cam, const Mat3& rotation) {
        setMat4(p, shaders::kInvViewProj, detail::inverse(viewProj));
        setMat3(p, shaders::kInvLightRot, transpose(rotation));
        const int kind = background.kind == Background::Kind::Transparent ? 0 : background.kind == Background::Kind::Colour ? 1 : 2;
        setInt(p, shaders::kBgKind, kind);
        setVec4(p, shaders::kBgColour, float(background.colour[0]), float(background.colour[1]), float(background.colour[2]), 1.0f);
        const double lod = backgroundLod(cam);
        setFloat(p, shaders::kBgLod, float(lod));
        // At level 0 textureLod filters with the magnification filter: a
        // minification filter without mipmaps gives the same texels and spares
        // llvmpipe its (three times slower) trilinear path.
        if (probeTexture)
            glTextureParameteri(probeTexture, GL_TEXTURE_MIN_FILTER, lod > 0 ? GL_LINEAR_MIPMAP_LINEAR : GL_LINEAR);
        glBindTextureUnit(shaders::kProbeUnit, probeTexture);
    }

    // The lighting of this frame: rotated coefficients for the PRT sum and
    // the three irradiance matrices.
    SHCoefficients frameLighting(const Mat3& rotation, const gl::Program& program) {
        const SHCoefficients sh = rotated(lighting, rotation);
        const IrradianceMatrices m = irradianceMatrices(sh);
        for (int c = 0; c < 3; ++c) setMat4(program, shaders::kM + c, m.rgb[c]);
        return sh;
    }

    void bindBuffers() {
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, shaders::kPositionBinding, positions);
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, shaders::kIndexBinding, indices);
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, shaders::kRadianceBinding, radianceBuffer);
    }

    void drawPrimitives(const gl::Program& program, const Mat4& viewProj) {
        setMat4(program, shaders::kViewProj, viewProj);
        glUseProgram(program.id);
        glBindVertexArray(vao);
        glEnable(GL_DEPTH_TEST);
        glDepthFunc(GL_LESS);
        glDepthMask(GL_TRUE);
        for (const Prim& q : prims) {
            if (q.triangleCount == 0) continue;
            setInt(program, shaders::kMode, q.shading == Shading::Prt ? 1 : 2);
            setInt(program, shaders::kTriangleBase, q.triangleBase);
            setVec4(program, shaders::kBaseColor, q.baseColor[0], q.baseColor[1], q.baseColor[2], q.baseColor[3]);
            setInt(program, shaders::kHasTexture, q.texture ? 1 : 0);
            glBindTextureUnit(shaders::kBaseColorUnit, q.texture);
            glDrawElements(GL_TRIANGLES, q.triangleCount * 3, GL_UNSIGNED_INT,
                           reinterpret_cast<const void*>(std::uintptr_t(q.triangleBase) * 3 * sizeof(std::uint32_t)));
        }
    }

    void fullScreen(const gl::Program& program) {
        glUseProgram(program.id);
        glBindVertexArray(emptyVao);
        glDisable(GL_DEPTH_TEST);
        glDepthMask(GL_FALSE);
        glDrawArrays(GL_TRIANGLES, 0, 3);
        glDepthMask(GL_TRUE);
    }

    void forward(const Camera& cam, const Mat3& rotation, FrameTiming* timing) {
        auto t0 = Clock::now();
        const double aspect = double(settings.width) / settings.height;
        const Mat4 viewProj = multiply(projectionMatrix(cam, aspect), cam.view);
        const SHCoefficients sh = frameLighting(rotation, forwardProgram);
        uploadVertexRadiance(sh);
        if (timing) timing->lighting += secondsSince(t0);

        t0 = Clock::now();
        const GLuint fbo = settings.samples > 1 ? msFbo : outFbo;
        glBindFramebuffer(GL_FRAMEBUFFER, fbo);
        glViewport(0, 0, settings.width, settings.height);
        const float clear[4] = {0, 0, 0, 0}, one = 1;
        glClearNamedFramebufferfv(fbo, GL_COLOR, 0, clear);
        glClearNamedFramebufferfv(fbo, GL_DEPTH, 0, &one);
        bindBuffers();
        if (background.kind != Background::Kind::Transparent) {
            backgroundUniforms(backgroundProgram, viewProj, cam, rotation);
            fullScreen(backgroundProgram);
        }
        drawPrimitives(forwardProgram, viewProj);
        if (settings.samples > 1)
            glBlitNamedFramebuffer(msFbo, outFbo, 0, 0, settings.width, settings.height, 0, 0, settings.width,
                                   settings.height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
        if (timing) {
            glFinish();
            timing->raster += secondsSince(t0);
        }
        gl::check("forward pass");
    }

    // The visibility pass, when the view changed. Returns true if it ran.
    bool rasteriseVisibility(const Camera& cam, const Mat4& viewProj) {
        if (visValid && sameCamera(cam, visCamera)) return false;
        buildVisibility();
        bindBuffers();
        glBindFramebuffer(GL_FRAMEBUFFER, visFbo);
        glViewport(0, 0, settings.width, settings.height);
        const GLuint zeroId[4] = {0, 0, 0, 0};
        const float zero[4] = {0, 0, 0, 0}, one = 1;
        glClearNamedFramebufferuiv(visFbo, GL_COLOR, 0, zeroId);
        glClearNamedFramebufferfv(visFbo, GL_COLOR, 1, zero);
        glClearNamedFramebufferfv(visFbo, GL_COLOR, 2, zero);
        glClearNamedFramebufferfv(visFbo, GL_DEPTH, 0, &one);
        drawPrimitives(visibilityProgram, viewProj);
        gl::check("visibility pass");
        visValid = true;
        visCamera = cam;
        cpuValid = false;
        return true;
    }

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

    void vertexRadiance(const SHCoefficients& sh) {
        radianceScratch.resize(std::size_t(totalVertices) * 4);
        for (std::size_t k = 0; k < prims.size(); ++k) {
            const Prim& q = prims[k];
            if (q.shading != Shading::Prt) continue;
            if (glossy[k]) {
                glossyVertexRadiance(*glossy[k], sh, eye, &radianceScratch[std::size_t(q.vertexBase) * 4]);
                continue;
            }
            const std::size_t nv = std::size_t(q.vertexCount), n = std::size_t(q.coeffs);
            const std::size_t used = std::min<std::size_t>(n, shCount(sh.lmax));
            std::vector<float> L(3 * used);
            for (std::size_t i = 0; i < used; ++i)
                for (int c = 0; c < 3; ++c) L[c * used + i] = float(sh.rgb[i][c]);
            const float* tt = transposed[k].data();
            float* dst = &radianceScratch[std::size_t(q.vertexBase) * 4];
            const int channels = q.channels;
            tbb::parallel_for(std::size_t(0), (nv + kVertexBlock - 1) / kVertexBlock, [&](std::size_t block) {
                const std::size_t v0 = block * kVertexBlock, count = std::min(kVertexBlock, nv - v0);
                float acc[3][kVertexBlock];
                for (int c = 0; c < 3; ++c)
                    for (std::size_t v = 0; v < count; ++v) acc[c][v] = 0.0f;
                for (std::size_t i = 0; i < used; ++i) {
                    // Monochrome transfer: one row for the three channels, read once.
                    const float* row[3];
                    for (int c = 0; c < 3; ++c) row[c] = tt + ((channels == 1 ? 0 : c) * n + i) * nv + v0;
                    const float l0 = L[i], l1 = L[used + i], l2 = L[2 * used + i];
                    for (std::size_t v = 0; v < count; ++v) {
                        acc[0][v] += l0 * row[0][v];
                        acc[1][v] += l1 * row[1][v];
                        acc[2][v] += l2 * row[2][v];
                    }
                }
                for (std::size_t v = 0; v < count; ++v)
                    for (int c = 0; c < 3; ++c) dst[4 * (v0 + v) + c] = acc[c][v];
            });
        }
    }

    // t_v of this frame into the radiance buffer (PRT primitives only).
    void uploadVertexRadiance(const SHCoefficients& sh) {
        if (std::none_of(prims.begin(), prims.end(), [](const Prim& q) { return q.shading == Shading::Prt; })) return;
        vertexRadiance(sh);
        glNamedBufferSubData(radianceBuffer, 0, GLsizeiptr(radianceScratch.size() * sizeof(float)), radianceScratch.data());
    }

    void visibilityGl(const Camera& cam, const Mat3& rotation, FrameTiming* timing) {
        const double aspect = double(settings.width) / settings.height;
        const Mat4 viewProj = multiply(projectionMatrix(cam, aspect), cam.view);
        auto t0 = Clock::now();
        if (rasteriseVisibility(cam, viewProj) && timing) {
            glFinish();
            timing->raster += secondsSince(t0);
        }
        t0 = Clock::now();
        const SHCoefficients sh = frameLighting(rotation, resolveProgram);
        uploadVertexRadiance(sh);
        if (timing) timing->lighting += secondsSince(t0);

        t0 = Clock::now();
        bindBuffers();
        glBindFramebuffer(GL_FRAMEBUFFER, outFbo);
        glViewport(0, 0, settings.width, settings.height);
        backgroundUniforms(resolveProgram, viewProj, cam, rotation);
        glBindTextureUnit(shaders::kIdUnit, visId);
        glBindTextureUnit(shaders::kAttrUnit, visAttr);
        glBindTextureUnit(shaders::kAlbedoUnit, visAlbedo);
        fullScreen(resolveProgram);
        if (timing) {
            glFinish();
            timing->resolve += secondsSince(t0);
        }
        gl::check("resolve pass");
    }

    // Reads the visibility buffer back (a band of rows at a time through the
    // extraction shader) and compacts each pixel's samples into fragments:
    // samples with the same triangle came from one fragment shader
    // invocation (the forward pass shades once per pixel and triangle too).
    void extractVisibility() {
        const int w = settings.width, h = settings.height, n = settings.samples;
        const std::size_t perRow = std::size_t(w) * n * 3;  // uvec4 per row
        const int band = std::max(1, int((std::size_t(1) << 18) / (std::size_t(w) * n)));
        if (!extractBuffer) {
            glCreateBuffers(1, &extractBuffer);
            glNamedBufferStorage(extractBuffer, GLsizeiptr(perRow * band * 16), nullptr, GL_DYNAMIC_STORAGE_BIT);
        }
        std::vector<std::uint32_t> raw(perRow * band * 4);
        coverage.assign(std::size_t(w) * h, 0.0f);
        std::vector<std::vector<Fragment>> rows(h);
        std::vector<std::vector<std::uint32_t>> rowEnds(h);  // per pixel: end of its fragments in its row
        glUseProgram(extractProgram.id);
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, shaders::kExtractBinding, extractBuffer);
        glBindTextureUnit(shaders::kIdUnit, visId);
        glBindTextureUnit(shaders::kAttrUnit, visAttr);
        glBindTextureUnit(shaders::kAlbedoUnit, visAlbedo);
        for (int y0 = 0; y0 < h; y0 += band) {
            const int count = std::min(band, h - y0);
            setInt(extractProgram, shaders::kFirstRow, y0);
            setInt(extractProgram, shaders::kRows, count);
            glDispatchCompute(GLuint((w + 7) / 8), GLuint((count + 7) / 8), 1);
            glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
            glGetNamedBufferSubData(extractBuffer, 0, GLsizeiptr(perRow * count * 16), raw.data());
            gl::check("reading the visibility buffer");
            tbb::parallel_for(0, count, [&](int r) {
                const int imageRow = h - 1 - (y0 + r);  // OpenGL's first row is the bottom one
                std::vector<Fragment>& out = rows[imageRow];
                std::vector<std::uint32_t>& ends = rowEnds[imageRow];
                out.clear();
                out.reserve(std::size_t(w) * std::min(n, 2));
                ends.assign(w, 0);
                int counts[64];
                for (int x = 0; x < w; ++x) {
                    const std::size_t first = out.size();
                    for (int smp = 0; smp < n; ++smp) {
                        const std::uint32_t* q = &raw[((std::size_t(r) * w + x) * n + smp) * 12];
                        if (q[0] == 0) continue;
                        std::size_t f = first;
                        while (f < out.size() && !(out[f].mode == q[0] && out[f].v0 == q[1] && out[f].v1 == q[2] && out[f].v2 == q[3])) ++f;
                        if (f < out.size()) {
                            ++counts[f - first];
                            continue;
                        }
                        Fragment frag;
                        frag.mode = q[0], frag.v0 = q[1], frag.v1 = q[2], frag.v2 = q[3];
                        std::memcpy(&frag.a0, q + 4, 12);
                        std::memcpy(&frag.r, q + 8, 12);
                        out.push_back(frag);
                        counts[out.size() - 1 - first] = 1;
                    }
                    float covered = 0;
                    for (std::size_t f = first; f < out.size(); ++f) {
                        const float weight = float(counts[f - first]) / float(n);
                        out[f].r *= weight, out[f].g *= weight, out[f].b *= weight;
                        covered += weight;
                    }
                    coverage[std::size_t(imageRow) * w + x] = covered;
                    ends[x] = std::uint32_t(out.size());
                }
            });
        }
        std::size_t total = 0;
        for (const auto& r : rows) total += r.size();
        fragments.clear();
        fragments.reserve(total);
        pixelStart.assign(std::size_t(w) * h + 1, 0);
        for (int y = 0; y < h; ++y) {
            const std::uint32_t base = std::uint32_t(fragments.size());
            for (int x = 0; x < w; ++x) pixelStart[std::size_t(y) * w + x + 1] = base + rowEnds[y][x];
            fragments.insert(fragments.end(), rows[y].begin(), rows[y].end());
        }
    }

    // The visibility pipeline with the resolve on the CPU: writes `img`.
    void visibilityCpu(const Camera& cam, const Mat3& rotation, FrameTiming* timing, Image& img) {
        const int w = settings.width, h = settings.height;
        const double aspect = double(w) / h;
        const Mat4 viewProj = multiply(projectionMatrix(cam, aspect), cam.view);
        auto t0 = Clock::now();
        const bool rasterised = rasteriseVisibility(cam, viewProj);
        if (rasterised || !cpuValid) {
            extractVisibility();
            cpuValid = true;
            backgroundSampler.invalidateView();  // for the new view
            if (timing) timing->raster += secondsSince(t0);
        }

        t0 = Clock::now();
        const SHCoefficients sh = rotated(lighting, rotation);
        vertexRadiance(sh);
        const IrradianceMatrices m = irradianceMatrices(sh);
        float M[3][4][4];
        for (int c = 0; c < 3; ++c)
            for (int i = 0; i < 4; ++i)
                for (int j = 0; j < 4; ++j) M[c][i][j] = float(m.rgb[c][i][j]);
        if (timing) timing->lighting += secondsSince(t0);

        t0 = Clock::now();
        const bool latlong = background.kind == Background::Kind::LatLong;
        if (latlong && !backgroundSampler.viewReady()) backgroundSampler.prepareView(viewProj, w, h, coverage);
        const detail::BackgroundSampler::Lookup lookup =
            latlong ? backgroundSampler.lookup(rotation, backgroundLod(cam)) : detail::BackgroundSampler::Lookup{};
        const float flat[4] = {float(background.colour[0]), float(background.colour[1]), float(background.colour[2]),
                               background.kind == Background::Kind::Transparent ? 0.0f : 1.0f};
        const float invPi = float(1 / kPi);
        img.width = w, img.height = h;
        img.rgba.resize(std::size_t(w) * h * 4);
        const float* t = radianceScratch.data();
        tbb::parallel_for(tbb::blocked_range<int>(0, h, 8), [&](const tbb::blocked_range<int>& range) {
            std::vector<float> bgRow(latlong ? std::size_t(w) * 4 : 0);  // this row's background, where needed
            for (int y = range.begin(); y < range.end(); ++y) {
                if (latlong) backgroundSampler.sampleRow(lookup, y, bgRow.data());
                for (int x = 0; x < w; ++x) {
                    const std::size_t p = std::size_t(y) * w + x;
                    const float rest = 1.0f - coverage[p];
                    const float* bg = latlong && rest > 0 ? &bgRow[std::size_t(x) * 4] : flat;
                    // Four channels at once, alpha last: the radiance's fourth
                    // float and the albedo's are 0, so alpha is rest · bg alpha
                    // + coverage.
                    detail::Float4 out = rest * detail::load4(bg);
                    for (std::uint32_t k = pixelStart[p]; k < pixelStart[p + 1]; ++k) {
                        const Fragment& f = fragments[k];
                        detail::Float4 c;
                        if (f.mode == 1) {
                            c = f.a0 * detail::load4(t + 4 * std::size_t(f.v0)) + f.a1 * detail::load4(t + 4 * std::size_t(f.v1)) +
                                f.a2 * detail::load4(t + 4 * std::size_t(f.v2));
                        } else {  // E = nᵀ M n, n = (x, y, z, 1)
                            const float nv[4] = {f.a0, f.a1, f.a2, 1.0f};
                            c = detail::Float4{0, 0, 0, 0};
                            for (int ch = 0; ch < 3; ++ch) {
                                float e = 0;
                                for (int i = 0; i < 4; ++i)
                                    e += nv[i] * (M[ch][i][0] * nv[0] + M[ch][i][1] * nv[1] + M[ch][i][2] * nv[2] + M[ch][i][3] * nv[3]);
                                c[ch] = e * invPi;
                            }
                        }
                        out += detail::Float4{f.r, f.g, f.b, 0} * c;
                    }
                    out[3] += coverage[p];
                    std::memcpy(&img.rgba[p * 4], &out, sizeof out);
                }
            }
        });
        if (timing) timing->resolve += secondsSince(t0);
    }

    // One frame into `img` (read back from OpenGL unless the CPU made it).
    void frame(const Camera& cam, const Mat3& rotation, Pipeline pipeline, FrameTiming* timing, Image* img) {
        eye = cameraEye(cam);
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

    Image readBack(FrameTiming* timing) {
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
};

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
