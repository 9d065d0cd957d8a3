#include "shbake/lighting/basis.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <tbb/parallel_for.h>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"

namespace shbake {

namespace {

constexpr double kPi = std::numbers::pi;
const double kY00 = 0.5 / std::sqrt(kPi);          // Y00
const double kY1 = std::sqrt(3 / (4 * kPi));       // band-1 constant
const double kY20 = std::sqrt(5 / (16 * kPi));     // Y20 = kY20 (3 t² − 1)

// (L11, L1−1, L10) of channel c: the L1 vector in (x, y, z).
Vec3 l1Vector(const SHCoefficients& sh, int c) {
    return {sh.rgb[shIndex(1, 1)][c], sh.rgb[shIndex(1, -1)][c], sh.rgb[shIndex(1, 0)][c]};
}

SHCoefficients firstBands(const SHCoefficients& sh, int lmax) {
    SHCoefficients out = sh;
    out.lmax = lmax;
    out.rgb.resize(shCount(lmax));
    return out;
}

// The lights' clamped cosines at unit normal n.
void addLights(const SHCoefficients& sh, const Vec3& n, RGB& e) {
    for (const DirectionalLight& l : sh.lights) {
        const double c = std::max(0.0, dot(n, l.direction));
        for (int k = 0; k < 3; ++k) e[k] += l.irradiance[k] * c;
    }
}

}  // namespace

const char* basisName(LightingBasis b) {
    switch (b) {
    case LightingBasis::Sh: return "sh";
    case LightingBasis::L1Geomerics: return "l1-geomerics";
    case LightingBasis::Zh3: return "zh3";
    case LightingBasis::Zh3Hallucinated: return "zh3-hallucinated";
    }
    return "sh";
}

LightingBasis basisFromName(const std::string& name) {
    for (LightingBasis b : {LightingBasis::Sh, LightingBasis::L1Geomerics, LightingBasis::Zh3, LightingBasis::Zh3Hallucinated})
        if (name == basisName(b)) return b;
    throw Error("", std::string("unknown basis '") + name + "' (" + kLightingBasisList + ")");
}

int basisFloats(LightingBasis b, int lmax) {
    switch (b) {
    case LightingBasis::Sh: return 3 * shCount(lmax);
    case LightingBasis::L1Geomerics: return 12;
    case LightingBasis::Zh3: return 15;
    case LightingBasis::Zh3Hallucinated: return 12;
    }
    return 0;
}

BasisLighting toBasis(const SHCoefficients& radiance, LightingBasis basis) {
    if (radiance.quantity != Quantity::Radiance) throw Error("", "a lighting basis is built from radiance coefficients L_lm");
    BasisLighting out;
    out.basis = basis;
    if (basis == LightingBasis::Sh) {
        out.sh = radiance;
        return out;
    }
    const int need = basis == LightingBasis::Zh3 ? 2 : 1;
    if (radiance.lmax < need)
        throw Error("", std::string("basis ") + basisName(basis) + " needs coefficients up to lmax " + std::to_string(need));
    out.sh = firstBands(radiance, 1);
    if (basis == LightingBasis::L1Geomerics) return out;
    // The shared axis: the luminance L1 vector's direction.
    Vec3 lum{0, 0, 0};
    for (int c = 0; c < 3; ++c) {
        const double w = luminance({c == 0 ? 1.0 : 0.0, c == 1 ? 1.0 : 0.0, c == 2 ? 1.0 : 0.0});
        lum = add(lum, scale(l1Vector(radiance, c), w));
    }
    const Vec3 axis = normalized(lum);
    out.axis = axis == Vec3{0, 0, 0} ? Vec3{0, 0, 1} : axis;
    if (basis == LightingBasis::Zh3) {
        std::vector<double> y(shCount(2));
        evalSH(2, out.axis[0], out.axis[1], out.axis[2], y);
        for (int c = 0; c < 3; ++c) {
            double s = 0;
            for (int m = -2; m <= 2; ++m) s += radiance.rgb[shIndex(2, m)][c] * y[shIndex(2, m)];
            out.zonal[c] = std::sqrt(4 * kPi / 5) * s;
        }
    } else {
        for (int c = 0; c < 3; ++c) {
            const double l0 = radiance.rgb[0][c];
            if (axis == Vec3{0, 0, 0} || !(l0 > 0)) continue;
            const double t = std::abs(dot(l1Vector(radiance, c), axis)) / l0;
            out.zonal[c] = l0 * (0.08 * t + 0.6 * t * t);
        }
    }
    return out;
}

std::vector<RGB> basisIrradiance(const BasisLighting& b, const std::vector<Vec3>& normals) {
    std::vector<RGB> out(normals.size(), RGB{0, 0, 0});
    if (b.basis == LightingBasis::Sh) {
        tbb::parallel_for(std::size_t(0), normals.size(), [&](std::size_t i) {
            const Vec3& n = normals[i];
            if (n != Vec3{0, 0, 0}) out[i] = irradianceAt(b.sh, n[0], n[1], n[2]);
        });
        return out;
    }
    const double a0 = kPi, a1 = 2 * kPi / 3, a2 = kPi / 4;  // Â_0..2
    tbb::parallel_for(std::size_t(0), normals.size(), [&](std::size_t i) {
        const Vec3 n = normalized(normals[i]);
        if (n == Vec3{0, 0, 0}) return;
        RGB e{0, 0, 0};
        for (int c = 0; c < 3; ++c) {
            const double e0 = a0 * kY00 * b.sh.rgb[0][c];
            const Vec3 e1 = scale(l1Vector(b.sh, c), a1 * kY1);
            if (b.basis == LightingBasis::L1Geomerics) {
                const double len = length(e1);
                if (!(e0 > 0) || len == 0) {
                    e[c] = e0 + dot(e1, n);  // no shape to fit: the linear L1
                    continue;
                }
                const double r = std::min(0.5 * len / e0, 1.0);
                const double q = 0.5 * (1 + dot(e1, n) / len), p = 1 + 2 * r, a = (1 - r) / (1 + r);
                e[c] = e0 * (a + (1 - a) * (p + 1) * std::pow(std::max(q, 0.0), p));
            } else {
                const double t = dot(b.axis, n);
                e[c] = e0 + dot(e1, n) + a2 * b.zonal[c] * kY20 * (3 * t * t - 1);
            }
        }
        addLights(b.sh, n, e);
        out[i] = e;
    });
    return out;
}

}  // namespace shbake
