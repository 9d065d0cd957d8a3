#include "shbake/core/sh.h"

#include <array>
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

using namespace shbake;

namespace {

// Gauss–Legendre nodes/weights on [a, b] by Newton iteration (test-local,
// independent of the library's rotation code).
void gaussLegendre(int n, double a, double b, std::vector<double>& x, std::vector<double>& w) {
    x.resize(n), w.resize(n);
    for (int i = 0; i < n; ++i) {
        double t = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5)), dp = 0;
        for (int it = 0; it < 200; ++it) {
            double p0 = 1, p1 = t;
            for (int k = 2; k <= n; ++k) std::tie(p0, p1) = std::pair(p1, ((2 * k - 1) * t * p1 - (k - 1) * p0) / k);
            dp = n * (t * p1 - p0) / (t * t - 1);
            const double step = p1 / dp;
            t -= step;
            if (std::abs(step) < 1e-16) break;
        }
        x[i] = 0.5 * (b - a) * t + 0.5 * (b + a);
        w[i] = (b - a) / ((1 - t * t) * dp * dp);
    }
}

// max |∫ Y_i Y_j − δ_ij| with a rule exact for degree 2·lmax.
double orthonormalityError(int lmax) {
    std::vector<double> zs, wz;
    gaussLegendre(lmax + 1, -1, 1, zs, wz);
    const int nphi = 2 * lmax + 2, n = shCount(lmax);
    std::vector<double> gram(std::size_t(n) * n, 0.0), y(n);
    for (std::size_t i = 0; i < zs.size(); ++i)
        for (int j = 0; j < nphi; ++j) {
            const double phi = 2 * std::numbers::pi * j / nphi, s = std::sqrt(1 - zs[i] * zs[i]);
            evalSH(lmax, s * std::cos(phi), s * std::sin(phi), zs[i], y);
            const double w = wz[i] * 2 * std::numbers::pi / nphi;
            for (int a = 0; a < n; ++a)
                for (int b = 0; b < n; ++b) gram[a * n + b] += w * y[a] * y[b];
        }
    double worst = 0;
    for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) worst = std::max(worst, std::abs(gram[a * n + b] - (a == b ? 1.0 : 0.0)));
    return worst;
}

}  // namespace

TEST(SH, OrthonormalLmax10) {
    // Exact quadrature: only round-off remains (~1e-15 per term, 10² terms).
    EXPECT_LT(orthonormalityError(10), 1e-12);
}

TEST(SH, OrthonormalLmax30) {
    // Round-off grows with the number of terms and with |Y| ~ √((2l+1)/4π).
    EXPECT_LT(orthonormalityError(30), 1e-10);
}

TEST(SH, ExplicitLowBands) {
    // SPEC §2 / REFERENCE-VALUES constants, exact to double rounding.
    const double k0 = 0.282094791773878, k1 = 0.488602511902920, k2 = 1.092548430592079;
    std::mt19937_64 rng(1);
    std::normal_distribution<double> g;
    for (int t = 0; t < 200; ++t) {
        double x = g(rng), y = g(rng), z = g(rng);
        const double len = std::sqrt(x * x + y * y + z * z);
        x /= len, y /= len, z /= len;
        const auto v = evalSH(2, x, y, z);
        const double expected[9] = {k0,          k1 * y,     k1 * z,
                                    k1 * x,      k2 * x * y, k2 * y * z,
                                    0.946174695757560 * z * z - 0.315391565252520,
                                    k2 * x * z,  0.5 * k2 * (x * x - y * y)};
        // 1e-15 absolute (values ≤ 1.1): the constants above carry 15 digits.
        for (int i = 0; i < 9; ++i) EXPECT_NEAR(v[i], expected[i], 1e-15) << "i " << i << " d " << x << "," << y << "," << z;
    }
}

