// Rendering SH lighting through OpenGL: EGL on Mesa's software rasteriser
// (llvmpipe, surfaceless platform: no display, no GPU), an OpenGL 4.3+ core
// context and an offscreen framebuffer read back as scene-linear floats.
//
// Two shaders (SPEC §1, §2):
//  - PRT (Sloan, Kautz & Snyder 2002): B = ρ Σ_i L_i T_i. Per frame the CPU
//    forms every vertex's t_c = Σ_i L_ci T_ci (any lmax, mono or RGB
//    transfer; threaded and vectorised, where llvmpipe would run the loop in
//    its one vertex-shading thread) and the vertex shader reads it from a
//    storage buffer; the rasteriser interpolates it (the sum is linear in T,
//    so this equals interpolating T and summing per pixel) and the fragment
//    shader multiplies by ρ.
//  - Irradiance matrices (Ramamoorthi & Hanrahan 2001, eq. 12): per pixel
//    E_c = nᵀ M_c n with n = (normalize(interpolated normal), 1), shaded
//    E·ρ/π (a Lambertian surface's exit radiance).
// ρ is the material's diffuse colour, the bake's albedo (scene.h's
// diffuseFactor(): base colour factor × (1 − metallic)) × base colour
// texture (linear). A metal, and glTF's default material, render black: their
// specular part is glossy transfer's.
// Transfer includes 1/π and excludes the receiver's albedo (SPEC §2), so the
// two shaders agree on an unshadowed mesh up to the bands PRT keeps.
//
// Three pipelines for a frame:
//  - forward: rasterise and shade every triangle (what a real-time renderer
//    does; any camera or lighting change costs a full redraw);
//  - visibility: rasterise once per view into a visibility buffer (per
//    sample: the triangle's vertices, the barycentrics of the point the
//    forward pass would shade or the normal there, and ρ), read it back once
//    and compact it into one fragment per pixel and triangle; then per
//    lighting change compute per-vertex radiance and every pixel's colour on
//    the CPU with threads, the probe background included (its own atan2 and
//    bilinear filter over the mip chain OpenGL samples; for a lighting turned
//    about +Y alone, each ray's lat-long coordinates from the view, shifted
//    in u). No OpenGL call runs
//    in such a frame. llvmpipe runs shaders as masked SIMD, paying for every
//    branch of a resolve shader on every pixel, and fetches multisampled
//    texels slowly; plain C++ over the compacted fragments avoids both;
//  - visibility-gl: the same visibility buffer resolved by a full-screen
//    OpenGL pass instead (for comparison).
// All three shade the same samples at the same points, so they agree to
// float round-off (the probe background to llvmpipe's 8-bit filter weights).
//
// Images are RGBA, premultiplied alpha, top row first, linear Rec.709.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "shbake/lighting/coefficients.h"
#include "shbake/lighting/matrix.h"
#include "shbake/probe/probe.h"
#include "shbake/core/rotation.h"
#include "shbake/mesh/scene.h"

