// Sample sequences and hemisphere warps: stratification, determinism, the
// cosine-weighted density, and the orthonormal basis.
#include "shbake/sampling.h"

#include <cmath>
#include <set>
#include <vector>

#include <gtest/gtest.h>

using namespace shbake;

// The first 2^k Owen-scrambled Sobol points of any seed form a (0,2)-net:
// every elementary interval of area 2^-k (2^a × 2^(k−a) cells) holds exactly
// one point. Checked for k = 8, every shape a = 0..8, three seeds.
TEST(Sampling, SobolPointsFormA02Net) {
    const int k = 8, n = 1 << k;
    for (std::uint64_t seed : {0ull, 1ull, 0x9e3779b97f4a7c15ull}) {
        std::vector<std::array<double, 2>> p;
        for (int j = 0; j < n; ++j) p.push_back(samplePoint2D(Sequence::Sobol, seed, std::uint32_t(j)));
        for (int a = 0; a <= k; ++a) {
            std::set<std::pair<int, int>> cells;
            for (const auto& q : p) cells.insert({int(q[0] * (1 << a)), int(q[1] * (1 << (k - a)))});
            EXPECT_EQ(int(cells.size()), n) << "seed " << seed << ", " << (1 << a) << "x" << (1 << (k - a)) << " cells";
        }
    }
}

// Point j of a seed is a pure function of (seed, j): the basis of thread and
// shard independence. Different seeds give different points.
TEST(Sampling, PointsArePureFunctionsOfSeedAndIndex) {
    for (Sequence s : {Sequence::Sobol, Sequence::Random}) {
        for (std::uint32_t j : {0u, 1u, 77u, 1000000u}) {
            EXPECT_EQ(samplePoint2D(s, 42, j), samplePoint2D(s, 42, j));
            EXPECT_NE(samplePoint2D(s, 42, j), samplePoint2D(s, 43, j));
        }
        for (std::uint32_t j = 0; j < 1000; ++j) {
            const auto p = samplePoint2D(s, hashSeed(7, j), j);
            EXPECT_GE(p[0], 0.0);
            EXPECT_LT(p[0], 1.0);
            EXPECT_GE(p[1], 0.0);
            EXPECT_LT(p[1], 1.0);
        }
    }
    EXPECT_NE(hashSeed(0, 0), hashSeed(0, 1));
    EXPECT_NE(hashSeed(0, 1), hashSeed(1, 0));
}

// Cosine-weighted directions: unit length, upper hemisphere, E[cos θ] = 2/3
// and E[cos² θ] = 1/2 under pdf cos θ/π. With 4096 Sobol points the
// quadrature error of these smooth moments is below 1e-3.
TEST(Sampling, CosineHemisphereMoments) {
    double m1 = 0, m2 = 0, mx = 0;
    const int n = 4096;
    for (int j = 0; j < n; ++j) {
        const auto u = samplePoint2D(Sequence::Sobol, 5, std::uint32_t(j));
        const auto d = squareToCosineHemisphere(u[0], u[1]);
        EXPECT_NEAR(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], 1.0, 1e-12);
        EXPECT_GE(d[2], 0.0);
        m1 += d[2], m2 += d[2] * d[2], mx += d[0];
    }
    EXPECT_NEAR(m1 / n, 2.0 / 3.0, 1e-3);
    EXPECT_NEAR(m2 / n, 0.5, 1e-3);
    EXPECT_NEAR(mx / n, 0.0, 1e-3);
    EXPECT_NEAR(cosineHemispherePdf(1.0), 1 / 3.14159265358979, 1e-12);
}

// The concentric map sends the square's boundary to the circle and its
// centre to the centre.
TEST(Sampling, ConcentricDiskBoundary) {
    const auto c = squareToConcentricDisk(0.5, 0.5);
    EXPECT_EQ(c[0], 0.0);
    EXPECT_EQ(c[1], 0.0);
    for (double t : {0.0, 0.1, 0.5, 0.9, 1.0}) {
        for (auto q : {std::array<double, 2>{t, 0}, {t, 1}, {0, t}, {1, t}}) {
            const auto d = squareToConcentricDisk(q[0], q[1]);
            EXPECT_NEAR(d[0] * d[0] + d[1] * d[1], 1.0, 1e-12) << q[0] << ", " << q[1];
        }
    }
}

// (t, b, n) is orthonormal and right-handed, including n = ±z.
TEST(Sampling, OrthonormalBasis) {
    const std::vector<std::array<double, 3>> normals = {
        {0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {0, 1, 0}, {0.6, 0, -0.8}, {0.48, 0.6, 0.64}, {0, 1e-9, -1}};
    for (auto n : normals) {
        const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (double& c : n) c /= len;
        std::array<double, 3> t, b;
        orthonormalBasis(n, t, b);
        auto dot = [](const std::array<double, 3>& x, const std::array<double, 3>& y) {
            return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
        };
        EXPECT_NEAR(dot(t, t), 1, 1e-12);
        EXPECT_NEAR(dot(b, b), 1, 1e-12);
        EXPECT_NEAR(dot(t, b), 0, 1e-12);
        EXPECT_NEAR(dot(t, n), 0, 1e-12);
        EXPECT_NEAR(dot(b, n), 0, 1e-12);
        const std::array<double, 3> c{t[1] * b[2] - t[2] * b[1], t[2] * b[0] - t[0] * b[2], t[0] * b[1] - t[1] * b[0]};
        EXPECT_NEAR(dot(c, n), 1, 1e-12);
    }
}
