// Renderer (render_impl.h): the directional lights and their shadow maps
// in every pipeline (render_lights.h).
#include "render/render_lights.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "render/render_impl.h"
#include "render/render_shaders.h"
#include "shbake/core/error.h"

namespace shbake {
namespace detail {

// Uniform locations and bindings of the light term (after render_shaders.h's).
enum : int { kLightCount = 22, kShadowOffset = 23, kShadowBias = 24 };
enum : int { kShadowUnit = 5, kLightBinding = 6, kNormalBinding = 7 };

const char* const kLightsShader = R"(
layout(location = 22) uniform int uLightCount;
layout(location = 23) uniform float uShadowOffset;  // world units along the normal
layout(location = 24) uniform float uShadowBias;    // depth units
layout(binding = 5) uniform sampler2DArrayShadow uShadow;
struct Light { mat4 toLight; vec4 direction; vec4 irradiance; };
layout(std430, binding = 6) readonly buffer LightBuffer { Light L[]; };
vec3 lightIrradiance(vec3 n, vec3 p) {
    vec3 e = vec3(0.0);
    for (int k = 0; k < uLightCount; ++k) {
        float c = dot(n, L[k].direction.xyz);
        if (c <= 0.0) continue;
        vec4 q = L[k].toLight * vec4(p + n * uShadowOffset, 1.0);
        vec3 s = q.xyz * 0.5 + 0.5;
        e += L[k].irradiance.rgb * (c * texture(uShadow, vec4(s.xy, float(k), s.z - uShadowBias)));
    }
    return e;
}
)";

const char* const kResolveLightsShader = R"(
layout(std430, binding = 2) readonly buffer PositionBuffer { float P[]; };
layout(std430, binding = 7) readonly buffer NormalBuffer { float N[]; };
vec3 vertexAt(uint v) { return vec3(P[3u * v], P[3u * v + 1u], P[3u * v + 2u]); }
vec3 normalAt(uint v) { return vec3(N[3u * v], N[3u * v + 1u], N[3u * v + 2u]); }
vec3 fragmentLights(uvec4 id, vec4 attr, vec2 fragXY) {
    if (uLightCount == 0) return vec3(0.0);
    vec3 n = id.x == 1u ? safeNormalize(attr.x * normalAt(id.y) + attr.y * normalAt(id.z) + attr.z * normalAt(id.w)) : attr.xyz;
    // The pixel centre's ray o + t dir meets the triangle's plane at p.
    vec2 ndc = fragXY / uViewport * 2.0 - 1.0;
    vec4 a = uInvViewProj * vec4(ndc, -1.0, 1.0), b = uInvViewProj * vec4(ndc, 0.0, 1.0);
    vec3 o = a.xyz / a.w, dir = b.xyz / b.w - o;
    vec3 v0 = vertexAt(id.y), g = cross(vertexAt(id.z) - v0, vertexAt(id.w) - v0);
    float den = dot(dir, g);
    vec3 p = den != 0.0 ? o + dir * (dot(v0 - o, g) / den) : v0;
    return lightIrradiance(n, p);
}
)";

void ShadowMaps::setBounds(const Float3& lo, const Float3& hi) {
    double r2 = 0;
    for (int i = 0; i < 3; ++i) {
        centre[i] = 0.5 * (double(lo[i]) + hi[i]);
        r2 += 0.25 * (double(hi[i]) - lo[i]) * (double(hi[i]) - lo[i]);
    }
    // A little beyond the box, so that no point lies on the map's border or its near plane.
    radius = std::max(1.01 * std::sqrt(r2), 1e-6);
}

Mat4 ShadowMaps::lightMatrix(const Vec3& d) const {
    const Vec3 a = std::abs(d[1]) < 0.9 ? Vec3{0, 1, 0} : Vec3{1, 0, 0};
    const Vec3 u = normalized(cross(a, d)), v = cross(d, u);
    const double k = 1 / radius;
    Mat4 m{};
    for (int i = 0; i < 3; ++i) m[0][i] = k * u[i], m[1][i] = k * v[i], m[2][i] = -k * d[i];
    m[0][3] = -k * dot(u, centre), m[1][3] = -k * dot(v, centre), m[2][3] = k * dot(d, centre);
    m[3][3] = 1;
    return m;
}

