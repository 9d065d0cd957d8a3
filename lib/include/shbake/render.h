// Rendering SH lighting through OpenGL: EGL on Mesa's software rasteriser
// (llvmpipe, surfaceless platform: no display, no GPU), an OpenGL 4.3+ core
// context and an offscreen framebuffer read back as scene-linear floats.
//
// Two shaders (SPEC §1, §2):
//  - PRT (Sloan, Kautz & Snyder 2002): B = ρ Σ_i L_i T_i. The transfer T of
//    every vertex is read from a shader storage buffer (any lmax, mono or
//    RGB); the vertex shader forms t_c = Σ_i L_ci T_ci, the rasteriser
//    interpolates it (the sum is linear in T, so this equals interpolating T
//    and summing per pixel) and the fragment shader multiplies by ρ.
//  - Irradiance matrices (Ramamoorthi & Hanrahan 2001, eq. 12): per pixel
//    E_c = nᵀ M_c n with n = (normalize(interpolated normal), 1), shaded
//    E·ρ/π (a Lambertian surface's exit radiance).
// ρ is the material's base colour factor × base colour texture (linear).
// Transfer includes 1/π and excludes the receiver's albedo (SPEC §2), so the
// two shaders agree on an unshadowed mesh up to the bands PRT keeps.
//
// Two pipelines for a frame:
//  - forward: rasterise and shade every triangle (what a real-time renderer
//    does; any camera or lighting change costs a full redraw);
//  - visibility: rasterise once per view into a visibility buffer (per sample:
//    the triangle, its perspective-correct barycentrics at the pixel centre,
//    ρ and the normal), then per lighting change compute per-vertex radiance
//    on the CPU (threads) and resolve every pixel in one full-screen pass.
//    Same samples, same attribute positions as forward, so the two agree to
//    float round-off.
//
// Images are RGBA, premultiplied alpha, top row first, linear Rec.709.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "shbake/coefficients.h"
#include "shbake/matrix.h"
#include "shbake/rotation.h"
#include "shbake/scene.h"

namespace shbake {

// Transfer vectors of one primitive, as `prt` bakes them: T[v][c][i] for
// vertex v, channel c < channels, i < shCount(lmax), stored at
// (v · channels + c) · shCount(lmax) + i. They include 1/π and exclude the
// receiver's albedo (SPEC §2). lmax < 0: the primitive has no transfer.
struct PrimitiveTransfer {
    int lmax = -1;
    int channels = 0;  // 1: monochrome (unshadowed, shadowed), 3: RGB (interreflected)
    std::vector<float> coeffs;
    bool present() const { return lmax >= 0; }
};

// A camera in the glTF convention: it looks down its local −Z, +Y up.
struct Camera {
    std::string name;
    Mat4 view{};                // world → camera, m[row][col] on column vectors (the inverse of the camera node's world matrix)
    bool orthographic = false;
    double yfov = 0.6911;       // radians (perspective), vertical
    double aspect = 0;          // width / height of the field of view; 0 = the image's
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
enum class Pipeline { Forward, Visibility };

// The background: a flat colour (alpha 1), transparent (alpha 0), or a
// lat-long radiance image looked up in the fragment shader by the direction
// of each pixel (the probe itself, or the SH lighting drawn as one); the
// lighting rotation turns it with the lighting.
struct Background {
    enum class Kind { Transparent, Colour, LatLong } kind = Kind::Transparent;
    RGB colour{0, 0, 0};
    int width = 0, height = 0;
    std::vector<float> rgb;  // width·height·3, SPEC §2 lat-long layout, linear
};
// A lat-long image of the radiance Σ L_i Y_i(d) (world frame, unrotated).
Background shBackground(const SHCoefficients& radiance, int width = 256, int height = 128);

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
    double raster = 0;    // forward draw, or the visibility pass (view changes only)
    double resolve = 0;   // visibility pipeline: the full-screen pass
    double readback = 0;  // glFinish + glReadPixels into the Image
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
    void setBackground(const Background& background);

    // Renders with the lighting turned by `lightRotation` (SHRotation: the
    // lighting L(R⁻¹ω); the transfer stays). The visibility pipeline keeps
    // its buffer while the camera stays the same, so a change of the light
    // only costs the resolve.
    Image render(const Camera& camera, const Mat3& lightRotation, Pipeline pipeline = Pipeline::Forward,
                 FrameTiming* timing = nullptr);
    // The same without reading pixels back (glFinish only), for timing.
    void draw(const Camera& camera, const Mat3& lightRotation, Pipeline pipeline, FrameTiming* timing = nullptr);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Per-vertex radiance t_c = Σ_i L_ci T_ci of a primitive (no albedo), what the
// PRT vertex shader computes, in double: rgb[3v + c]. L: radiance
// coefficients already rotated; indices beyond either lmax count as zero.
void transferRadiance(const PrimitiveTransfer& transfer, const SHCoefficients& radiance, std::vector<double>& rgb);

// Straight (unassociated) alpha from premultiplied, for PNG; alpha-0 pixels
// become black.
void unpremultiply(Image& image);

}  // namespace shbake
