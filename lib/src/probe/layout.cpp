#include "shbake/probe/layout.h"

#include <cmath>
#include <numbers>

#include "shbake/core/error.h"

namespace shbake {

namespace {
constexpr std::pair<Layout, const char*> kNames[] = {
    {Layout::LatLong, "latlong"},           {Layout::CrossHorizontal, "hcross"}, {Layout::CrossVertical, "vcross"},
    {Layout::StripHorizontal, "hstrip"},    {Layout::StripVertical, "vstrip"},   {Layout::Faces, "faces"},
    {Layout::Angular, "angular"},           {Layout::MirrorBall, "mirrorball"}};

Vec3 normalised(Vec3 v) {
    const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    return {v[0] / len, v[1] / len, v[2] / len};
}

// Face size and the face (and its rotation) under texel (c, r) of a cube layout.
struct FaceTexel {
    int face = -1;  // -1: padding
    int c = 0, r = 0, n = 0;
};

FaceTexel cubeTexel(Layout layout, int c, int r, int w, int h) {
    FaceTexel f;
    switch (layout) {
    case Layout::CrossHorizontal: {
        f.n = w / 4;
        const int fc = c / f.n, fr = r / f.n;
        // [row][col] → face, −1 for padding.
        static constexpr int grid[3][4] = {{-1, 2, -1, -1}, {1, 4, 0, 5}, {-1, 3, -1, -1}};
        f.face = grid[fr][fc];
        f.c = c % f.n, f.r = r % f.n;
        break;
    }
    case Layout::CrossVertical: {
        f.n = w / 3;
        const int fc = c / f.n, fr = r / f.n;
        static constexpr int grid[4][3] = {{-1, 2, -1}, {1, 4, 0}, {-1, 3, -1}, {-1, 5, -1}};
        f.face = grid[fr][fc];
        f.c = c % f.n, f.r = r % f.n;
        if (f.face == 5) f.c = f.n - 1 - f.c, f.r = f.n - 1 - f.r;  // stored turned 180°
        break;
    }
    case Layout::StripHorizontal:
        f.n = h, f.face = c / h, f.c = c % h, f.r = r;
        break;
    case Layout::StripVertical:
    case Layout::Faces:
        f.n = w, f.face = r / w, f.c = c, f.r = r % w;
        break;
    default: break;
    }
    return f;
}

// Integrates a disc layout's pixel on a 4×4 sub-grid: dω = J(u, v) du dv.
template <class Map>
Texel discTexel(int c, int r, int w, int h, Map&& map) {
    constexpr int k = 4;
    Texel t;
    Vec3 sum{0, 0, 0};
    const double subArea = (2.0 / w) * (2.0 / h) / (k * k);
    for (int i = 0; i < k; ++i)
        for (int j = 0; j < k; ++j) {
            const double u = 2 * (c + (j + 0.5) / k) / w - 1, v = 1 - 2 * (r + (i + 0.5) / k) / h;
            double jacobian;
            const Vec3 d = map(u, v, jacobian);
            if (jacobian <= 0) continue;
            const double dw = jacobian * subArea;
            t.solidAngle += dw;
            for (int a = 0; a < 3; ++a) sum[a] += d[a] * dw;
        }
    if (t.solidAngle > 0) t.direction = normalised(sum);
    t.vector = sum;
    return t;
}

}  // namespace

const char* layoutName(Layout l) {
    for (auto [layout, name] : kNames)
        if (layout == l) return name;
    return "?";
}

Layout layoutFromName(const std::string& name) {
    for (auto [layout, n] : kNames)
        if (name == n) return layout;
    throw Error("", "unknown layout '" + name + "' (accepted: " + kLayoutList + ")");
}

Layout detectLayout(int width, int height, const std::string& path) {
    const std::int64_t w = width, h = height;  // 6 × a 32-bit size overflows int
    if (w == 2 * h) return Layout::LatLong;
    if (3 * w == 4 * h) return Layout::CrossHorizontal;
    if (4 * w == 3 * h) return Layout::CrossVertical;
    if (w == 6 * h) return Layout::StripHorizontal;
    if (h == 6 * w) return Layout::StripVertical;
    const std::string size = std::to_string(w) + "x" + std::to_string(h);
    if (w == h)
        throw Error(path, size + " is square: an angular map or a mirror ball; say which with --layout angular|mirrorball");
    throw Error(path, "aspect ratio of " + size + " fits no layout (accepted: " + kLayoutList + ")");
}

void checkLayout(Layout layout, int width, int height, const std::string& path) {
    const std::int64_t w = width, h = height;
    bool ok = false;
    switch (layout) {
    case Layout::LatLong: ok = w == 2 * h; break;
    case Layout::CrossHorizontal: ok = 3 * w == 4 * h; break;  // so w is a multiple of 4
    case Layout::CrossVertical: ok = 4 * w == 3 * h; break;
    case Layout::StripHorizontal: ok = w == 6 * h; break;
    case Layout::StripVertical:
    case Layout::Faces: ok = h == 6 * w; break;
    case Layout::Angular:
    case Layout::MirrorBall: ok = w == h; break;
    }
    if (!ok)
        throw Error(path, std::to_string(w) + "x" + std::to_string(h) + " cannot hold the " + layoutName(layout) +
                              " layout (accepted: " + kLayoutList + ")");
}

Vec3 latlongDirection(double u, double v) {
    const double theta = std::numbers::pi * v, phi = 2 * std::numbers::pi * u;
    const double st = std::sin(theta);
    return {-st * std::cos(phi), std::cos(theta), -st * std::sin(phi)};
}

double latlongSolidAngle(int row, int width, int height) {
    // Δφ (cos θ₀ − cos θ₁) written as Δφ · 2 sin(Δθ/2) sin θ_centre: no
    // cancellation near the poles, and rows r and H−1−r get equal weights.
    const double pi = std::numbers::pi;
    return 2 * pi / width * 2 * std::sin(pi / (2.0 * height)) * std::sin(pi * (row + 0.5) / height);
}

Vec3 cubeFaceDirection(int face, double s, double t) {
    switch (face) {
    case 0: return {1, -t, -s};
    case 1: return {-1, -t, s};
    case 2: return {s, 1, t};
    case 3: return {s, -1, -t};
    case 4: return {s, -t, 1};
    default: return {-s, -t, -1};
    }
}

double cubeTexelSolidAngle(int c, int r, int n) {
    // Solid angle of [0, x]×[0, y] on the face z = 1 seen from the origin is
    // atan2(xy, √(x² + y² + 1)); a texel is the signed sum over its corners.
    auto area = [](double x, double y) { return std::atan2(x * y, std::sqrt(x * x + y * y + 1)); };
    const double s0 = 2.0 * c / n - 1, s1 = 2.0 * (c + 1) / n - 1, t0 = 2.0 * r / n - 1, t1 = 2.0 * (r + 1) / n - 1;
    return area(s1, t1) - area(s0, t1) - area(s1, t0) + area(s0, t0);
}

Vec3 angularDirection(double u, double v) {
    const double r = std::sqrt(u * u + v * v);
    if (r > 1) return {0, 0, 0};
    if (r == 0) return {0, 0, -1};
    const double theta = std::numbers::pi * r, s = std::sin(theta) / r;
    return {u * s, v * s, -std::cos(theta)};
}

Vec3 mirrorBallDirection(double u, double v) {
    const double r2 = u * u + v * v;
    if (r2 > 1) return {0, 0, 0};
    // Reflect the viewing ray (0, 0, −1) about the ball's normal (u, v, √(1−r²)).
    const double nz = std::sqrt(1 - r2);
    return {2 * nz * u, 2 * nz * v, 2 * nz * nz - 1};
}

namespace {

// ∫ ω dω over θ ∈ [θ0, θ1], φ ∈ [φ0, φ1] with ω = (−sinθ cosφ, cosθ, −sinθ sinφ):
// ∫sin²θ dθ = (θ − sinθ cosθ)/2, ∫sinθ cosθ dθ = sin²θ/2.
Vec3 latlongVector(int c, int r, int w, int h) {
    const double pi = std::numbers::pi;
    const double t0 = pi * r / h, t1 = pi * (r + 1) / h, p0 = 2 * pi * c / w, p1 = 2 * pi * (c + 1) / w;
    const double a = 0.5 * ((t1 - std::sin(t1) * std::cos(t1)) - (t0 - std::sin(t0) * std::cos(t0)));
    const double b = 0.5 * (std::sin(t1) * std::sin(t1) - std::sin(t0) * std::sin(t0));
    return {-a * (std::sin(p1) - std::sin(p0)), b * (p1 - p0), -a * (std::cos(p0) - std::cos(p1))};
}

// ∫ ω dω over a spherical polygon (Lambert): ½ Σ_i Θ_i û_i, û_i the unit
// normal of the great circle through edge i and Θ_i its arc, oriented
// toward the polygon.
Vec3 polygonVector(const std::array<Vec3, 4>& corners, const Vec3& centre) {
    Vec3 sum{0, 0, 0};
    for (int i = 0; i < 4; ++i) {
        const Vec3 a = normalised(corners[i]), b = normalised(corners[(i + 1) % 4]);
        const Vec3 n{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
        const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        const double arc = std::atan2(len, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
        for (int k = 0; k < 3; ++k) sum[k] += 0.5 * arc * n[k] / len;
    }
    if (sum[0] * centre[0] + sum[1] * centre[1] + sum[2] * centre[2] < 0)
        for (double& v : sum) v = -v;
    return sum;
}

}  // namespace

Texel texelGeometry(Layout layout, int c, int r, int w, int h) {
    switch (layout) {
    case Layout::LatLong:
        return {latlongDirection((c + 0.5) / w, (r + 0.5) / h), latlongSolidAngle(r, w, h), latlongVector(c, r, w, h)};
    case Layout::Angular:
        // θ = πρ: dω = sin θ dθ dφ = π sin(πρ)/ρ du dv.
        return discTexel(c, r, w, h, [](double u, double v, double& jacobian) {
            const double rho = std::sqrt(u * u + v * v);
            jacobian = rho > 1 ? 0 : rho == 0 ? std::numbers::pi * std::numbers::pi : std::numbers::pi * std::sin(std::numbers::pi * rho) / rho;
            return angularDirection(u, v);
        });
    case Layout::MirrorBall:
        // θ = 2 asin ρ from +Z: dω = 4 du dv, uniform over the disc.
        return discTexel(c, r, w, h, [](double u, double v, double& jacobian) {
            jacobian = u * u + v * v > 1 ? 0 : 4;
            return mirrorBallDirection(u, v);
        });
    default: {
        const FaceTexel f = cubeTexel(layout, c, r, w, h);
        if (f.face < 0) return {};
        const double s = 2 * (f.c + 0.5) / f.n - 1, t = 2 * (f.r + 0.5) / f.n - 1;
        const double s0 = 2.0 * f.c / f.n - 1, s1 = 2.0 * (f.c + 1) / f.n - 1, t0 = 2.0 * f.r / f.n - 1, t1 = 2.0 * (f.r + 1) / f.n - 1;
        const Vec3 centre = normalised(cubeFaceDirection(f.face, s, t));
        const std::array<Vec3, 4> corners{cubeFaceDirection(f.face, s0, t0), cubeFaceDirection(f.face, s1, t0),
                                          cubeFaceDirection(f.face, s1, t1), cubeFaceDirection(f.face, s0, t1)};
        return {centre, cubeTexelSolidAngle(f.c, f.r, f.n), polygonVector(corners, centre)};
    }
    }
}

}  // namespace shbake
