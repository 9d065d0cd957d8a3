// Private to the library: the GLSL 4.30 shaders of render.cpp. Uniforms have
// explicit locations (shared by the C++ side through the constants below),
// storage buffers explicit bindings.
#pragma once

namespace shbake::shaders {

// Uniform locations.
enum : int {
    kViewProj = 0,       // mat4, world → clip
    kMode = 1,           // int, 1 = PRT, 2 = irradiance matrix
    kTransferBase = 2,   // int, first float of the primitive's transfer
    kVertexBase = 3,     // int, first vertex of the primitive (global numbering)
    kCoeffs = 4,         // int, shCount(lmax) of the primitive's transfer
    kChannels = 5,       // int, 1 or 3
    kLightStride = 6,    // int, floats per channel in the lighting buffer
    kBaseColor = 7,      // vec4, linear base colour factor
    kHasTexture = 8,     // int
    kM = 10,             // mat4[3], irradiance matrices R, G, B (10, 11, 12)
    kTriangleBase = 13,  // int, first triangle of the primitive (global numbering)
    kViewport = 14,      // vec2, width and height in pixels
    kInvViewProj = 15,   // mat4, clip → world
    kInvLightRot = 16,   // mat3, R⁻¹ of the lighting rotation
    kBgKind = 17,        // int, 0 transparent, 1 colour, 2 lat-long image
    kBgColour = 18,      // vec4
    kBgLod = 19,         // float, mip level of the lat-long lookup
};

// Storage buffer bindings.
enum : int { kTransferBinding = 0, kLightBinding = 1, kPositionBinding = 2, kIndexBinding = 3, kRadianceBinding = 4 };
// Texture units.
enum : int { kBaseColorUnit = 0, kProbeUnit = 1, kIdUnit = 2, kAttrUnit = 3, kAlbedoUnit = 4 };

constexpr const char* kCommon = R"(
const float PI = 3.14159265358979324;
layout(location = 0) uniform mat4 uViewProj;
layout(location = 1) uniform int uMode;
layout(location = 7) uniform vec4 uBaseColor;
layout(location = 8) uniform int uHasTexture;
layout(location = 10) uniform mat4 uM[3];
layout(location = 14) uniform vec2 uViewport;
layout(binding = 0) uniform sampler2D uTexture;

// E = n^T M n per channel, n = (x, y, z, 1) (Ramamoorthi & Hanrahan 2001, eq. 12).
vec3 irradiance(vec3 n3) {
    vec4 n = vec4(n3, 1.0);
    return vec3(dot(n, uM[0] * n), dot(n, uM[1] * n), dot(n, uM[2] * n));
}
// A zero interpolated normal (opposite vertex normals) stays zero: E is then M[3][3].
vec3 safeNormalize(vec3 v) {
    float l2 = dot(v, v);
    return l2 > 1e-30 ? v * inversesqrt(l2) : vec3(0.0);
}
)";

// Vertex stage of the forward and visibility passes; FORWARD adds the PRT sum.
constexpr const char* kVertex = R"(
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec2 aUv;
layout(location = 2) uniform int uTransferBase;
layout(location = 3) uniform int uVertexBase;
layout(location = 4) uniform int uCoeffs;
layout(location = 5) uniform int uChannels;
layout(location = 6) uniform int uLightStride;
layout(std430, binding = 0) readonly buffer TransferBuffer { float T[]; };
layout(std430, binding = 1) readonly buffer LightBuffer { float L[]; };
out vec3 vNormal;
out vec2 vUv;
out vec3 vTransferred;
void main() {
    gl_Position = uViewProj * vec4(aPos, 1.0);
    vNormal = aNormal;
    vUv = aUv;
    vec3 t = vec3(0.0);
#ifdef FORWARD
    // t_c = sum_i L_ci T_ci (Sloan et al. 2002, eq. 7 without the albedo):
    // T[(v * channels + c) * coeffs + i], L[c * stride + i].
    if (uMode == 1) {
        int base = uTransferBase + (gl_VertexID - uVertexBase) * uCoeffs * uChannels;
        if (uChannels == 1) {
            for (int i = 0; i < uCoeffs; ++i)
                t += T[base + i] * vec3(L[i], L[uLightStride + i], L[2 * uLightStride + i]);
        } else {
            for (int c = 0; c < 3; ++c) {
                float s = 0.0;
                for (int i = 0; i < uCoeffs; ++i) s += T[base + c * uCoeffs + i] * L[c * uLightStride + i];
                t[c] = s;
            }
        }
    }
#endif
    vTransferred = t;
}
)";

constexpr const char* kAlbedo = R"(
in vec3 vNormal;
in vec2 vUv;
in vec3 vTransferred;
vec3 albedo() {
    vec3 a = uBaseColor.rgb;
    if (uHasTexture != 0) a *= texture(uTexture, vUv).rgb;
    return a;
}
)";

constexpr const char* kForwardFragment = R"(
layout(location = 0) out vec4 oColour;
void main() {
    vec3 a = albedo();
    if (uMode == 1)
        oColour = vec4(a * vTransferred, 1.0);
    else
        oColour = vec4(a * irradiance(safeNormalize(vNormal)) / PI, 1.0);
}
)";