namespace shbake {

// Transfer vectors of one primitive, as `prt` bakes them: T[v][c][i] for
// vertex v, channel c < channels, i < shCount(lmax), stored at
// (v · channels + c) · shCount(lmax) + i. They include 1/π and exclude the
// receiver's albedo (SPEC §2). lmax < 0: the primitive has no transfer.
struct GlossyPrimitive;  // glossy transfer (encoding glossy-matrices), the renderer's own (render_glossy.h)
struct TexelPrimitive;   // per-texel transfer (encoding texels), the renderer's own (render_texel.h)
struct PrimitiveTransfer {
    int lmax = -1;
    int channels = 0;  // 1: monochrome (unshadowed, shadowed), 3: RGB (interreflected)
    std::vector<float> coeffs;
    std::string mode;  // as the file says: "shadowed", ... ("" when unknown)
    std::shared_ptr<const GlossyPrimitive> glossy;  // set for glossy transfer (coeffs then empty)
    std::shared_ptr<const TexelPrimitive> texels;   // set for per-texel transfer (coeffs then empty)
    bool visibilityOnly = false;  // renders in the CPU visibility pipeline only (glossy per-texel transfer)
    std::vector<std::string> warnings;  // what of the material it does not apply (glossy textures), one line each
    bool present() const { return lmax >= 0; }
};

// The transfer `shbake prt` wrote into a glTF (transfer.h): for each scene
// primitive its _PRT_0 … _PRT_{channels·k−1} VEC4 attributes (FLOAT, or
// normalized integers through their quantization: transfer_format.h), attribute
// c·k + j holding coefficients 4j … 4j+3 of channel c, k = ⌈(lmax+1)²/4⌉,
// with lmax and channels from the "shbake-prt/1" conventions in the
// primitive's extras (member "shbake", or the object itself), else in
// asset.extras.shbake. A primitive without _PRT_ attributes gets none.
// Throws Error(path, ...) on missing conventions or malformed attributes.
std::vector<PrimitiveTransfer> gltfTransfer(const GltfDocument& doc, const Scene& scene);

// A camera in the glTF convention: it looks down its local −Z, +Y up.
struct Camera {
    std::string name;
    int gltfIndex = -1;         // index in the glTF's cameras, -1 for others
    Mat4 view{};                // world → camera, m[row][col] on column vectors: the inverse of the node's world matrix
    bool orthographic = false;
    double yfov = 0.6911;       // radians (perspective), vertical
    double aspect = 0;          // the glTF's aspectRatio, 0 if none (only a default image shape: see projectionMatrix)
    double xmag = 1, ymag = 1;  // half extents (orthographic)
    double znear = 0.01;
    double zfar = 0;            // 0 = infinite (perspective only)
};

// Everything `evaluate` draws: the scene's world-space triangles and base
// colour textures (scene.h; load it with SceneOptions::loadTextures), one
// PrimitiveTransfer per primitive in the same order (an empty vector: no
// transfer anywhere), and the cameras of the glTF.
struct RenderScene {
    Scene scene;
    std::vector<PrimitiveTransfer> transfer;
    std::vector<Camera> cameras;
};

// The cameras of the default scene's nodes (glTF 2.0 §3.10), in node order:
// view = inverse of the node's world matrix; `name` is the camera's name, else
// the node's. Throws Error(path, ...) on an invalid camera.
std::vector<Camera> gltfCameras(const GltfDocument& doc);

// The camera looking at the centre of the bounds from direction
// (cos p sin y, sin p, cos p cos y) (yaw y about +Y, pitch p up; 0,0 looks
// from +Z toward −Z), +Y up on screen. distance ≤ 0 fits the bounding sphere
// (radius = half the diagonal) in the narrower of the two fields of view.
Camera frameBounds(const Float3& boundsMin, const Float3& boundsMax, double yawDeg, double pitchDeg, double fovDeg,
                   double distance, double aspect);
// The camera turned by `degrees` about the vertical axis (+Y) through `centre`
// (a turntable of the camera).
Camera orbitCamera(const Camera& camera, const Float3& centre, double degrees);

// The OpenGL projection of `camera` (m[row][col], acting on column vectors;
// clip z in [−w, w]) for an image of `aspect` = width / height. The image's
// aspect wins over the camera's own: yfov (or ymag) is kept, the horizontal
// extent follows the image.
Mat4 projectionMatrix(const Camera& camera, double aspect);

enum class Shading { Auto, Prt, Matrix };  // Auto: PRT where a primitive has transfer
// Forward: draw and shade every triangle. Visibility: rasterise once per
// view into the visibility buffer, then per frame shade it on the CPU.
// VisibilityGl: the same buffer shaded by a full-screen OpenGL pass.
enum class Pipeline { Forward, Visibility, VisibilityGl };

// The background: a flat colour (alpha 1), transparent (alpha 0), or a
// lat-long radiance image looked up by the direction of each pixel's ray (in
// the fragment shader, or on the CPU in the visibility pipeline): the probe
// itself, or the SH lighting drawn as one. The lighting rotation turns it
// with the lighting.
struct Background {
    enum class Kind { Transparent, Colour, LatLong } kind = Kind::Transparent;
    RGB colour{0, 0, 0};
    int width = 0, height = 0;
    std::vector<float> rgb;  // width·height·3, SPEC §2 lat-long layout, linear
};
// A lat-long image of the radiance Σ L_i Y_i(d) (world frame, unrotated).
Background shBackground(const SHCoefficients& radiance, int width = 256, int height = 128);
// The probe itself as the background, read once (all rows, in order). A
// lat-long probe is used as it is, box-filtered by 2 until it is at most
// `maxWidth` wide; another layout is resampled into a lat-long image whose
// texels are a little larger than the probe's largest: each probe texel lands
// in the lat-long texel of its direction (solid-angle-weighted mean), and
// lat-long texels that none reaches (near the poles, where rows shrink) take
// the nearest filled texel of their row.
Background probeBackground(ProbeReader& probe, int maxWidth = 8192);

struct RenderSettings {
    int width = 512, height = 512;
    int samples = 1;          // samples per pixel; 1 or a count the driver offers (llvmpipe: 4)
    Shading shading = Shading::Auto;
    int threads = 0;          // llvmpipe rasteriser threads and CPU workers; 0 = driver default (all cores)
};

struct Image {
    int width = 0, height = 0;
    std::vector<float> rgba;  // premultiplied, top row first
};

// Time spent in one frame, in seconds (the stages that ran).
struct FrameTiming {
    double lighting = 0;  // SH rotation, matrices, per-vertex radiance (CPU), uploads
    double raster = 0;    // the forward draw, or the visibility pass and its read-back (view changes only)
    double resolve = 0;   // visibility pipelines: every pixel's colour (CPU, with the background) or the OpenGL pass
    double readback = 0;  // OpenGL pipelines: glReadPixels into the Image, or glFinish (draw)
    double total = 0;
};

// One OpenGL context with the scene uploaded. Not thread-safe; one per thread.
// Throws Error("OpenGL", cause) when there is no EGL display or context, a
// shader does not compile, or OpenGL reports an error.
class Renderer {
public:
    Renderer(const RenderScene& scene, const RenderSettings& settings);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    // GL_RENDERER and GL_VERSION of the context ("llvmpipe (LLVM 15...)").
    std::string rendererName() const;
    // The sample counts the driver offers for float framebuffers.
    const std::vector<int>& supportedSamples() const;
    // Shading used for primitive k (Auto resolved).
    Shading primitiveShading(std::size_t k) const;

