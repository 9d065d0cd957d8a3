// Helpers shared by the tests: temporary folders and synthetic probes.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "shbake/lighting/coefficients.h"
#include "shbake/mesh/scene.h"

namespace shbake::test {

// A fresh, empty folder under the build tree, private to the running test.
std::string tempDir(const std::string& name);

// Writes a W×H lat-long float EXR whose pixel (c, r) is radiance(d) at the
// pixel-centre direction d (SPEC §2 convention). Returns `path`.
using RadianceFn = std::function<void(double x, double y, double z, float rgb[3])>;
std::string writeLatLongExr(const std::string& path, int width, int height, const RadianceFn& radiance);

// Writes W×H interleaved RGB floats as a 3-channel EXR (float or half, any
// OpenEXR compression name: "zip", "dwab" is lossy). Returns `path`.
std::string writeExrPixels(const std::string& path, int width, int height, const std::vector<float>& px, bool half = false,
                           const std::string& compression = "zip");

std::string samplePath(const std::string& name);

// True when this test binary (and so the shbake it tests, built alike) was
// compiled with AddressSanitizer.
constexpr bool underAddressSanitizer() {
#if defined(__SANITIZE_ADDRESS__)
    return true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
    return true;
#else
    return false;
#endif
#else
    return false;
#endif
}

// In-memory scene primitives for transfer tests: a UV sphere of radius r
// about c (fixtures::uvSphere: outward normals, counter-clockwise from
// outside), and the plane y = 0 over [-h, h]² in n×n cells, normal +y,
// counter-clockwise seen from +y.
ScenePrimitive sphere(double cx, double cy, double cz, double r, int stacks, int slices);
ScenePrimitive plane(double h, int n);
// A UV sphere of radius r about c with its seam and poles duplicated:
// (rings + 1) × (segments + 1) vertices at θ = π i / rings from +y,
// φ = 2π j / segments, normals radial (exact on the sphere), TEXCOORD_0 =
// (j / segments, i / rings) (so ∂p/∂u ∝ (−sin φ, 0, cos φ) and ∂p/∂v points
// toward −y); counter-clockwise seen from outside, no degenerate triangles
// at the poles.
ScenePrimitive seamSphere(int rings, int segments, double r = 1, const Vec3& c = {0, 0, 0});

// Lighting of band lmax with every coefficient non-zero and the DC term
// dominant (so irradiance stays positive).
SHCoefficients testLighting(int lmax);

}  // namespace shbake::test
