#include "shbake/lighting/projection.h"

#include <cmath>
#include <functional>
#include <memory>
#include <numbers>

#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>

#include "shbake/core/rotation.h"
#include "shbake/core/sh.h"

namespace shbake {

namespace {

// The lat-long probe's own frame has its polar axis along world +Y: with
// local direction (x', y', z') = (sinθ cosφ', sinθ sinφ', cosθ) and φ' = −φ,
// the direction of SPEC §2 is world = M · local with
// M = [[−1,0,0],[0,0,1],[0,1,0]], a proper rotation (det +1).
const Mat3 kLatLongToWorld{{{-1, 0, 0}, {0, 0, 1}, {0, 1, 0}}};

// Streams the probe through three stages so that decoding the next block
// overlaps the arithmetic on this one: read (serial, in order) → `perRow`
// turns each image row into `rowValues` partial sums (parallel) → `combine`
// folds the rows into the result (serial, in row order, so the sums do not
// depend on the thread count).
void streamRows(ProbeReader& probe, std::size_t rowValues,
                const std::function<void(int row, const float* rgb, double* partial)>& perRow,
                const std::function<void(int row, const double* partial)>& combine) {
    struct Block {
        int y0 = 0, rows = 0;
        std::vector<float> rgb;
        std::vector<double> partial;
    };
    const int width = probe.header().width, height = probe.header().height, chunk = probe.rowsPerBlock();
    // About 2^19 pixels a block (~6 MiB of RGB floats), whole file chunks.
    const int block = std::max(chunk, (1 << 19) / std::max(1, width) / chunk * chunk);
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
                b->partial.assign(rowValues * b->rows, 0.0);
                tbb::parallel_for(0, b->rows, [&](int r) {
                    perRow(b->y0 + r, &b->rgb[std::size_t(r) * width * 3], &b->partial[rowValues * r]);
                });
                b->rgb = {};
                return b;
            }) &
        tbb::make_filter<std::shared_ptr<Block>, void>(tbb::filter_mode::serial_in_order, [&](std::shared_ptr<Block> b) {
            for (int r = 0; r < b->rows; ++r) combine(b->y0 + r, &b->partial[rowValues * r]);
        }));
}

// Separable lat-long projection in the probe's frame (projection.h).
std::vector<double> projectLatLong(ProbeReader& probe, int lmax) {
    const int w = probe.header().width, height = probe.header().height, nm = lmax + 1;
    // cos(mφ'_c), sin(mφ'_c) per column c, m contiguous (the inner loop).
    std::vector<double> cosTable(std::size_t(w) * nm), sinTable(std::size_t(w) * nm);
    for (int c = 0; c < w; ++c) {
        const double phi = -2 * std::numbers::pi * (c + 0.5) / w;
        for (int m = 0; m < nm; ++m) {
            cosTable[std::size_t(c) * nm + m] = std::cos(m * phi);
            sinTable[std::size_t(c) * nm + m] = std::sin(m * phi);
        }
    }
    std::vector<double> local(std::size_t(shCount(lmax)) * 3, 0.0), q(legendreCount(lmax));
    // A row's Fourier sums: [m][channel] for cos, then for sin.
    const std::size_t half = std::size_t(nm) * 3;
    streamRows(
        probe, 2 * half,
        [&](int, const float* px, double* fc) {
            double* fs = fc + half;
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
        },
        [&](int row, const double* fc) {
            const double* fs = fc + half;
            const double theta = std::numbers::pi * (row + 0.5) / height;
            const double weight = latlongSolidAngle(row, w, height), s = std::sin(theta);
            evalLegendreQ(lmax, std::cos(theta), q);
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
        });
    return local;
}

// Any other layout: Σ L(d) Y(d) Δω texel by texel, in the world frame.
std::vector<double> projectTexels(ProbeReader& probe, int lmax) {
    const ProbeHeader& h = probe.header();
    const std::size_t n = shCount(lmax);
    std::vector<double> world(n * 3, 0.0);
    streamRows(
        probe, n * 3,
        [&](int row, const float* px, double* sums) {
            std::vector<double> y(n);
            for (int c = 0; c < h.width; ++c) {
                const Texel t = texelGeometry(h.layout, c, row, h.width, h.height);
                if (t.solidAngle == 0) continue;
                evalSH(lmax, t.direction[0], t.direction[1], t.direction[2], y);
                for (std::size_t i = 0; i < n; ++i)
                    for (int ch = 0; ch < 3; ++ch) sums[i * 3 + ch] += y[i] * t.solidAngle * px[3 * c + ch];
            }
        },
        [&](int, const double* sums) {
            for (std::size_t i = 0; i < n * 3; ++i) world[i] += sums[i];
        });
    return world;
}

}  // namespace

SHCoefficients projectProbe(ProbeReader& probe, const ProjectionOptions& options) {
    const ProbeHeader& h = probe.header();
    const int lmax = options.lmax;
    const bool latlong = h.layout == Layout::LatLong;
    std::vector<double> c = latlong ? projectLatLong(probe, lmax) : projectTexels(probe, lmax);
    const Mat3 turn = options.rotation.matrix();
    SHRotation(latlong ? multiply(turn, kLatLongToWorld) : turn, lmax).apply(c, 3);

    SHCoefficients sh;
    sh.lmax = lmax;
    sh.quantity = Quantity::Radiance;
    sh.rotation = turn;
    sh.rgb.resize(shCount(lmax));
    for (int i = 0; i < shCount(lmax); ++i) sh.rgb[i] = {c[i * 3], c[i * 3 + 1], c[i * 3 + 2]};
    sh.source = SourceProbe{h.path, h.width, h.height, layoutName(h.layout), h.colorspace, probe.stats()};
    return sh;
}

}  // namespace shbake