    // Radiance coefficients (any lmax; PRT uses bands up to the transfer's
    // lmax, missing bands count as zero; the matrix shader uses l ≤ 2).
    void setLighting(const SHCoefficients& radiance);
    // Per-vertex radiance t_v for the primitives with diffuse transfer (not
    // glossy, not per-texel), 4 floats a vertex (rgb, unused) in scene
    // vertex order, used as they are (no lighting rotation) in place of
    // Σ_i L_i T_vi: a mesh lit per vertex by a transfer grid (grid_light.h).
    // Empty: back to setLighting's for every primitive. Throws Error("", …)
    // on another size.
    void setVertexRadiance(std::vector<float> radiance);
    void setBackground(const Background& background);

    // Renders with the lighting turned by `lightRotation` (SHRotation: the
    // lighting L(R⁻¹ω); the transfer stays). The visibility pipeline keeps
    // its buffer while the camera stays the same, so a change of the light
    // only costs the resolve.
    Image render(const Camera& camera, const Mat3& lightRotation, Pipeline pipeline = Pipeline::Forward,
                 FrameTiming* timing = nullptr);
    // The same without reading pixels back (glFinish), for timing; the
    // visibility pipeline makes its image on the CPU either way.
    void draw(const Camera& camera, const Mat3& lightRotation, Pipeline pipeline, FrameTiming* timing = nullptr);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Straight (unassociated) alpha from premultiplied, for PNG; alpha-0 pixels
// become black.
void unpremultiply(Image& image);

}  // namespace shbake
