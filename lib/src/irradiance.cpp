#include "shbake/irradiance.h"

#include <cmath>

#include <tbb/parallel_for.h>

#include "shbake/sh.h"

namespace shbake {

ProbeTexels gatherTexels(ProbeReader& probe, int n) {
    const ProbeHeader& h = probe.header();
    n = std::max(1, n);
    const int bw = (h.width + n - 1) / n;
    ProbeTexels t;
    std::vector<float> rgb;
    // One row of blocks at a time: N image rows.
    std::vector<std::array<double, 7>> acc(bw);  // Σ D (3), Σ LΔω (3), Σ Δω
    for (int y0 = 0; y0 < h.height; y0 += n) {
        const int rows = std::min(n, h.height - y0);
        probe.readRows(y0, rows, rgb);
        for (auto& a : acc) a.fill(0);
        for (int r = 0; r < rows; ++r)
            for (int c = 0; c < h.width; ++c) {
                const Texel tx = texelGeometry(h.layout, c, y0 + r, h.width, h.height);
                if (tx.solidAngle == 0) continue;
                auto& a = acc[c / n];
                const float* px = &rgb[(std::size_t(r) * h.width + c) * 3];
                for (int k = 0; k < 3; ++k) {
                    a[k] += tx.vector[k];
                    a[3 + k] += px[k] * tx.solidAngle;
                }
                a[6] += tx.solidAngle;
            }
        for (const auto& a : acc) {
            if (a[6] == 0) continue;
            t.x.push_back(a[0]), t.y.push_back(a[1]), t.z.push_back(a[2]);
            t.r.push_back(a[3] / a[6]), t.g.push_back(a[4] / a[6]), t.b.push_back(a[5] / a[6]);
        }
    }
    return t;
}

namespace {

// Σ_k max(0, n·D_k) L_k over one block of texels. Built twice (AVX2 and
// baseline x86-64, chosen at run time by the CPU): the vectorised reduction
// runs in an order fixed by the build and the CPU, so a machine gives the
// same bits on every run and for every thread count.
__attribute__((target_clones("avx2", "default"))) RGB blockIrradiance(const double* x, const double* y,
                                                                       const double* z, const double* lr,
                                                                       const double* lg, const double* lb,
                                                                       std::size_t count, double nx, double ny,
                                                                       double nz) {
    double r = 0, g = 0, b = 0;
    // The reduction may be vectorised (explicitly allowed here, not by -ffast-math).
#pragma omp simd reduction(+ : r, g, b)
    for (std::size_t k = 0; k < count; ++k) {
        const double c = std::max(0.0, nx * x[k] + ny * y[k] + nz * z[k]);
        r += c * lr[k];
        g += c * lg[k];
        b += c * lb[k];
    }
    return {r, g, b};
}

}  // namespace

std::vector<RGB> exactIrradiance(const ProbeTexels& t, const std::vector<Vec3>& normals) {
    std::vector<RGB> out(normals.size(), RGB{0, 0, 0});
    const double *x = t.x.data(), *y = t.y.data(), *z = t.z.data(), *lr = t.r.data(), *lg = t.g.data(), *lb = t.b.data();
    const std::size_t count = t.size();
    // Cache tiling: a chunk of normals walks the texels a block at a time, so
    // each block (6 arrays × 2048 doubles = 96 KiB) is read from cache by
    // every normal of the chunk instead of from memory.
    constexpr std::size_t kNormals = 32, kTexels = 2048;
    tbb::parallel_for(std::size_t(0), (normals.size() + kNormals - 1) / kNormals, [&](std::size_t chunk) {
        const std::size_t n0 = chunk * kNormals, n1 = std::min(normals.size(), n0 + kNormals);
        std::array<Vec3, kNormals> unit{};
        for (std::size_t i = n0; i < n1; ++i) {
            const Vec3& n = normals[i];
            const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            if (len > 0) unit[i - n0] = {n[0] / len, n[1] / len, n[2] / len};
        }
        for (std::size_t k0 = 0; k0 < count; k0 += kTexels) {
            const std::size_t k1 = std::min(count, k0 + kTexels);
            for (std::size_t i = n0; i < n1; ++i) {
                const double nx = unit[i - n0][0], ny = unit[i - n0][1], nz = unit[i - n0][2];
                const RGB e = blockIrradiance(x + k0, y + k0, z + k0, lr + k0, lg + k0, lb + k0, k1 - k0, nx, ny, nz);
                for (int c = 0; c < 3; ++c) out[i][c] += e[c];
            }
        }
    });
    return out;
}

std::vector<RGB> shIrradiance(const SHCoefficients& sh, const std::vector<Vec3>& normals) {
    std::vector<RGB> out(normals.size(), RGB{0, 0, 0});
    tbb::parallel_for(std::size_t(0), normals.size(), [&](std::size_t i) {
        const Vec3& n = normals[i];
        if (n[0] == 0 && n[1] == 0 && n[2] == 0) return;
        out[i] = irradianceAt(sh, n[0], n[1], n[2]);
    });
    return out;
}

std::vector<Vec3> layoutDirections(Layout layout, int w, int h) {
    std::vector<Vec3> d(std::size_t(w) * h, Vec3{0, 0, 0});
    tbb::parallel_for(0, h, [&](int r) {
        for (int c = 0; c < w; ++c) {
            const Texel t = texelGeometry(layout, c, r, w, h);
            if (t.solidAngle > 0) d[std::size_t(r) * w + c] = t.direction;
        }
    });
    return d;
}

IrradianceError relativeError(const std::vector<RGB>& approx, const std::vector<RGB>& exact) {
    auto luminance = [](const RGB& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; };
    IrradianceError e;
    double sum = 0, sumSq = 0, diff = 0, diffSq = 0;
    for (std::size_t i = 0; i < exact.size(); ++i) {
        const double ref = luminance(exact[i]), d = std::abs(luminance(approx[i]) - ref);
        sum += std::abs(ref), sumSq += ref * ref, diff += d, diffSq += d * d;
        if (ref > 0) e.max = std::max(e.max, d / ref);
    }
    if (sum > 0) e.mean = diff / sum, e.rms = std::sqrt(diffSq / sumSq);
    return e;
}

}  // namespace shbake