TEST(SH, PolesAndNonUnitInput) {
    for (double sz : {1.0, -1.0}) {
        const auto v = evalSH(30, 0, 0, sz);
        for (int l = 0; l <= 30; ++l)
            for (int m = -l; m <= l; ++m) {
                const double y = v[shIndex(l, m)];
                ASSERT_TRUE(std::isfinite(y));
                if (m != 0) EXPECT_EQ(y, 0.0) << l << " " << m;  // sin θ = 0 exactly at the poles
                else  // Y_l0(±z) = ±^l √((2l+1)/4π)
                    EXPECT_NEAR(y, std::pow(sz, l) * std::sqrt((2 * l + 1) / (4 * std::numbers::pi)), 1e-13);
            }
    }
    // Scaling the direction changes nothing beyond rounding of the normalisation.
    const auto unit = evalSH(8, 0.6, 0.0, 0.8), scaled = evalSH(8, 6e3, 0.0, 8e3), tiny = evalSH(8, 6e-200, 0, 8e-200);
    for (std::size_t i = 0; i < unit.size(); ++i) {
        EXPECT_NEAR(scaled[i], unit[i], 1e-14);
        EXPECT_NEAR(tiny[i], unit[i], 1e-14);
    }
    // Zero and non-finite vectors: the directional average (Y00, then zeros).
    for (const auto& v : {evalSH(4, 0, 0, 0), evalSH(4, NAN, 0, 1)}) {
        EXPECT_DOUBLE_EQ(v[0], 0.5 / std::sqrt(std::numbers::pi));
        for (std::size_t i = 1; i < v.size(); ++i) EXPECT_EQ(v[i], 0.0);
    }
}

TEST(SH, CosineLobeClosedForms) {
    const double pi = std::numbers::pi;
    const double expected[7] = {pi, 2 * pi / 3, pi / 4, 0, -pi / 24, 0, pi / 64};
    for (int l = 0; l < 7; ++l) EXPECT_NEAR(cosineLobe(l), expected[l], 1e-15) << l;
    for (int l = 3; l <= 63; l += 2) EXPECT_EQ(cosineLobe(l), 0.0);
}

TEST(SH, CosineLobeMatchesQuadratureUpToLmax60) {
    // Â_l = √(4π/(2l+1)) · ∫ max(z, 0) Y_l0 dω = √(4π/(2l+1)) 2π ∫_0^1 z Y_l0(z) dz,
    // integrated exactly by Gauss–Legendre on [0, 1] (degree l+1 polynomial).
    std::vector<double> zs, wz;
    gaussLegendre(40, 0, 1, zs, wz);
    for (int l = 0; l <= 60; ++l) {
        double integral = 0;
        for (std::size_t i = 0; i < zs.size(); ++i) integral += wz[i] * zs[i] * evalSH(l, 0, std::sqrt(1 - zs[i] * zs[i]), zs[i])[shIndex(l, 0)];
        const double fromQuadrature = std::sqrt(4 * std::numbers::pi / (2 * l + 1)) * 2 * std::numbers::pi * integral;
        // Â_l decays like l^{-5/2}; round-off of the 40-node sum is ~1e-15 absolute.
        EXPECT_NEAR(cosineLobe(l), fromQuadrature, 1e-13) << "l " << l;
    }
}

TEST(SH, ClampedCosineProjectionReferenceValues) {
    // REFERENCE-VALUES.md: max(z, 0) projected: √π/2, √(π/3), √(5π)/8; l=4 −0.110778, l=6 0.049927.
    auto zonal = [](int l) { return cosineLobe(l) * std::sqrt((2 * l + 1) / (4 * std::numbers::pi)); };
    EXPECT_NEAR(zonal(0), 0.886227, 5e-7);  // reference printed to 6 decimals
    EXPECT_NEAR(zonal(1), 1.023327, 5e-7);
    EXPECT_NEAR(zonal(2), 0.495416, 5e-7);
    EXPECT_NEAR(zonal(4), -0.110778, 5e-7);
    EXPECT_NEAR(zonal(6), 0.049927, 5e-7);
}