void ShadowMaps::cpuIrradiance(const float n[3], const float p[3], float e[3]) const {
    e[0] = e[1] = e[2] = 0;
    const float off = float(offset());
    for (std::size_t k = 0; k < directions.size(); ++k) {
        const Vec3& d = directions[k];
        const float c = n[0] * float(d[0]) + n[1] * float(d[1]) + n[2] * float(d[2]);
        if (c <= 0) continue;
        const float q[3] = {p[0] + n[0] * off, p[1] + n[1] * off, p[2] + n[2] * off};
        float s[3];
        for (int r = 0; r < 3; ++r) {
            const Mat4& m = matrices[k];
            s[r] = (float(m[r][0]) * q[0] + float(m[r][1]) * q[1] + float(m[r][2]) * q[2] + float(m[r][3])) * 0.5f + 0.5f;
        }
        // OpenGL's linear filter: the four texels around (u, v), each compared, weighted
        // bilinearly; outside the map the border's depth 1.
        const float u = s[0] * kShadowMapSize - 0.5f, v = s[1] * kShadowMapSize - 0.5f;
        const float u0 = std::floor(u), v0 = std::floor(v), fu = u - u0, fv = v - v0;
        const float ref = s[2] - bias();
        float lit = 0;
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i) {
                const float tu = u0 + i, tv = v0 + j;
                float stored = 1;
                if (tu >= 0 && tu < kShadowMapSize && tv >= 0 && tv < kShadowMapSize)
                    stored = cpuDepth[(k * kShadowMapSize + std::size_t(tv)) * kShadowMapSize + std::size_t(tu)];
                if (ref <= stored) lit += (i ? fu : 1 - fu) * (j ? fv : 1 - fv);
            }
        if (lit == 0) continue;
        for (int i = 0; i < 3; ++i) e[i] += float(irradiance[k][i]) * (c * lit);
    }
}

void ShadowMaps::release() {
    glDeleteTextures(1, &depth);
    glDeleteFramebuffers(1, &fbo);
    glDeleteBuffers(1, &lightBuffer);
    glDeleteProgram(program.id);
    depth = fbo = lightBuffer = 0;
    program = {};
    layers = 0;
    directions.clear();
    cpuValid = false;
}

}  // namespace detail

using namespace detail;

bool Renderer::Impl::renderShadowMaps(const SHCoefficients& sh) {
    const int n = int(sh.lights.size());
    if (n > kMaxRenderedLights)
        throw Error(kGl, std::to_string(n) + " directional lights; at most " + std::to_string(kMaxRenderedLights) + " are rendered");
    ShadowMaps& s = shadows;
    if (!s.program.id) {
        const std::string head = "#version 430 core\n";
        s.program = gl::program("shadow map", {{GL_VERTEX_SHADER, head + shaders::kCommon + shaders::kVertex},
                                               {GL_FRAGMENT_SHADER, head + "void main() {}\n"}});
        glCreateFramebuffers(1, &s.fbo);
        glNamedFramebufferDrawBuffer(s.fbo, GL_NONE);
        glNamedFramebufferReadBuffer(s.fbo, GL_NONE);
        glCreateBuffers(1, &s.lightBuffer);
        glNamedBufferStorage(s.lightBuffer, kMaxRenderedLights * 24 * sizeof(float), nullptr, GL_DYNAMIC_STORAGE_BIT);
    }
    if (s.layers < n) {
        glDeleteTextures(1, &s.depth);
        glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &s.depth);
        glTextureStorage3D(s.depth, 1, GL_DEPTH_COMPONENT32F, kShadowMapSize, kShadowMapSize, n);
        glTextureParameteri(s.depth, GL_TEXTURE_MIN_FILTER, GL_LINEAR);  // 2×2 comparisons, weighted bilinearly
        glTextureParameteri(s.depth, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
        glTextureParameteri(s.depth, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_BORDER);
        glTextureParameteri(s.depth, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_BORDER);
        const float far[4] = {1, 1, 1, 1};  // outside the map: nothing in the way
        glTextureParameterfv(s.depth, GL_TEXTURE_BORDER_COLOR, far);
        glTextureParameteri(s.depth, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
        glTextureParameteri(s.depth, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
        s.layers = n;
        s.directions.clear();  // every layer is new
    }
    // A depth layer per light whose (turned) direction is not the one its layer holds.
    bool changed = int(s.directions.size()) != n;
    s.directions.resize(n), s.matrices.resize(n), s.irradiance.resize(n);
    std::vector<float> packed;
    for (int k = 0; k < n; ++k) {
        const DirectionalLight& l = sh.lights[k];
        const Vec3 d = normalized(l.direction);
        if (changed || d != s.directions[k]) {
            changed = true;
            s.directions[k] = d;
            s.matrices[k] = s.lightMatrix(d);
            glViewport(0, 0, kShadowMapSize, kShadowMapSize);
            glNamedFramebufferTextureLayer(s.fbo, GL_DEPTH_ATTACHMENT, s.depth, 0, k);
            complete(s.fbo, "shadow map");
            glBindFramebuffer(GL_FRAMEBUFFER, s.fbo);
            const float one = 1;
            glClearNamedFramebufferfv(s.fbo, GL_DEPTH, 0, &one);
            drawPrimitives(s.program, s.matrices[k]);
        }
        changed |= l.irradiance != s.irradiance[k];
        s.irradiance[k] = l.irradiance;
        for (int c = 0; c < 4; ++c)  // std430 mat4: column-major
            for (int r = 0; r < 4; ++r) packed.push_back(float(s.matrices[k][r][c]));
        for (int i = 0; i < 3; ++i) packed.push_back(float(d[i]));
        packed.push_back(0);
        for (int i = 0; i < 3; ++i) packed.push_back(float(l.irradiance[i]));
        packed.push_back(0);
    }
    if (changed && n > 0) glNamedBufferSubData(s.lightBuffer, 0, GLsizeiptr(packed.size() * sizeof(float)), packed.data());
    gl::check("shadow maps");
    if (changed) s.cpuValid = false;
    return changed;
}

void Renderer::Impl::shadowLights(const SHCoefficients& sh, const gl::Program& shaded) {
    setInt(shaded, kLightCount, int(sh.lights.size()));
    if (sh.lights.empty()) return;
    renderShadowMaps(sh);
    const ShadowMaps& s = shadows;
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kLightBinding, s.lightBuffer);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kNormalBinding, normals);  // the GL resolve's
    glBindTextureUnit(kShadowUnit, s.depth);
    setFloat(shaded, kShadowOffset, float(s.offset()));
    setFloat(shaded, kShadowBias, ShadowMaps::bias());
    gl::check("shadow maps");
}

