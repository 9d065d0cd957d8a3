#include "shbake/lighting/prefilter.h"

#include <array>
#include <cmath>
#include <numbers>

#include <tbb/parallel_for.h>

#include "shbake/core/error.h"

namespace shbake {

namespace {

// Unit directions and solid angles of the texels, once.
struct Geometry {
    std::vector<double> ux, uy, uz, w;
    explicit Geometry(const ProbeTexels& t) : ux(t.size()), uy(t.size()), uz(t.size()), w(t.size()) {
        for (std::size_t k = 0; k < t.size(); ++k) {
            const double len = std::sqrt(t.x[k] * t.x[k] + t.y[k] * t.y[k] + t.z[k] * t.z[k]);
            w[k] = len;
            const double s = len > 0 ? 1 / len : 0;
            ux[k] = t.x[k] * s, uy[k] = t.y[k] * s, uz[k] = t.z[k] * s;
        }
    }
};

// Σ_k D(h_k) (n·l_k) Ω_k {L_k, 1} about the unit n, in texel order.
std::array<double, 4> lobeSums(const Geometry& g, const ProbeTexels& t, double a2, double nx, double ny, double nz) {
    std::array<double, 4> s{0, 0, 0, 0};
    for (std::size_t k = 0; k < t.size(); ++k) {
        const double nl = nx * g.ux[k] + ny * g.uy[k] + nz * g.uz[k];
        if (nl <= 0) continue;
        // (n·h)² for h = (n + l)/|n + l|: (1 + n·l)/2.
        const double nh2 = 0.5 * (1 + nl);
        const double q = nh2 * (a2 - 1) + 1;
        const double weight = a2 / (std::numbers::pi * q * q) * nl * g.w[k];
        s[0] += weight * t.r[k], s[1] += weight * t.g[k], s[2] += weight * t.b[k], s[3] += weight;
    }
    return s;
}

}  // namespace

std::vector<RGB> prefilterGgx(const ProbeTexels& texels, double alpha, const std::vector<Vec3>& directions,
                              const ProbeTexels* correction) {
    if (!(alpha > 0 && alpha <= 1)) throw Error("", "GGX alpha must be in (0, 1], not " + std::to_string(alpha));
    const Geometry geometry(texels);
    const ProbeTexels none;
    const ProbeTexels& extra = correction ? *correction : none;
    const Geometry extraGeometry(extra);
    const double a2 = alpha * alpha;
    std::vector<RGB> out(directions.size(), RGB{0, 0, 0});
    tbb::parallel_for(std::size_t(0), directions.size(), [&](std::size_t i) {
        const Vec3& d = directions[i];
        const double len = std::sqrt(dot(d, d));
        if (len == 0) return;
        const double nx = d[0] / len, ny = d[1] / len, nz = d[2] / len;
        const std::array<double, 4> s = lobeSums(geometry, texels, a2, nx, ny, nz);
        const std::array<double, 4> c = lobeSums(extraGeometry, extra, a2, nx, ny, nz);
        if (s[3] > 0) out[i] = {(s[0] + c[0]) / s[3], (s[1] + c[1]) / s[3], (s[2] + c[2]) / s[3]};
    });
    return out;
}

}  // namespace shbake