namespace {

// An independent oracle: the textbook form N_lm P_l^m(cos θ) {1, √2 cos mφ,
// √2 sin mφ} with libstdc++'s std::assoc_legendre (no Condon–Shortley phase,
// like shbake's basis), the factorials in long double and φ = atan2(y, x).
double oracleY(int l, int m, double x, double y, double z) {
    const int am = std::abs(m);
    long double ratio = 1;  // (l−|m|)! / (l+|m|)!
    for (int k = l - am + 1; k <= l + am; ++k) ratio /= k;
    const double n = double(std::sqrt((2 * l + 1) / (4 * std::numbers::pi_v<long double>) * ratio));
    const double p = n * std::assoc_legendre(unsigned(l), unsigned(am), z), phi = std::atan2(y, x);
    if (m == 0) return p;
    return std::numbers::sqrt2 * p * (m > 0 ? std::cos(am * phi) : std::sin(am * phi));
}

std::vector<std::array<double, 3>> randomUnitDirections(int count, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g;
    std::vector<std::array<double, 3>> d(count);
    for (auto& v : d) {
        v = {g(rng), g(rng), g(rng)};
        const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        for (double& c : v) c /= len;
    }
    return d;
}

}  // namespace

TEST(SH, MatchesAssocLegendreOracleOnRandomDirections) {
    // lmax 0..8 take the unrolled path, 9..12 the general one: both against
    // the oracle. 1e-13 absolute (|Y| ≤ 1.3 at l ≤ 12): the oracle's own
    // rounding (assoc_legendre's recurrence, cos/sin of mφ) is ~1e-15, the
    // recurrence's error grows ~l·ε.
    const auto dirs = randomUnitDirections(300, 3);
    for (int lmax = 0; lmax <= 12; ++lmax)
        for (const auto& d : dirs) {
            const auto v = evalSH(lmax, d[0], d[1], d[2]);
            for (int l = 0; l <= lmax; ++l)
                for (int m = -l; m <= l; ++m)
                    ASSERT_NEAR(v[shIndex(l, m)], oracleY(l, m, d[0], d[1], d[2]), 1e-13)
                        << "lmax " << lmax << " l " << l << " m " << m << " d " << d[0] << "," << d[1] << "," << d[2];
        }
}

TEST(SH, UnitBatchIsEvalSHForAnyCount) {
    for (int lmax : {0, 1, 2, 4, 7, 8, 9, 12}) {
        const int n = shCount(lmax);
        for (int count : {1, 7, 8, 9, 17, 256}) {
            const auto dirs = randomUnitDirections(count, 100 + count);
            std::vector<double> x(count), y(count), z(count), batch(std::size_t(count) * n), one(n);
            for (int k = 0; k < count; ++k) x[k] = dirs[k][0], y[k] = dirs[k][1], z[k] = dirs[k][2];
            evalSHUnit(lmax, std::size_t(count), x.data(), y.data(), z.data(), batch.data());
            for (int k = 0; k < count; ++k) {
                // Blocks and padding change nothing: a batch of one is the same, bit for bit.
                evalSHUnit(lmax, 1, &x[k], &y[k], &z[k], one.data());
                for (int i = 0; i < n; ++i) ASSERT_EQ(batch[std::size_t(k) * n + i], one[i]) << lmax << " " << count << " " << k << " " << i;
                // evalSH normalises the (already unit) direction again: a few
                // ulp of direction, times |∇Y| ≤ l² max|Y| ≈ 200 at l = 12.
                const auto v = evalSH(lmax, x[k], y[k], z[k]);
                for (int i = 0; i < n; ++i) ASSERT_NEAR(batch[std::size_t(k) * n + i], v[i], 1e-13) << lmax << " " << k << " " << i;
            }
        }
    }
}

namespace {
EulerZYZ eulerOf(double alpha, double beta, double gamma) {
    return {std::cos(alpha), std::sin(alpha), std::cos(beta), std::sin(beta), std::cos(gamma), std::sin(gamma)};
}
}  // namespace

