// Private to the library: the directional lights of the lighting (sun.h,
// coefficients.h's DirectionalLight) in the forward pipeline, with hard
// shadows from a shadow map per light (render_impl.h).
//
// The exit radiance of a diffuse point x with albedo ρ and unit normal n
// gains, per light k (direction d_k toward it, irradiance E_k at normal
// incidence), ρ/π · E_k max(n·d_k, 0) V_k(x): the light's clamped cosine,
// as irradiance --method sh adds it, with V_k the visibility toward the
// light (1 lit, 0 shadowed). The SH part (transfer or matrices) holds the
// residual and keeps its own soft shadows.
//
// V_k comes from a depth map rendered along −d_k with an orthographic
// projection fitted to the scene's bounding sphere (centre c, radius r):
// light space x = u·(p − c)/r, y = v·(p − c)/r, z = −d·(p − c)/r for an
// orthonormal (u, v, d), so depth 0 is nearest the light. A map is
// rendered again only when its light's (turned) direction changes, so the
// shadows follow the light as it turns (--light-rotate, turntables of the
// light) and a turntable of the camera renders them once. A point is
// looked up after moving it 2.5 map texels along its normal (normal-offset,
// against acne on surfaces lit at grazing angles: 1.5 texels, and one more
// for the filter's reach), then compared with the map with a bias of 1.5
// texels of depth: the four nearest texels' comparisons, weighted
// bilinearly (OpenGL's linear filter of a depth-compare texture, 2×2
// percentage-closer filtering): hard shadows whose edges ramp over about a
// map texel (2r / kShadowMapSize in world units). 1024² rather than 2048²:
// a light turntable renders a map per frame, and at 256² a frame of Suzanne
// on llvmpipe took 80.7 ms with 2048² maps, 52.0 ms with 1024² (27.1 ms
// without lights; medians of three, side by side).
//
// The visibility pipelines add the same term per fragment of the
// visibility buffer. Its point p is where the ray through the pixel centre
// meets the plane of the fragment's triangle (the point the forward pass
// shades, up to round-off), its normal the matrix fragment's stored one or,
// for PRT, the vertex normals interpolated with the stored barycentrics and
// normalised (what the forward pass's interpolation gives). The GL resolve
// looks V up in the same maps (kResolveLightsShader); the CPU resolve reads
// the maps back once per change of direction and makes the same filtered
// comparison in C++ (ShadowMaps::cpuIrradiance), so that both visibility
// pipelines give the forward pass's shadows, texel for texel, rather than a
// ray tracer's (which would differ along every shadow edge by up to a map
// texel and need a BVH the renderer does not otherwise build).
#pragma once
#include <vector>

#include "render/render_gl.h"
#include "shbake/lighting/coefficients.h"
#include "shbake/core/math.h"

namespace shbake::detail {

inline constexpr int kShadowMapSize = 1024;  // texels per side: 4 MiB of depth per light
inline constexpr int kMaxRenderedLights = 16;  // kMaxSources (sun.h)

struct ShadowMaps {
    Vec3 centre{0, 0, 0};
    double radius = 1;       // the scene's bounding sphere
    int layers = 0;          // allocated depth layers
    GLuint depth = 0, fbo = 0, lightBuffer = 0;
    gl::Program program;     // depth only
    std::vector<Mat4> matrices;  // world → light clip space, per light of the last frame
    std::vector<Vec3> directions;  // the lights the maps were rendered for (unit)
    std::vector<RGB> irradiance;   // their irradiance at normal incidence
    // The CPU resolve's copies: the maps (layer-major, OpenGL's bottom row
    // first), valid for `directions` when cpuValid; the scene's vertex
    // positions and normals (three floats each), read back once.
    std::vector<float> cpuDepth, cpuPositions, cpuNormals;
    bool cpuValid = false;

    void setBounds(const Float3& boundsMin, const Float3& boundsMax);
    // World → light clip space for a light toward unit `d`.
    Mat4 lightMatrix(const Vec3& d) const;
    // The normal offset (world units) and the depth bias of the lookup.
    double offset() const { return 2.5 * 2 * radius / kShadowMapSize; }
    static constexpr float bias() { return float(1.5 / kShadowMapSize); }  // depth spans 2r: one texel of depth is 1/size
    // Σ_k E_k max(n·d_k, 0) V_k(p) from the CPU copies, in float as the shaders compute it.
    void cpuIrradiance(const float n[3], const float p[3], float e[3]) const;
    void release();
};

// The forward fragment shader's light term (GLSL), vec3 lightIrradiance(vec3
// n, vec3 p): Σ_k E_k max(n·d_k, 0) V_k(p) at the unit normal n of the
// world point p.
extern const char* const kLightsShader;
// The GL resolve's (after kLightsShader, the background's uInvViewProj and
// the visibility inputs): vec3 fragmentLights(uvec4 id, vec4 attr, vec2
// fragXY), lightIrradiance at the visibility buffer's sample.
extern const char* const kResolveLightsShader;

}  // namespace shbake::detail
