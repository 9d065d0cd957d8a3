// Renderer (render_impl.h): the per-vertex PRT sum of every frame, on the
// CPU for all pipelines (render_impl.h's kVertexBlock says why).
#include <algorithm>

#include <tbb/parallel_for.h>

#include "render/render_impl.h"
#include "shbake/core/sh.h"

namespace shbake {

void Renderer::Impl::vertexRadiance(const SHCoefficients& sh) {
    radianceScratch.resize(std::size_t(totalVertices) * 4);
    for (std::size_t k = 0; k < prims.size(); ++k) {
        const Prim& q = prims[k];
        if (q.shading != Shading::Prt) continue;
        if (glossy[k]) {
            glossyVertexRadiance(*glossy[k], sh, eye, &radianceScratch[std::size_t(q.vertexBase) * 4]);
            continue;
        }
        if (texels[k]) continue;  // resolved per pixel (render_texel.cpp)
        if (!vertexRadianceGiven.empty()) {  // setVertexRadiance's
            std::copy_n(&vertexRadianceGiven[std::size_t(q.vertexBase) * 4], std::size_t(q.vertexCount) * 4,
                        &radianceScratch[std::size_t(q.vertexBase) * 4]);
            continue;
        }
        const std::size_t nv = std::size_t(q.vertexCount), n = std::size_t(q.coeffs);
        const std::size_t used = std::min<std::size_t>(n, shCount(sh.lmax));
        std::vector<float> L(3 * used);
        for (std::size_t i = 0; i < used; ++i)
            for (int c = 0; c < 3; ++c) L[c * used + i] = float(sh.rgb[i][c]);
        const float* tt = transposed[k].data();
        float* dst = &radianceScratch[std::size_t(q.vertexBase) * 4];
        const int channels = q.channels;
        tbb::parallel_for(std::size_t(0), (nv + kVertexBlock - 1) / kVertexBlock, [&](std::size_t block) {
            const std::size_t v0 = block * kVertexBlock, count = std::min(kVertexBlock, nv - v0);
            float acc[3][kVertexBlock];
            for (int c = 0; c < 3; ++c)
                for (std::size_t v = 0; v < count; ++v) acc[c][v] = 0.0f;
            for (std::size_t i = 0; i < used; ++i) {
                // Monochrome transfer: one row for the three channels, read once.
                const float* row[3];
                for (int c = 0; c < 3; ++c) row[c] = tt + ((channels == 1 ? 0 : c) * n + i) * nv + v0;
                const float l0 = L[i], l1 = L[used + i], l2 = L[2 * used + i];
                for (std::size_t v = 0; v < count; ++v) {
                    acc[0][v] += l0 * row[0][v];
                    acc[1][v] += l1 * row[1][v];
                    acc[2][v] += l2 * row[2][v];
                }
            }
            for (std::size_t v = 0; v < count; ++v)
                for (int c = 0; c < 3; ++c) dst[4 * (v0 + v) + c] = acc[c][v];
        });
    }
}

// t_v of this frame into the radiance buffer (PRT primitives only).
void Renderer::Impl::uploadVertexRadiance(const SHCoefficients& sh) {
    if (std::none_of(prims.begin(), prims.end(), [](const Prim& q) { return q.shading == Shading::Prt; })) return;
    vertexRadiance(sh);
    glNamedBufferSubData(radianceBuffer, 0, GLsizeiptr(radianceScratch.size() * sizeof(float)), radianceScratch.data());
}

}  // namespace shbake
