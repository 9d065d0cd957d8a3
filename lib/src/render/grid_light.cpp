// A mesh lit per vertex by a scene's transfer grid (grid_light.h).
#include "shbake/render/grid_light.h"

#include <algorithm>

#include <tbb/parallel_for.h>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"
#include "shbake/transfer/transfer.h"

namespace shbake {

void addUnshadowedTransfer(RenderScene& rs, int lmax) {
    if (rs.transfer.empty()) rs.transfer.resize(rs.scene.primitives.size());
    for (std::size_t k = 0; k < rs.scene.primitives.size(); ++k) {
        PrimitiveTransfer& t = rs.transfer[k];
        if (t.present()) continue;
        SampleSet samples;
        samples.normals = rs.scene.primitives[k].normals;
        samples.positions = rs.scene.primitives[k].positions;
        TransferResult r = unshadowedTransfer(samples, lmax);
        t.lmax = lmax;
        t.channels = 1;
        t.mode = transferModeName(TransferMode::Unshadowed);
        t.coeffs = std::move(r.values);
    }
}

GridVertexLight gridVertexLight(const VolumeGridData& grid, const RenderScene& rs, const Float3& offset) {
    const VolumeLayout& layout = grid.layout;
    const int n = shCount(layout.lmax), V = layout.valuesPerPoint, nn = n * n;
    if (V != nn && V != 3 * nn) throw Error("", "the grid holds vectors, not incident radiance matrices");
    GridVertexLight g;
    g.n = n;
    for (const ScenePrimitive& p : rs.scene.primitives) g.vertices += p.positions.size();
    g.z.assign(g.vertices * 3 * n, 0.0f);
    std::size_t base = 0;
    for (std::size_t k = 0; k < rs.scene.primitives.size(); ++k) {
        const ScenePrimitive& p = rs.scene.primitives[k];
        const std::size_t nv = p.positions.size();
        const PrimitiveTransfer* t = k < rs.transfer.size() ? &rs.transfer[k] : nullptr;
        if (t && t->present() && !t->glossy && !t->texels) {
            const int nt = shCount(t->lmax), used = std::min(nt, n), channels = t->channels;
            tbb::parallel_for(std::size_t(0), nv, [&](std::size_t v) {
                Float3 q;
                for (int a = 0; a < 3; ++a) q[a] = p.positions[v][a] + offset[a];
                const VolumeGridWeights w = volumeGridWeights(grid, q);
                std::vector<double> acc(n);
                for (int c = 0; c < 3; ++c) {
                    const float* T = &t->coeffs[(v * channels + (channels == 1 ? 0 : c)) * nt];
                    std::fill(acc.begin(), acc.end(), 0.0);
                    for (int corner = 0; corner < w.count; ++corner) {
                        const float* M = &grid.values[w.index[corner] * V + (V == nn ? 0 : c * nn)];
                        for (int i = 0; i < used; ++i) {
                            const double wt = w.weight[corner] * T[i];
                            for (int j = 0; j < n; ++j) acc[j] += wt * M[i * n + j];
                        }
                    }
                    for (int j = 0; j < n; ++j) g.z[((base + v) * 3 + c) * n + j] = float(acc[j]);
                }
            });
        }
        for (std::size_t v = 0; v < nv; ++v)
            for (int a = 0; a < 3; ++a) {
                const float x = p.positions[v][a] + offset[a];
                if (x < layout.boundsMin[a] || x > layout.boundsMax[a]) {
                    ++g.outside;
                    break;
                }
            }
        base += nv;
    }
    return g;
}

std::vector<float> gridVertexRadiance(const GridVertexLight& g, const SHCoefficients& light, const Mat3& rotation) {
    SHCoefficients turned = light;
    rotateCoefficients(turned, rotation);
    const int n = g.n;
    std::vector<float> L(3 * std::size_t(n), 0.0f);  // L[c n + j]
    for (int j = 0; j < n && j < int(turned.rgb.size()); ++j)
        for (int c = 0; c < 3; ++c) L[c * n + j] = float(turned.rgb[j][c]);
    std::vector<float> out(g.vertices * 4, 0.0f);
    tbb::parallel_for(std::size_t(0), g.vertices, [&](std::size_t v) {
        for (int c = 0; c < 3; ++c) {
            const float* z = &g.z[(v * 3 + c) * n];
            float s = 0;
            for (int j = 0; j < n; ++j) s += z[j] * L[c * n + j];
            out[v * 4 + c] = s;
        }
    });
    return out;
}

}  // namespace shbake