// Rz(α) Ry(β) Rz(γ) moves +z to (cos α sin β, sin α sin β, cos β) and is a
// rotation (orthonormal, determinant +1); 1e-15: a few roundings of
// products of cosines and sines.
TEST(SH, EulerMatrixIsTheZYZRotation) {
    const EulerZYZ e = eulerOf(0.7, 2.1, -1.3);
    const Mat3 r = e.matrix();
    EXPECT_NEAR(r[0][2], std::cos(0.7) * std::sin(2.1), 1e-15);
    EXPECT_NEAR(r[1][2], std::sin(0.7) * std::sin(2.1), 1e-15);
    EXPECT_NEAR(r[2][2], std::cos(2.1), 1e-15);
    const Mat3 rtr = multiply(transpose(r), r);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) EXPECT_NEAR(rtr[i][j], i == j ? 1.0 : 0.0, 1e-15);
    const double det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
                       r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    EXPECT_NEAR(det, 1.0, 1e-15);
}

// The definition, against evalSH of the rotated direction (an independent
// path): D(R) Y(s) = Y(R s), for lmax 0..12, poles (β = 0, π), tiny β and
// random angles. 1e-13 absolute (|Y| ≤ 1.3 at l ≤ 12): two (2l+1)-term
// products with J (itself exact to ~1e-15) and three turns by cos/sin of mθ
// (built by complex multiplication, ~m ulps).
TEST(SH, EulerRotationIsTheBasisOfTheRotatedDirection) {
    std::vector<EulerZYZ> rotations = {eulerOf(0, 0, 0), eulerOf(0.3, 0, 1.1), eulerOf(-2.0, std::numbers::pi, 0.4),
                                       eulerOf(1.0, 1e-9, -0.5), eulerOf(0.5, std::numbers::pi / 2, 0.25)};
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
    for (int k = 0; k < 20; ++k) rotations.push_back(eulerOf(angle(rng), angle(rng), angle(rng)));
    const auto dirs = randomUnitDirections(20, 5);
    for (int lmax = 0; lmax <= 12; ++lmax) {
        const SHEulerRotation rot(lmax);
        std::vector<double> turned(shCount(lmax));
        for (const EulerZYZ& e : rotations) {
            const Mat3 r = e.matrix();
            for (const auto& d : dirs) {
                const std::vector<double> y = evalSH(lmax, d[0], d[1], d[2]);
                rot.apply(e, y.data(), turned.data());
                const Vec3 rd = multiply(r, Vec3{d[0], d[1], d[2]});
                const std::vector<double> expected = evalSH(lmax, rd[0], rd[1], rd[2]);
                for (int i = 0; i < shCount(lmax); ++i) ASSERT_NEAR(turned[i], expected[i], 1e-13) << "lmax " << lmax << " i " << i;
            }
        }
    }
}

// Negative control: the test above tells the order of the three turns
// apart. Swapping α and γ (R = Rz(γ) Ry(β) Rz(α), a different rotation for
// α ≠ γ) misses Y(R s) by far more than its tolerance.
TEST(SH, EulerRotationOrderMatters) {
    const int lmax = 4;
    const SHEulerRotation rot(lmax);
    const EulerZYZ e = eulerOf(0.9, 1.2, -0.4), swapped = eulerOf(-0.4, 1.2, 0.9);
    const Vec3 d{0.48, 0.6, 0.64};
    const std::vector<double> y = evalSH(lmax, d[0], d[1], d[2]);
    std::vector<double> turned(shCount(lmax));
    rot.apply(swapped, y.data(), turned.data());
    const Vec3 rd = multiply(e.matrix(), d);
    const std::vector<double> expected = evalSH(lmax, rd[0], rd[1], rd[2]);
    double worst = 0;
    for (int i = 0; i < shCount(lmax); ++i) worst = std::max(worst, std::abs(turned[i] - expected[i]));
    EXPECT_GT(worst, 0.1);
}
