// Renderer (render_impl.h): the directional lights and their shadow maps
// in the forward pipeline (render_lights.h).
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
enum : int { kShadowUnit = 5, kLightBinding = 6 };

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

void ShadowMaps::release() {
    glDeleteTextures(1, &depth);
    glDeleteFramebuffers(1, &fbo);
    glDeleteBuffers(1, &lightBuffer);
    glDeleteProgram(program.id);
    depth = fbo = lightBuffer = 0;
    program = {};
    layers = 0;
}

}  // namespace detail

using namespace detail;

void Renderer::Impl::shadowLights(const SHCoefficients& sh, const gl::Program& shaded) {
    const int n = int(sh.lights.size());
    setInt(shaded, kLightCount, n);
    if (n == 0) return;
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
        glTextureParameteri(s.depth, GL_TEXTURE_MIN_FILTER, GL_NEAREST);  // hard shadows: one comparison
        glTextureParameteri(s.depth, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
        glTextureParameteri(s.depth, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_BORDER);
        glTextureParameteri(s.depth, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_BORDER);
        const float far[4] = {1, 1, 1, 1};  // outside the map: nothing in the way
        glTextureParameterfv(s.depth, GL_TEXTURE_BORDER_COLOR, far);
        glTextureParameteri(s.depth, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
        glTextureParameteri(s.depth, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
        s.layers = n;
    }
    // One depth layer per light, from this frame's (turned) light directions.
    std::vector<float> packed;
    s.matrices.clear();
    glViewport(0, 0, kShadowMapSize, kShadowMapSize);
    for (int k = 0; k < n; ++k) {
        const DirectionalLight& l = sh.lights[k];
        const Mat4 m = s.lightMatrix(normalized(l.direction));
        s.matrices.push_back(m);
        glNamedFramebufferTextureLayer(s.fbo, GL_DEPTH_ATTACHMENT, s.depth, 0, k);
        complete(s.fbo, "shadow map");
        glBindFramebuffer(GL_FRAMEBUFFER, s.fbo);
        const float one = 1;
        glClearNamedFramebufferfv(s.fbo, GL_DEPTH, 0, &one);
        drawPrimitives(s.program, m);
        for (int c = 0; c < 4; ++c)  // std430 mat4: column-major
            for (int r = 0; r < 4; ++r) packed.push_back(float(m[r][c]));
        for (int i = 0; i < 3; ++i) packed.push_back(float(l.direction[i]));
        packed.push_back(0);
        for (int i = 0; i < 3; ++i) packed.push_back(float(l.irradiance[i]));
        packed.push_back(0);
    }
    glNamedBufferSubData(s.lightBuffer, 0, GLsizeiptr(packed.size() * sizeof(float)), packed.data());
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kLightBinding, s.lightBuffer);
    glBindTextureUnit(kShadowUnit, s.depth);
    const double texel = 2 * s.radius / kShadowMapSize;  // world units per map texel
    setFloat(shaded, kShadowOffset, float(1.5 * texel));
    setFloat(shaded, kShadowBias, float(1.5 / kShadowMapSize));  // depth spans 2r: one texel of depth is 1/size
    gl::check("shadow maps");
}

}  // namespace shbake
