// Sample sequences and hemisphere warps: stratification, determinism, the
// cosine-weighted density, and the orthonormal basis.
#include "shbake/core/sampling.h"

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

// The points as the first implementation (one point a call, dimension 1 by
// its direction-number loop, commit 9efe36c) printed them, exactly (%a):
// bakes keep their values whatever the sample code's speed-ups.
TEST(Sampling, PointsKeepTheirValues) {
    struct Pinned {
        int sequence, seedIndex;
        std::uint32_t j;
        double u, v;
    };
    const Pinned pinned[] = {
        {0, 0, 0, 0x1.8e7d295p-2, 0x1.d1cebf9ap-1},       {0, 0, 1, 0x1.3bf33e62p-1, 0x1.52301f2p-3},
        {0, 0, 255, 0x1.5737d8ep-3, 0x1.46285af8p-1},     {0, 0, 100000, 0x1.7f91228p-4, 0x1.da4aff84p-1},
        {0, 1, 0, 0x1.83aa0e8p-1, 0x1.74f7ca42p-1},       {0, 1, 1, 0x1.ce08f5b8p-2, 0x1.2eaa4058p-2},
        {0, 1, 255, 0x1.d94d1518p-3, 0x1.2133e528p-3},    {0, 1, 100000, 0x1.78e081ecp-1, 0x1.b35f19d4p-1},
        {0, 2, 0, 0x1.40f07d2ep-1, 0x1.5dad71d4p-1},      {0, 2, 1, 0x1.56bac418p-2, 0x1.6169526p-2},
        {0, 2, 255, 0x1.ad7a25e8p-2, 0x1.e09ae4fp-3},     {0, 2, 100000, 0x1.54b8b46cp-1, 0x1.baa5d09cp-2},
        {1, 0, 0, 0x1.41a71f96p-1, 0x1.560ac214p-2},      {1, 0, 1, 0x1.9b6fdabep-1, 0x1.e51eeb52p-1},
        {1, 0, 255, 0x1.e1deb954p-1, 0x1.c36917b8p-3},    {1, 0, 100000, 0x1.25c970ap-2, 0x1.bedbe1fp-3},
        {1, 1, 0, 0x1.999472e8p-1, 0x1.5d8ea022p-1},      {1, 1, 1, 0x1.b772bec8p-1, 0x1.b4e2e568p-3},
        {1, 1, 255, 0x1.c2c5a72p-4, 0x1.16c128ccp-1},     {1, 1, 100000, 0x1.a05975bap-1, 0x1.9fbce164p-2},
        {1, 2, 0, 0x1.ee558a58p-3, 0x1.f101de78p-2},      {1, 2, 1, 0x1.b2a9b58p-5, 0x1.682e703p-2},
        {1, 2, 255, 0x1.28b5cf6p-5, 0x1.b64cf9ccp-1},     {1, 2, 100000, 0x1.ffa47208p-3, 0x1.42228378p-3},
    };
    for (const Pinned& p : pinned) {
        const auto got = samplePoint2D(Sequence(p.sequence), hashSeed(7, std::uint64_t(p.seedIndex)), p.j);
        EXPECT_EQ(got[0], p.u) << p.sequence << " " << p.seedIndex << " " << p.j;
        EXPECT_EQ(got[1], p.v) << p.sequence << " " << p.seedIndex << " " << p.j;
    }
    // One SeededPoints2D per seed (the interreflection's bounce sequences),
    // asked for the pinned points backwards: the same values.
    for (auto p = std::rbegin(pinned); p != std::rend(pinned); ++p) {
        const SeededPoints2D points(Sequence(p->sequence), hashSeed(7, std::uint64_t(p->seedIndex)));
        points(p->j + 1);  // another point first: a call changes nothing
        EXPECT_EQ(points(p->j), (std::array<double, 2>{p->u, p->v})) << p->sequence << " " << p->seedIndex << " " << p->j;
    }
}

// The batches are the per-point functions, bit for bit, from any first index.
TEST(Sampling, BatchesArePerPointValues) {
    for (Sequence s : {Sequence::Sobol, Sequence::Random})
        for (std::uint32_t first : {0u, 1u, 255u, 4294967000u})
            for (std::uint64_t seed : {std::uint64_t(0), std::uint64_t(99), hashSeed(3, 4)}) {
                const std::uint32_t count = 200;
                std::vector<double> u(count), v(count), x(count), y(count), z(count);
                samplePoints2D(s, seed, first, count, u.data(), v.data());
                cosineHemisphereSamples(s, seed, first, count, x.data(), y.data(), z.data());
                for (std::uint32_t k = 0; k < count; ++k) {
                    const auto p = samplePoint2D(s, seed, first + k);
                    const auto d = squareToCosineHemisphere(p[0], p[1]);
                    ASSERT_EQ(u[k], p[0]) << first << " " << k;
                    ASSERT_EQ(v[k], p[1]) << first << " " << k;
                    ASSERT_EQ(x[k], d[0]) << first << " " << k;
                    ASSERT_EQ(y[k], d[1]) << first << " " << k;
                    ASSERT_EQ(z[k], d[2]) << first << " " << k;
                }
            }
}

// normalFrame: +z goes to the normalised n at any length and at the poles,
// the frame is a rotation, and the twist turns it about n: R(τ) (1, 0, 0) =
// R(0) (cos τ, sin τ, 0). 1e-15: a few roundings of unit-sized products.
TEST(Sampling, NormalFrameTakesZToTheNormal) {
    const std::vector<std::array<double, 3>> normals = {{0, 0, 1},      {0, 0, -1},       {1, 0, 0},  {0, -1, 0},
                                                        {0.6, 0, -0.8}, {0.48, 0.6, 0.64}, {0, 1e-9, -1}, {3e-200, -4e-200, 0},
                                                        {3e200, 4e200, -1e200}};
    const double tau = 0.83;
    for (const auto& n : normals) {
        const double len = std::hypot(n[0], n[1], n[2]);
        const Mat3 r = normalFrame(n, std::cos(tau), std::sin(tau)).matrix(), r0 = normalFrame(n, 1, 0).matrix();
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(r[c][2], n[c] / len, 1e-15) << c;
        const Mat3 rtr = multiply(transpose(r), r);
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) EXPECT_NEAR(rtr[i][j], i == j ? 1.0 : 0.0, 1e-15);
        const Vec3 turned = multiply(r0, Vec3{std::cos(tau), std::sin(tau), 0});
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(r[c][0], turned[c], 1e-15) << c;
        // Right-handed: x × y = z.
        EXPECT_NEAR(r[0][0] * r[1][1] - r[1][0] * r[0][1], r[2][2], 1e-15);
    }
}
