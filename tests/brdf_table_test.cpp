// Tests of the roughness table (brdf_table.h): the spline's weights against
// closed forms, and the interpolated lobe matrix against brdfMatrix at a
// roughness between nodes, with nearest-node lookup as the negative control.
#include <cmath>

#include <gtest/gtest.h>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"
#include "shbake/transfer/brdf.h"
#include "shbake/transfer/brdf_table.h"

namespace shbake {
namespace {

double apply(const RoughnessWeights& w, double (*f)(double)) {
    double s = 0;
    for (int q = 0; q < w.count; ++q) s += w.weight[q] * f(roughnessNode(w.node[q]));
    return s;
}

// Catmull–Rom reproduces polynomials up to degree 2 on interior intervals
// (cubics only with exact derivatives), and with linearly extrapolated end
// neighbours linear functions on every interval; at a node it is that node.
TEST(RoughnessWeights, ReproduceLinesEverywhereAndQuadraticsInside) {
    for (int i = 0; i < kRoughnessNodes; ++i) {
        const RoughnessWeights w = roughnessWeights(roughnessNode(i));
        ASSERT_EQ(w.count, 1);
        EXPECT_EQ(w.node[0], i);
        EXPECT_EQ(w.weight[0], 1.0);
    }
    for (double r = 0.003; r < 1; r += 0.0137) {
        const RoughnessWeights w = roughnessWeights(r);
        double sum = 0;
        for (int q = 0; q < w.count; ++q) sum += w.weight[q];
        EXPECT_NEAR(sum, 1, 1e-14) << r;  // partition of unity, to rounding
        EXPECT_NEAR(apply(w, [](double x) { return 3 * x - 1; }), 3 * r - 1, 1e-14) << r;
        const double h = 1.0 / (kRoughnessNodes - 1);
        if (r > h && r < 1 - h) {
            EXPECT_NEAR(apply(w, [](double x) { return x * x; }), r * r, 1e-14) << r;
        }
    }
    EXPECT_EQ(roughnessWeights(-1).node[0], 0);  // clamped
    EXPECT_EQ(roughnessWeights(7).node[0], kRoughnessNodes - 1);
    EXPECT_EQ(nearestRoughnessNode(0.52).node[0], 8);
}

// The GGX lobe with Fresnel s (the worse of the two GGX lobes, brdf_table.h)
// at the midpoint of nodes 8 and 9 (roughness 0.53125), lmax 4: the table
// built at the four nodes the spline needs, the exact matrix from brdfMatrix.
// Bound 0.1%: Catmull–Rom measured 0.028% here (its worst over every
// interval of both GGX lobes is 0.67%, at the ends: brdf_table.h); linear
// interpolation between nodes 8 and 9 (1.2%) and the nearest node (14%)
// are the negative controls that must fail it.
TEST(BrdfRoughnessTable, InterpolationAtAMidNodeIsWithinTheBoundAndNearestIsNot) {
    const int lmax = 4;
    const std::vector<BrdfLobe> lobes = brdfLobes(parseBrdf("material"), 0.5);
    ASSERT_EQ(lobes[2].fresnel, LobeFresnel::Schlick);
    const std::vector<BrdfLobe> ggx{lobes[2]};
    const double r = (roughnessNode(8) + roughnessNode(9)) / 2;
    const RoughnessWeights w = roughnessWeights(r), near = nearestRoughnessNode(r);
    std::vector<char> needed(kRoughnessNodes, 0);
    for (int q = 0; q < w.count; ++q) needed[w.node[q]] = 1;
    ASSERT_EQ(w.count, 4);
    const BrdfRoughnessTable table(ggx, lmax, needed);
    BrdfLobe exactLobe = ggx[0];
    exactLobe.alpha = r * r;
    const std::vector<double> exact = brdfMatrix(exactLobe, lmax);
    const double e = lobeMatrixError(table.interpolate(0, w), exact, lmax);
    const double en = lobeMatrixError(table.interpolate(0, near), exact, lmax);
    const double el = lobeMatrixError(table.interpolate(0, RoughnessWeights{2, {8, 9}, {0.5, 0.5}}), exact, lmax);
    std::printf("roughness %.5f: Catmull-Rom error %.4f%%, linear %.3f%%, nearest node %.3f%%\n", r, 100 * e, 100 * el, 100 * en);
    EXPECT_LT(e, 0.001);
    EXPECT_GT(el, 0.001);  // negative controls: linear interpolation and
    EXPECT_GT(en, 0.001);  // nearest-node lookup fail the bound
    // A node that was not built is refused, not read as zeros.
    EXPECT_THROW(table.interpolate(0, roughnessWeights(0.1)), Error);
    EXPECT_TRUE(table.matrix(0, 0).empty());
}

// lobeMatrixError is relative over the hemisphere: a matrix scaled by
// (1 + ε) is ε off, whatever it is; a zero reference with a nonzero matrix
// is infinitely off.
TEST(LobeMatrixError, IsTheRelativeHemisphereNorm) {
    const int lmax = 2, n = shCount(lmax);
    std::vector<double> B(n * n);
    for (int e = 0; e < n * n; ++e) B[e] = std::sin(1.3 * e + 0.2);
    std::vector<double> A = B;
    for (double& x : A) x *= 1.03;
    EXPECT_NEAR(lobeMatrixError(A, B, lmax), 0.03, 1e-12);  // exact quadrature: rounding only
    EXPECT_EQ(lobeMatrixError(B, B, lmax), 0.0);
    EXPECT_TRUE(std::isinf(lobeMatrixError(B, std::vector<double>(n * n, 0.0), lmax)));
}

}  // namespace
}  // namespace shbake