// The visibility buffer: per sample the triangle (+1; 0 = background), its
// perspective-correct barycentrics at the pixel centre (PRT) or the unit
// normal there (matrix), and the albedo.
//
// Barycentrics by 2D homogeneous rasterisation (Olano & Greer 1997): with
// h_k = (x, y, w) of vertex k in clip space and p = (ndc x, ndc y, 1), the
// edge functions e_k = (h_i × h_j) · p are proportional to the perspective-
// correct barycentrics, also for vertices behind the eye (w < 0).
constexpr const char* kVisibilityFragment = R"(
layout(location = 13) uniform int uTriangleBase;
layout(std430, binding = 2) readonly buffer PositionBuffer { float P[]; };
layout(std430, binding = 3) readonly buffer IndexBuffer { uint I[]; };
layout(location = 0) out uint oId;
layout(location = 1) out vec4 oAttr;
layout(location = 2) out vec4 oAlbedo;
vec3 clipXYW(uint v) {
    vec4 c = uViewProj * vec4(P[3u * v], P[3u * v + 1u], P[3u * v + 2u], 1.0);
    return c.xyw;
}
void main() {
    uint tri = uint(gl_PrimitiveID + uTriangleBase);
    oId = tri + 1u;
    oAlbedo = vec4(albedo(), 1.0);
    if (uMode == 1) {
        vec3 h0 = clipXYW(I[3u * tri]), h1 = clipXYW(I[3u * tri + 1u]), h2 = clipXYW(I[3u * tri + 2u]);
        vec3 p = vec3(gl_FragCoord.xy / uViewport * 2.0 - 1.0, 1.0);
        vec3 e = vec3(dot(cross(h1, h2), p), dot(cross(h2, h0), p), dot(cross(h0, h1), p));
        oAttr = vec4(e / (e.x + e.y + e.z), 1.0);
    } else {
        oAttr = vec4(safeNormalize(vNormal), 2.0);
    }
}
)";

// A full-screen triangle.
constexpr const char* kFullScreenVertex = R"(
void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    gl_Position = vec4(p, 0.0, 1.0);
}
)";

// The background seen through a pixel centre: the world direction of the
// pixel's ray, turned back by R⁻¹ (the lighting turned by R is L(R⁻¹ω)),
// looked up in the lat-long image with SPEC §2's mapping
// d = (−sinθ cosφ, cosθ, −sinθ sinφ), u = φ/2π, v = θ/π.
constexpr const char* kBackground = R"(
layout(location = 15) uniform mat4 uInvViewProj;
layout(location = 16) uniform mat3 uInvLightRot;
layout(location = 17) uniform int uBgKind;
layout(location = 18) uniform vec4 uBgColour;
layout(location = 19) uniform float uBgLod;
layout(binding = 1) uniform sampler2D uProbe;
vec4 background(vec2 fragXY) {
    if (uBgKind == 0) return vec4(0.0);
    if (uBgKind == 1) return vec4(uBgColour.rgb, 1.0);
    vec2 ndc = fragXY / uViewport * 2.0 - 1.0;
    vec4 a = uInvViewProj * vec4(ndc, -1.0, 1.0);
    vec4 b = uInvViewProj * vec4(ndc, 0.0, 1.0);
    vec3 d = uInvLightRot * normalize(b.xyz / b.w - a.xyz / a.w);
    float theta = acos(clamp(d.y, -1.0, 1.0));
    float u = atan(-d.z, -d.x) / (2.0 * PI);
    if (u < 0.0) u += 1.0;
    return vec4(textureLod(uProbe, vec2(u, theta / PI), uBgLod).rgb, 1.0);
}
)";

constexpr const char* kBackgroundFragment = R"(
layout(location = 0) out vec4 oColour;
void main() { oColour = background(gl_FragCoord.xy); }
)";

// The resolve of the visibility pipeline: every sample shaded from the
// visibility buffer and the per-vertex radiance t_v of this frame, averaged
// (what the forward pass's multisample resolve does).
constexpr const char* kResolveFragment = R"(
layout(std430, binding = 3) readonly buffer IndexBuffer { uint I[]; };
layout(std430, binding = 4) readonly buffer RadianceBuffer { float R[]; };
#if SAMPLES > 1
layout(binding = 2) uniform usampler2DMS uId;
layout(binding = 3) uniform sampler2DMS uAttr;
layout(binding = 4) uniform sampler2DMS uAlbedo;
#define FETCH(t, p, s) texelFetch(t, p, s)
#else
layout(binding = 2) uniform usampler2D uId;
layout(binding = 3) uniform sampler2D uAttr;
layout(binding = 4) uniform sampler2D uAlbedo;
#define FETCH(t, p, s) texelFetch(t, p, 0)
#endif
layout(location = 0) out vec4 oColour;
vec3 radiance(uint v) { return vec3(R[3u * v], R[3u * v + 1u], R[3u * v + 2u]); }
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 bg = background(gl_FragCoord.xy);
    vec4 sum = vec4(0.0);
    for (int s = 0; s < SAMPLES; ++s) {
        uint id = FETCH(uId, p, s).r;
        if (id == 0u) {
            sum += bg;
            continue;
        }
        vec4 attr = FETCH(uAttr, p, s);
        vec3 a = FETCH(uAlbedo, p, s).rgb;
        vec3 c;
        if (attr.w < 1.5) {
            uint t = 3u * (id - 1u);
            c = a * (attr.x * radiance(I[t]) + attr.y * radiance(I[t + 1u]) + attr.z * radiance(I[t + 2u]));
        } else {
            c = a * irradiance(attr.xyz) / PI;
        }
        sum += vec4(c, 1.0);
    }
    oColour = sum / float(SAMPLES);
}
)";

}  // namespace shbake::shaders
