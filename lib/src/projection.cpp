#include "shbake/projection.h"

#include <cmath>
#include <numbers>

#include <memory>

#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>

#include "shbake/rotation.h"
#include "shbake/sh.h"

namespace shbake {

namespace {

// The probe's own frame has its polar axis along world +Y: with local
// direction (x', y', z') = (sinθ cosφ', sinθ sinφ', cosθ) and φ' = −φ,
// the lat-long direction of SPEC §2 is world = M · local with
// M = [[−1,0,0],[0,0,1],[0,1,0]], a proper rotation (det +1).
const Mat3 kProbeToWorld{{{-1, 0, 0}, {0, 0, 1}, {0, 1, 0}}};

}  // namespace

SHCoefficients projectProbe(ProbeReader& probe, const ProjectionOptions& options) {
    const ProbeHeader& h = probe.header();
    const int lmax = options.lmax, w = h.width, height = h.height, nm = lmax + 1;

    // cos(mφ'_c), sin(mφ'_c) per column c, m contiguous (the inner loop).
    std::vector<double> cosTable(std::size_t(w) * nm), sinTable(std::size_t(w) * nm);
    for (int c = 0; c < w; ++c) {
        const double phi = -2 * std::numbers::pi * (c + 0.5) / w;
        for (int m = 0; m < nm; ++m) {
            cosTable[std::size_t(c) * nm + m] = std::cos(m * phi);
            sinTable[std::size_t(c) * nm + m] = std::sin(m * phi);
        }
    }

    std::vector<double> local(std::size_t(shCount(lmax)) * 3, 0.0);
    std::vector<double> q(legendreCount(lmax));
    // Fourier sums of one row: [m][channel] for cos, then for sin.
    const std::size_t rowSums = std::size_t(nm) * 3 * 2;

    // A three-stage pipeline so that decoding the next block overlaps the
    // arithmetic on this one: read (serial, in order) → per-row Fourier sums
    // (parallel) → combine rows into the coefficients (serial, in order, so
    // the result does not depend on the thread count).
    struct Block {
        int y0 = 0, rows = 0;
        std::vector<float> rgb;
        std::vector<double> fourier;
    };
    const int chunk = probe.rowsPerBlock();
    // About 2^19 pixels a block (~6 MiB of RGB floats), whole file chunks.
    const int block = std::max(chunk, (1 << 19) / std::max(1, w) / chunk * chunk);
    int nextRow = 0;
    tbb::parallel_pipeline(
        3,
        tbb::make_filter<void, std::shared_ptr<Block>>(tbb::filter_mode::serial_in_order,
            [&](tbb::flow_control& fc) -> std::shared_ptr<Block> {
                if (nextRow >= height) {
                    fc.stop();
                    return nullptr;
                }
                auto b = std::make_shared<Block>();
                b->y0 = nextRow;
                b->rows = std::min(block, height - nextRow);
                probe.readRows(b->y0, b->rows, b->rgb);
                nextRow += b->rows;
                return b;
            }) &
        tbb::make_filter<std::shared_ptr<Block>, std::shared_ptr<Block>>(tbb::filter_mode::parallel,
            [&](std::shared_ptr<Block> b) {
                b->fourier.assign(rowSums * b->rows, 0.0);
                tbb::parallel_for(0, b->rows, [&](int r) {
                    double* fc = &b->fourier[rowSums * r];
                    double* fs = fc + std::size_t(nm) * 3;
                    const float* px = &b->rgb[std::size_t(r) * w * 3];
                    for (int c = 0; c < w; ++c) {
                        const double v[3] = {px[3 * c], px[3 * c + 1], px[3 * c + 2]};
                        const double* ct = &cosTable[std::size_t(c) * nm];
                        const double* st = &sinTable[std::size_t(c) * nm];
                        for (int m = 0; m < nm; ++m)
                            for (int ch = 0; ch < 3; ++ch) {
                                fc[m * 3 + ch] += v[ch] * ct[m];
                                fs[m * 3 + ch] += v[ch] * st[m];
                            }
                    }
                });
                b->rgb = {};
                return b;
            }) &
        tbb::make_filter<std::shared_ptr<Block>, void>(tbb::filter_mode::serial_in_order, [&](std::shared_ptr<Block> b) {
            for (int r = 0; r < b->rows; ++r) {
                const int row = b->y0 + r;
                const double theta = std::numbers::pi * (row + 0.5) / height;
                const double z = std::cos(theta), s = std::sin(theta);
                const double weight = latlongSolidAngle(row, w, height);
                evalLegendreQ(lmax, z, q);
                const double* fc = &b->fourier[rowSums * r];
                const double* fs = fc + std::size_t(nm) * 3;
                double sm = 1;  // sin^m θ
                for (int m = 0; m <= lmax; ++m) {
                    if (m > 0) sm *= s;
                    for (int l = m; l <= lmax; ++l) {
                        const double k = weight * q[legendreIndex(l, m)] * (m == 0 ? 1.0 : std::numbers::sqrt2 * sm);
                        for (int ch = 0; ch < 3; ++ch) {
                            local[shIndex(l, m) * 3 + ch] += k * fc[m * 3 + ch];
                            if (m > 0) local[shIndex(l, -m) * 3 + ch] += k * fs[m * 3 + ch];
                        }
                    }
                }
            }
        }));

    SHRotation(multiply(rotationY(options.rotateYDegrees), kProbeToWorld), lmax).apply(local, 3);

    SHCoefficients sh;
    sh.lmax = lmax;
    sh.quantity = Quantity::Radiance;
    sh.rotateYDegrees = options.rotateYDegrees;
    sh.rgb.resize(shCount(lmax));
    for (int i = 0; i < shCount(lmax); ++i) sh.rgb[i] = {local[i * 3], local[i * 3 + 1], local[i * 3 + 2]};
    sh.source = SourceProbe{h.path, h.width, h.height, layoutName(h.layout), h.colorspace, probe.stats()};
    return sh;
}

}  // namespace shbake