void Renderer::Impl::cpuShadowLights(const SHCoefficients& sh) {
    ShadowMaps& s = shadows;
    if (sh.lights.empty()) {
        s.directions.clear();  // cpuIrradiance adds nothing
        s.cpuValid = false;
        return;
    }
    if (s.cpuPositions.empty()) {  // the scene's vertices, once
        s.cpuPositions.resize(std::size_t(totalVertices) * 3), s.cpuNormals.resize(std::size_t(totalVertices) * 3);
        glGetNamedBufferSubData(positions, 0, GLsizeiptr(s.cpuPositions.size() * sizeof(float)), s.cpuPositions.data());
        glGetNamedBufferSubData(normals, 0, GLsizeiptr(s.cpuNormals.size() * sizeof(float)), s.cpuNormals.data());
    }
    renderShadowMaps(sh);
    if (s.cpuValid) return;
    s.cpuDepth.resize(std::size_t(s.layers) * kShadowMapSize * kShadowMapSize);
    glGetTextureImage(s.depth, 0, GL_DEPTH_COMPONENT, GL_FLOAT, GLsizei(s.cpuDepth.size() * sizeof(float)), s.cpuDepth.data());
    gl::check("reading the shadow maps");
    s.cpuValid = true;
}

detail::Float4 Renderer::Impl::fragmentLights(const Fragment& f, int x, int y, const Mat4& invViewProj) const {
    const ShadowMaps& s = shadows;
    float n[3] = {f.a0, f.a1, f.a2};
    if (f.mode == 1) {  // barycentrics: the interpolated vertex normal, normalised as safeNormalize does
        const float* a = &s.cpuNormals[3 * std::size_t(f.v0)];
        const float* b = &s.cpuNormals[3 * std::size_t(f.v1)];
        const float* c = &s.cpuNormals[3 * std::size_t(f.v2)];
        for (int i = 0; i < 3; ++i) n[i] = f.a0 * a[i] + f.a1 * b[i] + f.a2 * c[i];
        const float l2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
        const float k = l2 > 1e-30f ? 1 / std::sqrt(l2) : 0.0f;
        for (float& v : n) v *= k;
    }
    // The ray through the pixel centre (image row y, top first) meets the triangle's plane at p.
    const double ndcX = (x + 0.5) / settings.width * 2 - 1, ndcY = (settings.height - y - 0.5) / settings.height * 2 - 1;
    auto unproject = [&](double z) {
        Vec3 r;
        const double w = invViewProj[3][0] * ndcX + invViewProj[3][1] * ndcY + invViewProj[3][2] * z + invViewProj[3][3];
        for (int i = 0; i < 3; ++i)
            r[i] = (invViewProj[i][0] * ndcX + invViewProj[i][1] * ndcY + invViewProj[i][2] * z + invViewProj[i][3]) / w;
        return r;
    };
    const Vec3 o = unproject(-1), dir = sub(unproject(0), o);
    auto vertex = [&](std::uint32_t v) { return Vec3{s.cpuPositions[3 * v], s.cpuPositions[3 * v + 1], s.cpuPositions[3 * v + 2]}; };
    const Vec3 v0 = vertex(f.v0), g = cross(sub(vertex(f.v1), v0), sub(vertex(f.v2), v0));
    const double den = dot(dir, g);
    const Vec3 p = den != 0 ? add(o, scale(dir, dot(sub(v0, o), g) / den)) : v0;
    const float pf[3] = {float(p[0]), float(p[1]), float(p[2])};
    float e[3];
    s.cpuIrradiance(n, pf, e);
    const float invPi = float(1 / kPi);
    return detail::Float4{e[0] * invPi, e[1] * invPi, e[2] * invPi, 0};
}

}  // namespace shbake
