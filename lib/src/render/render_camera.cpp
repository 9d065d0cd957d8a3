// Cameras of render.h: framing the bounds, the turntable orbit, the OpenGL
// projection; and the 4×4 inverse the renderer takes of view-projections.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "render/render_background.h"
#include "shbake/core/error.h"
#include "shbake/render/render.h"

namespace shbake {
namespace {
constexpr double kPi = std::numbers::pi;
}  // namespace

namespace detail {

// The inverse of a view or view-projection (math.h's cofactors); a singular
// one throws.
Mat4 inverse(const Mat4& m) {
    Mat4 r;
    if (!shbake::inverse(m, r)) throw Error("", "singular camera matrix");
    return r;
}

}  // namespace detail

Camera frameBounds(const Float3& lo, const Float3& hi, double yawDeg, double pitchDeg, double fovDeg, double distance,
                   double aspect) {
    const double c[3] = {0.5 * (double(lo[0]) + hi[0]), 0.5 * (double(lo[1]) + hi[1]), 0.5 * (double(lo[2]) + hi[2])};
    double r = 0.5 * std::sqrt(std::pow(double(hi[0]) - lo[0], 2) + std::pow(double(hi[1]) - lo[1], 2) +
                               std::pow(double(hi[2]) - lo[2], 2));
    if (!(r > 0) || !std::isfinite(r)) r = 1;
    Camera cam;
    cam.name = "framed";
    cam.yfov = fovDeg * kPi / 180;
    if (aspect <= 0) aspect = 1;
    const double hfov = 2 * std::atan(aspect * std::tan(cam.yfov / 2));
    const double fov = std::min(cam.yfov, hfov);
    const double d = distance > 0 ? distance : r / std::sin(fov / 2);
    // Camera-to-world rotation Ry(yaw) · Rx(−pitch): its third column is the
    // direction from the centre to the eye.
    const Mat3 rot = multiply(rotationY(yawDeg), rotationYawPitchRoll(0, -pitchDeg, 0));
    Mat4 world = identityMat4();
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) world[i][j] = rot[i][j];
        world[i][3] = c[i] + d * rot[i][2];
    }
    cam.view = detail::inverse(world);
    cam.znear = std::max({d - 1.01 * r, 1e-3 * d, 1e-4 * r});
    cam.zfar = d + 1.01 * r;
    return cam;
}

Camera orbitCamera(const Camera& camera, const Float3& centre, double degrees) {
    // world' = T(c) Ry(θ) T(−c) world, so view' = view · T(c) Ry(−θ) T(−c).
    const Mat3 r = rotationY(-degrees);
    Mat4 m = identityMat4();
    for (int i = 0; i < 3; ++i) {
        double t = centre[i];
        for (int j = 0; j < 3; ++j) {
            m[i][j] = r[i][j];
            t -= r[i][j] * centre[j];
        }
        m[i][3] = t;
    }
    Camera out = camera;
    out.view = multiply(camera.view, m);
    return out;
}

Mat4 projectionMatrix(const Camera& cam, double aspect) {
    if (!(aspect > 0)) aspect = 1;
    const double n = cam.znear;
    Mat4 p{};
    if (cam.orthographic) {
        const double f = cam.zfar > n ? cam.zfar : n + 1;
        p[0][0] = 1 / (cam.ymag * aspect);
        p[1][1] = 1 / cam.ymag;
        p[2][2] = 2 / (n - f);
        p[2][3] = (f + n) / (n - f);
        p[3][3] = 1;
        return p;
    }
    const double t = 1 / std::tan(cam.yfov / 2);
    p[0][0] = t / aspect;
    p[1][1] = t;
    p[3][2] = -1;
    if (cam.zfar > n) {
        p[2][2] = (cam.zfar + n) / (n - cam.zfar);
        p[2][3] = 2 * cam.zfar * n / (n - cam.zfar);
    } else {  // infinite far plane (glTF 2.0 §3.10.3)
        p[2][2] = -1;
        p[2][3] = -2 * n;
    }
    return p;
}

}  // namespace shbake
