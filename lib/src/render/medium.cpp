#include "shbake/render/medium.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <immintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"

namespace shbake {

MediumRenderer::MediumRenderer(std::shared_ptr<const VolumeGridData> grid, const DensityGrid& density, double sigma,
                               const Phase& phase, double albedo)
    : grid_(std::move(grid)), phase_(phase), albedo_(albedo) {
    const VolumeLayout& L = grid_->layout;
    n_ = shCount(L.lmax);
    if (L.lmax < 0 || L.lmax > kMaxVolumeLmax)
        throw Error("", "lmax " + std::to_string(L.lmax) + " is outside 0.." + std::to_string(kMaxVolumeLmax));
    if (phase.kind == PhaseKind::None) throw Error("", "a medium needs its phase function (iso or hg=G)");
    const int want = volumeValuesPerPoint(L.lmax, phase);
    if (L.valuesPerPoint != want)
        throw Error("", "holds " + std::to_string(L.valuesPerPoint) + " values per point; a medium of phase " +
                            phaseName(phase) + " and lmax " + std::to_string(L.lmax) + " has " + std::to_string(want));
    k_ = phase.kind == PhaseKind::Isotropic ? 1 : n_;
    const std::uint64_t P = L.points();
    sigmaT_.resize(P);
    for (int k = 0; k < L.size[2]; ++k)
        for (int j = 0; j < L.size[1]; ++j)
            for (int i = 0; i < L.size[0]; ++i)
                sigmaT_[(std::size_t(k) * L.size[1] + j) * L.size[0] + i] =
                    float(sigma * density.at(toVec3(L.point(i, j, k))));
    values_.assign(P * k_ * 4, 0.0f);
    for (std::uint64_t p = 0; p < P; ++p) values_[p * k_ * 4 + 3] = sigmaT_[p];
}

void MediumRenderer::setLighting(const SHCoefficients& radiance, const Mat3& rotation) {
    SHCoefficients turned = radiance;
    rotateCoefficients(turned, rotation);
    const int n = n_, K = k_;
    std::vector<float> l(std::size_t(n) * 3, 0.0f);
    for (int j = 0; j < n && j < int(turned.rgb.size()); ++j)
        for (int c = 0; c < 3; ++c) l[j * 3 + c] = float(turned.rgb[j][c]);
    const std::uint64_t P = grid_->layout.points();
    const int V = grid_->layout.valuesPerPoint;
    const float* in = grid_->values.data();
    float* out = values_.data();
    tbb::parallel_for(tbb::blocked_range<std::uint64_t>(0, P, 256), [&](const tbb::blocked_range<std::uint64_t>& r) {
        for (std::uint64_t p = r.begin(); p < r.end(); ++p) {
            const float* t = in + p * V;
            float* o = out + p * K * 4;
            for (int i = 0; i < K; ++i) {
                float s[3] = {0, 0, 0};
                const float* row = t + std::size_t(i) * n;  // iso: the vector; hg: row i of M'_p
                for (int j = 0; j < n; ++j)
                    for (int c = 0; c < 3; ++c) s[c] += row[j] * l[j * 3 + c];
                for (int c = 0; c < 3; ++c) o[4 * i + c] = float(albedo_) * s[c];
            }
        }
    });
}

namespace {

struct Corners {
    std::size_t base;       // float index of corner (0,0,0), entry 0
    std::size_t off[3];     // float offsets to the +1 corner along each axis (0 at the last point)
    float f[3];             // fractions
};

// The trilinear corners of index-space point g (clamped to the box of points).
inline Corners corners(const float g[3], const int size[3], const std::size_t stride[3]) {
    Corners c;
    c.base = 0;
    for (int a = 0; a < 3; ++a) {
        const float x = std::clamp(g[a], 0.0f, float(size[a] - 1));
        int i0 = int(x);
        if (i0 >= size[a] - 1) i0 = size[a] - 1, c.off[a] = 0, c.f[a] = 0;
        else c.off[a] = stride[a], c.f[a] = x - float(i0);
        c.base += std::size_t(i0) * stride[a];
    }
    return c;
}

inline __m128 trilinear(const float* v, const Corners& c, std::size_t entry) {
    const float* p = v + c.base + 4 * entry;
    const std::size_t ox = c.off[0], oy = c.off[1], oz = c.off[2];
    const __m128 fx = _mm_set1_ps(c.f[0]), fy = _mm_set1_ps(c.f[1]), fz = _mm_set1_ps(c.f[2]);
    const auto lerp = [](__m128 a, __m128 b, __m128 f) { return _mm_add_ps(a, _mm_mul_ps(f, _mm_sub_ps(b, a))); };
    const __m128 x00 = lerp(_mm_loadu_ps(p), _mm_loadu_ps(p + ox), fx);
    const __m128 x10 = lerp(_mm_loadu_ps(p + oy), _mm_loadu_ps(p + oy + ox), fx);
    const __m128 x01 = lerp(_mm_loadu_ps(p + oz), _mm_loadu_ps(p + oz + ox), fx);
    const __m128 x11 = lerp(_mm_loadu_ps(p + oz + oy), _mm_loadu_ps(p + oz + oy + ox), fx);
    return lerp(lerp(x00, x10, fy), lerp(x01, x11, fy), fz);
}

}  // namespace

void MediumRenderer::composite(const Camera& cam, Image& image) const {
    const VolumeLayout& L = grid_->layout;
    const int W = image.width, H = image.height, K = k_, n = n_, lmax = L.lmax;
    const bool hg = phase_.kind == PhaseKind::HenyeyGreenstein;
    Mat4 inv;
    if (!inverse(cam.view, inv)) throw Error("", "singular camera matrix");
    const double aspect = double(W) / H, tanY = std::tan(cam.yfov / 2);
    double cell[3], minCell = INFINITY;
    int size[3];
    std::size_t stride[3];
    for (int a = 0; a < 3; ++a) {
        size[a] = L.size[a];
        cell[a] = (double(L.boundsMax[a]) - L.boundsMin[a]) / L.size[a];
        minCell = std::min(minCell, cell[a]);
    }
    stride[0] = std::size_t(4) * K, stride[1] = stride[0] * size[0], stride[2] = stride[1] * size[1];
    const float* v = values_.data();
    tbb::parallel_for(tbb::blocked_range<int>(0, H, 1), [&](const tbb::blocked_range<int>& rows) {
        std::vector<double> y(n);
        __m128 acc[shCount(kMaxVolumeLmax)];  // K ≤ n ≤ 25
        for (int py = rows.begin(); py < rows.end(); ++py)
            for (int px = 0; px < W; ++px) {
                const double sx = 2 * (px + 0.5) / W - 1, sy = 1 - 2 * (py + 0.5) / H;
                double oc[3] = {0, 0, 0}, dc[3];
                if (cam.orthographic) {
                    oc[0] = sx * cam.ymag * aspect, oc[1] = sy * cam.ymag;
                    dc[0] = 0, dc[1] = 0, dc[2] = -1;
                } else {
                    dc[0] = sx * tanY * aspect, dc[1] = sy * tanY, dc[2] = -1;
                }
                Vec3 o, d;
                for (int a = 0; a < 3; ++a) {
                    o[a] = inv[a][0] * oc[0] + inv[a][1] * oc[1] + inv[a][2] * oc[2] + inv[a][3];
                    d[a] = inv[a][0] * dc[0] + inv[a][1] * dc[1] + inv[a][2] * dc[2];
                }
                d = normalized(d);
                double t0, t1;
                if (!clipRayToBox(o, d, L.boundsMin, L.boundsMax, INFINITY, t0, t1)) continue;
                const double span = t1 - t0;
                const double steps = std::ceil(span / (kMediumStepCells * minCell));
                const double h = span / steps;
                // Index space: g(t) = og + t dg.
                float og[3], dg[3];
                for (int a = 0; a < 3; ++a) {
                    og[a] = float((o[a] + d[a] * (t0 + 0.5 * h) - L.boundsMin[a]) / cell[a] - 0.5);
                    dg[a] = float(d[a] * h / cell[a]);
                }
                for (int e = 0; e < K; ++e) acc[e] = _mm_setzero_ps();
                float T = 1;
                const float hf = float(h);
                for (int k = 0; k < int(steps); ++k) {
                    const float g[3] = {og[0] + float(k) * dg[0], og[1] + float(k) * dg[1], og[2] + float(k) * dg[2]};
                    const Corners c = corners(g, size, stride);
                    const __m128 s0 = trilinear(v, c, 0);
                    const float sigma = _mm_cvtss_f32(_mm_shuffle_ps(s0, s0, 3));
                    if (!(sigma > 0)) continue;
                    const float ext = std::exp(-sigma * hf);
                    const __m128 w = _mm_set1_ps(T * (1 - ext));
                    acc[0] = _mm_add_ps(acc[0], _mm_mul_ps(w, s0));
                    for (int e = 1; e < K; ++e) acc[e] = _mm_add_ps(acc[e], _mm_mul_ps(w, trilinear(v, c, e)));
                    T *= ext;
                    if (T < float(kMediumMinTransmittance)) break;
                }
                float rgb[3];
                if (hg) {
                    evalSH(lmax, d[0], d[1], d[2], y);
                    double s[3] = {0, 0, 0};
                    for (int e = 0; e < K; ++e) {
                        alignas(16) float a[4];
                        _mm_store_ps(a, acc[e]);
                        for (int ch = 0; ch < 3; ++ch) s[ch] += y[e] * a[ch];
                    }
                    for (int ch = 0; ch < 3; ++ch) rgb[ch] = float(s[ch]);
                } else {
                    alignas(16) float a[4];
                    _mm_store_ps(a, acc[0]);
                    for (int ch = 0; ch < 3; ++ch) rgb[ch] = a[ch];
                }
                float* out = &image.rgba[(std::size_t(py) * W + px) * 4];
                for (int ch = 0; ch < 3; ++ch) out[ch] = rgb[ch] + T * out[ch];
                out[3] = 1 - T + T * out[3];
            }
    });
}

MediumRenderer loadMedium(const std::string& path, std::vector<std::string>* files, double albedo) {
    auto grid = std::make_shared<VolumeGridData>(readVolumeGrid(path));
    const nlohmann::json& h = grid->header;
    if (!h.contains("medium") || !h["medium"].is_object())
        throw Error(path, "is a scene's grid (no \"medium\" entry); evaluate --grid lights a mesh by it");
    const nlohmann::json& m = h["medium"];
    std::string densityPath;
    Phase phase;
    double sigma = 0;
    std::array<int, 3> size{};
    Float3 lo{}, hi{};
    try {
        densityPath = (std::filesystem::path(path).parent_path() / m.at("density").get<std::string>()).string();
        phase = parsePhase(m.at("phase").get<std::string>());
        sigma = m.at("sigma").get<double>();
        for (int a = 0; a < 3; ++a) {
            size[a] = m.at("densityGrid").at(a).get<int>();
            lo[a] = m.at("densityBoundsMin").at(a).get<float>();
            hi[a] = m.at("densityBoundsMax").at(a).get<float>();
        }
    } catch (const nlohmann::json::exception& e) {
        throw Error(path, std::string("malformed \"medium\" entry: ") + e.what());
    } catch (const Error& e) {
        throw Error(path, "\"medium\".phase " + e.cause());
    }
    if (!(sigma >= 0) || !std::isfinite(sigma)) throw Error(path, "\"medium\".sigma is not a finite value >= 0");
    const DensityGrid density = std::filesystem::path(densityPath).extension() == ".vdb"
                                    ? readVdbDensity(densityPath)
                                    : readRawDensity(densityPath, size, lo, hi);
    if (files) {
        files->push_back(path);
        files->push_back((std::filesystem::path(path).parent_path() / h["data"]["uri"].get<std::string>()).string());
        files->push_back(densityPath);
    }
    try {
        return MediumRenderer(std::move(grid), density, sigma, phase, albedo);
    } catch (const Error& e) {
        throw Error(path, e.cause());
    }
}

}  // namespace shbake
