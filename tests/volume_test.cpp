// Volume transfer (volume.h) against closed forms: a point in the open sees
// the plain lighting, a point under a large horizontal occluder sees only
// the lower hemisphere, a constant medium transmits exp(−σ·t) and its
// single-scattering transfer is the slab's E_2; points inside geometry
// flagged and filled; the neighbour segments; thread invariance; the file
// format round trip and its refusals (volume_format.h); a mesh lit per
// vertex by a grid (grid_light.h).
#include "shbake/transfer/volume.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "shbake/core/error.h"
#include "shbake/core/math.h"
#include "shbake/core/sh.h"
#include "shbake/core/rotation.h"
#include "shbake/lighting/coefficients.h"
#include "shbake/mesh/volume_format.h"
#include "shbake/render/grid_light.h"
#include "test_util.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;

// An axis-aligned box, counter-clockwise seen from outside (outward fronts).
ScenePrimitive box(const Vec3& lo, const Vec3& hi) {
    ScenePrimitive p;
    p.nodeName = "box";
    for (int c = 0; c < 8; ++c)
        p.positions.push_back({float(c & 1 ? hi[0] : lo[0]), float(c & 2 ? hi[1] : lo[1]), float(c & 4 ? hi[2] : lo[2])});
    const Vec3 centre = scale(add(lo, hi), 0.5);
    const int faces[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
    for (const auto& f : faces)
        for (const auto& t : {std::array<int, 3>{f[0], f[1], f[2]}, std::array<int, 3>{f[0], f[2], f[3]}}) {
            const Vec3 a = toVec3(p.positions[t[0]]), b = toVec3(p.positions[t[1]]), c = toVec3(p.positions[t[2]]);
            const Vec3 outward = sub(scale(add(add(a, b), c), 1.0 / 3), centre);
            const bool ccw = dot(cross(sub(b, a), sub(c, a)), outward) > 0;
            p.triangles.insert(p.triangles.end(), {std::uint32_t(t[0]), std::uint32_t(ccw ? t[1] : t[2]),
                                                   std::uint32_t(ccw ? t[2] : t[1])});
        }
    for (std::size_t k = 0; k < p.positions.size(); ++k) p.normals.push_back({0, 1, 0});
    return p;
}

struct Baked {
    Scene scene;
    std::vector<TriangleMeshView> views;
    std::unique_ptr<RayTracer> tracer;
    VolumeResult result;
};

std::unique_ptr<Baked> bake(std::vector<ScenePrimitive> prims, const VolumeSettings& settings) {
    auto b = std::make_unique<Baked>();
    b->scene.primitives = std::move(prims);
    for (const ScenePrimitive& p : b->scene.primitives) b->views.push_back({p.positions, p.triangles});
    b->tracer = std::make_unique<RayTracer>(b->views);
    b->result = computeVolumeTransfer(b->tracer.get(), &b->scene, settings);
    return b;
}

VolumeSettings onePoint(const Vec3& at, int rays, int lmax = 2) {
    VolumeSettings s;
    s.size = {1, 1, 1};
    s.boundsMin = toFloat3(sub(at, {0.5, 0.5, 0.5}));
    s.boundsMax = toFloat3(add(at, {0.5, 0.5, 0.5}));
    s.rays = rays;
    s.lmax = lmax;
    return s;
}

// ∫ Y_i Y_j over the lower hemisphere (y < 0): Gauss–Legendre in y (64
// nodes) times the midpoint rule in φ (256 steps), exact for the degree-4
// polynomials of lmax 2 products.
std::vector<double> lowerHemisphereMatrix(int lmax) {
    const int n = shCount(lmax);
    std::vector<double> x, w, m(std::size_t(n) * n, 0.0), y(n);
    gaussLegendre(64, x, w);
    for (std::size_t a = 0; a < x.size(); ++a) {
        const double yy = -0.5 * (x[a] + 1), r = std::sqrt(1 - yy * yy);  // y in (−1, 0)
        for (int k = 0; k < 256; ++k) {
            const double phi = 2 * kPi * (k + 0.5) / 256;
            evalSH(lmax, r * std::cos(phi), yy, r * std::sin(phi), y);
            const double weight = 0.5 * w[a] * 2 * kPi / 256;
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) m[i * n + j] += weight * y[i] * y[j];
        }
    }
    return m;
}

}  // namespace

// Nothing in the way: no ray hits, so M_p = I exactly and L' = M L = L,
// whatever the sequence.
TEST(VolumeTransfer, PointInTheOpenSeesThePlainLighting) {
    for (Sequence seq : {Sequence::Sobol, Sequence::Random}) {
        VolumeSettings s = onePoint({0, 0, 0}, 64);
        s.sequence = seq;
        const auto b = bake({box({2, -1, -1}, {3, 1, 1})}, s);  // beside the point: some rays hit it
        const int n = shCount(2);
        // With the box in view, M ≠ I: the closed form holds for a point whose rays all escape.
        const auto far = bake({box({1000, 1000, 1000}, {1000.01, 1000.01, 1000.01})}, s);
        EXPECT_EQ(far->result.hits, 0u);
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) EXPECT_EQ(far->result.values[i * n + j], i == j ? 1.0f : 0.0f) << i << "," << j;
        EXPECT_EQ(far->result.flags[0] & kVolumeValid, kVolumeValid);
        // Negative control: with the box in view some rays hit and M is not I.
        EXPECT_GT(b->result.hits, 0u);
        EXPECT_NE(b->result.values[0], 1.0f);
    }
}

// A slab 1 above the point, 2·10^5 wide: the point sees the lower
// hemisphere only, M = ∫_{y<0} Y Yᵀ (e.g. M_00 = 1/2, M_{0,1} = −√3/4).
// 4096 Sobol points over the sphere integrate the horizon's step with a max
// error over the 81 entries of 1.3e-4 (measured; 3.2e-5 at 16384 rays: ~1/N);
// the slab's finite width misses 6.3e-5 sr above the horizon (< 3e-5 in any
// entry). 5e-4: about 4x the measured error.
TEST(VolumeTransfer, PointUnderALargeOccluderSeesTheLowerHemisphere) {
    const auto b = bake({box({-1e5, 1, -1e5}, {1e5, 1.1, 1e5})}, onePoint({0, 0, 0}, 4096));
    const std::vector<double> ref = lowerHemisphereMatrix(2);
    const int n = shCount(2);
    EXPECT_NEAR(ref[0], 0.5, 1e-12);                   // quadrature exact: the reference itself
    EXPECT_NEAR(ref[1], -std::sqrt(3.0) / 4, 1e-12);   // (Y00 Y1-1 = 0.4886 y / (2 sqrt(pi)))
    double worst = 0;
    for (int i = 0; i < n * n; ++i) worst = std::max(worst, std::abs(b->result.values[i] - ref[i]));
    EXPECT_LT(worst, 5e-4);
    // The slab's underside faces the point: it is not inside geometry.
    EXPECT_EQ(b->result.flags[0] & kVolumeValid, kVolumeValid);
    EXPECT_EQ(b->result.invalid, 0u);
    // Negative control: the upper hemisphere's matrix is far from it.
    double upper = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const double up = (i == j ? 1.0 : 0.0) - ref[i * n + j];
            upper = std::max(upper, std::abs(b->result.values[i * n + j] - up));
        }
    EXPECT_GT(upper, 0.4);
}

// Interreflection (volume.h, bounces): a point 1 above a slab 2·10^5 wide
// whose top face (y = −1) has albedo ρ = (1, 0.5, 0.25). The slab's top
// sees the whole sky (the grid point is no geometry), so it sends toward
// the point the radiance ρ_c E(+y)/π = ρ_c Σ_k a_k L_k, a_k = (Â_l/π)
// Y_k(+y) (sh.h), and nothing bounces twice; so per channel
//   M_c = M_upper + ρ_c h aᵀ,   h_i = ∫_{y<0} Y_i dω,
// M_upper = I − (lower hemisphere's matrix). With max ρ = 1 Russian roulette
// never drops a path and β = ρ exactly: column 0 (a uniform sky) is exact,
// M_c e_0 = M_upper e_0 + ρ_c (e_0 − M_upper e_0) (float rounding: 1e-6),
// so red carries the sky, M_red e_0 = e_0: the lower hemisphere shows the
// sky times 1. The other columns sample the reflected light's directions
// (cosine-weighted escapes, one per hit: Monte Carlo, ~1/√hits): measured
// max error over the 3·16 entries (lmax 1) at 65536 rays 2.1e-3 … 4.9e-3
// over seeds 0 … 5 (random directions: 8.8e-3; at 4096 rays and lmax 2,
// 0.025 … 0.042); tolerance 1e-2, twice the worst seed. Negative
// controls: without bounces red's M_00 is 1/2 (the shadowed matrix); the
// reflected light attributed to the mirrored direction (band 1's sign
// flipped in the bake, tried by hand) gives an error of 1.0.
TEST(VolumeTransfer, BouncesBringBackTheLightAFloorReflects) {
    ScenePrimitive floor = box({-1e5, -1.1, -1e5}, {1e5, -1, 1e5});
    floor.baseColorFactor = {1, 0.5, 0.25, 1};
    VolumeSettings s = onePoint({0, 0, 0}, 65536, 1);
    s.bounces = 4;
    const auto b = bake({floor}, s);
    const int n = shCount(1);
    const std::size_t nn = std::size_t(n) * n;
    ASSERT_EQ(b->result.layout.valuesPerPoint, 3 * n * n);
    EXPECT_EQ(b->result.maxAlbedo, 1.0);
    const std::vector<double> lower = lowerHemisphereMatrix(1);
    std::vector<double> y(n), a(n);
    evalSH(1, 0, 1, 0, y);
    for (int k = 0; k < n; ++k) a[k] = cosineLobe(int(std::sqrt(double(k)) + 1e-9)) / kPi * y[k];
    const double y00 = 0.5 / std::sqrt(kPi), rho[3] = {1, 0.5, 0.25};
    s.bounces = 0;
    const auto shadowed = bake({floor}, s);
    double worst = 0;
    for (int c = 0; c < 3; ++c) {
        const float* m = &b->result.values[c * nn];
        for (int i = 0; i < n; ++i) {
            const double upper0 = shadowed->result.values[i * n];  // the same rays' M_upper e_0
            EXPECT_NEAR(m[i * n], upper0 + rho[c] * ((i == 0 ? 1.0 : 0.0) - upper0), 1e-6) << c << "," << i;
            for (int k = 0; k < n; ++k) {
                const double ref = (i == k ? 1.0 : 0.0) - lower[i * n + k] + rho[c] * lower[i * n] / y00 * a[k];
                worst = std::max(worst, std::abs(m[i * n + k] - ref));
            }
        }
    }
    EXPECT_LT(worst, 1e-2);
    for (int i = 0; i < n; ++i) EXPECT_NEAR(b->result.values[i * n], i == 0 ? 1.0 : 0.0, 1e-6) << i;  // red carries the sky
    EXPECT_NEAR(shadowed->result.values[0], 0.5, 1e-3);  // negative control: shadowing alone (the slab test's error)
    // A runtime's view (incidentRadianceAt): a uniform sky of radiance 1 is
    // 1 in red wherever the point looks, ρ_c below for the others.
    VolumeGridData g;
    g.layout = b->result.layout, g.values = b->result.values, g.flags = b->result.flags;
    std::vector<std::array<double, 3>> sky(n, {0, 0, 0});
    sky[0] = {1 / y00, 1 / y00, 1 / y00};
    const auto in = incidentRadianceAt(g, sky, {0, 0, 0});
    EXPECT_NEAR(in[0][0] * y00, 1.0, 1e-6);
    EXPECT_NEAR(in[0][1] * y00, 0.5 + 0.5 * 0.5, 1e-3);  // half the sphere at 1, half at 0.5 (the slab test's error)
    EXPECT_NEAR(in[0][2] * y00, 0.5 + 0.5 * 0.25, 1e-3);
}

// x from −2 to 2 in 4 points (−1.5, −0.5, 0.5, 1.5); the closed box [−1, 1]³
// holds the middle two: every ray from them hits a back face. They are
// flagged, and filled in one pass from their one valid neighbour each.
TEST(VolumeTransfer, PointsInsideGeometryAreFlaggedAndFilledFromValidNeighbours) {
    VolumeSettings s;
    s.size = {4, 1, 1};
    s.boundsMin = {-2, -0.5f, -0.5f}, s.boundsMax = {2, 0.5f, 0.5f};
    s.rays = 32;
    const auto b = bake({box({-1, -1, -1}, {1, 1, 1})}, s);
    const VolumeResult& r = b->result;
    const int V = r.layout.valuesPerPoint;
    EXPECT_EQ(r.invalid, 2u);
    EXPECT_EQ(r.fillPasses, 1);
    EXPECT_EQ(r.flags[0] & (kVolumeValid | kVolumeFilled), kVolumeValid);
    EXPECT_EQ(r.flags[1] & (kVolumeValid | kVolumeFilled), kVolumeFilled);
    EXPECT_EQ(r.flags[2] & (kVolumeValid | kVolumeFilled), kVolumeFilled);
    EXPECT_EQ(r.flags[3] & (kVolumeValid | kVolumeFilled), kVolumeValid);
    for (int e = 0; e < V; ++e) {
        EXPECT_EQ(r.values[1 * V + e], r.values[0 * V + e]);
        EXPECT_EQ(r.values[2 * V + e], r.values[3 * V + e]);
    }
    // The segments 0–1 and 2–3 cross the box's walls; 1–2 is inside it.
    EXPECT_FALSE(r.flags[0] & volumeClearBit(0, false));
    EXPECT_FALSE(r.flags[1] & volumeClearBit(0, true));
    EXPECT_TRUE(r.flags[1] & volumeClearBit(0, false));
    EXPECT_TRUE(r.flags[2] & volumeClearBit(0, true));
    EXPECT_FALSE(r.flags[2] & volumeClearBit(0, false));
    EXPECT_EQ(r.blockedEdges, 2u);
    // No neighbour along y or z: no bit.
    for (int p = 0; p < 4; ++p)
        for (int a = 1; a < 3; ++a) EXPECT_FALSE(r.flags[p] & (volumeClearBit(a, false) | volumeClearBit(a, true)));
    // Negative control: a threshold of 100% flags nothing.
    s.backfaceThreshold = 1;
    EXPECT_EQ(bake({box({-1, -1, -1}, {1, 1, 1})}, s)->result.invalid, 0u);
    // Every point inside: an error, not a grid of guesses.
    s.backfaceThreshold = kDefaultBackfaceThreshold;
    s.boundsMin = {-0.9f, -0.5f, -0.5f}, s.boundsMax = {0.9f, 0.5f, 0.5f};
    EXPECT_THROW(bake({box({-1, -1, -1}, {1, 1, 1})}, s), Error);
}

// A double-sided slab has no inside: a point under it stays valid whichever
// way its triangles turn.
TEST(VolumeTransfer, DoubleSidedTrianglesHaveNoBack) {
    ScenePrimitive slab = box({-10, 1, -10}, {10, 1.1, 10});
    for (std::size_t t = 0; t < slab.triangles.size(); t += 3) std::swap(slab.triangles[t + 1], slab.triangles[t + 2]);
    EXPECT_THROW(bake({slab}, onePoint({0, 0, 0}, 64)), Error);  // inward-facing: the one point is inside
    slab.doubleSided = true;
    EXPECT_EQ(bake({slab}, onePoint({0, 0, 0}, 64))->result.invalid, 0u);
}

// Constant density d in [−1, 1]³: the optical depth from a point along a
// ray is σ·d·t, t the length inside the box (exp(−σ·t) per unit density).
// 1e-12 relative: a sum of equal terms (rounding only).
TEST(Medium, ConstantDensityTransmitsExpMinusSigmaT) {
    DensityGrid g;
    g.size = {3, 2, 5};
    g.boundsMin = {-1, -1, -1}, g.boundsMax = {1, 1, 1};
    g.density.assign(30, 2.0f);
    const double sigma = 0.7;
    const Vec3 d = normalized({0.3, -0.5, 0.8});
    // From the centre: t = 1 / max |d_a|.
    const double t = 1 / 0.8 * length({0.3, -0.5, 0.8});
    EXPECT_NEAR(std::exp(-opticalDepth(g, sigma, {0, 0, 0}, d, INFINITY)), std::exp(-sigma * 2 * t),
                1e-12 * std::exp(-sigma * 2 * t));
    // Cut at tmax, and from outside the box (only the part inside counts).
    EXPECT_NEAR(opticalDepth(g, sigma, {0, 0, 0}, d, 0.4), sigma * 2 * 0.4, 1e-12);
    EXPECT_NEAR(opticalDepth(g, sigma, {-3, 0.2, 0.1}, {1, 0, 0}, INFINITY), sigma * 2 * 2, 1e-12);
    EXPECT_EQ(opticalDepth(g, sigma, {-3, 2, 0}, {1, 0, 0}, INFINITY), 0.0);  // misses the box
}

// A point in the middle of a slab of constant density, 1 thick and 100
// wide: T(ω) = exp(−a/|μ|), a = σ d / 2, so the isotropic transfer's
// t_0 = Y00 (1/4π) ∫ T dω = Y00 E_2(a), E_2(a) = e^−a − a E_1(a), and by
// symmetry t_j = 0 for band 1. 2e-3 relative: 4096 Sobol points (measured
// 4.6e-5 on t_0, 7.4e-5 of Y00 on band 1); the slab's sides change T only
// where it is < e^-50 (a path of more than 50 through the medium).
TEST(Medium, SlabSingleScatteringIsE2) {
    DensityGrid g;
    g.size = {1, 4, 1};
    g.boundsMin = {-50, -0.5f, -50}, g.boundsMax = {50, 0.5f, 50};
    g.density.assign(4, 1.0f);
    VolumeSettings s;
    s.size = {1, 1, 1};
    s.boundsMin = {-0.5f, -0.5f, -0.5f}, s.boundsMax = {0.5f, 0.5f, 0.5f};
    s.rays = 4096;
    s.lmax = 2;
    s.medium = &g;
    s.sigma = 1.0;
    s.phase = {PhaseKind::Isotropic, 0};
    const VolumeResult r = computeVolumeTransfer(nullptr, nullptr, s);
    ASSERT_EQ(r.layout.valuesPerPoint, 9);
    const double a = 0.5, e1 = -std::expint(-a), e2 = std::exp(-a) - a * e1;
    const double y00 = 0.5 / std::sqrt(kPi);
    EXPECT_NEAR(r.values[0], y00 * e2, 2e-3 * y00 * e2);
    for (int j = 1; j < 4; ++j) EXPECT_NEAR(r.values[j], 0.0, 2e-3 * y00) << j;  // band 1: odd in each axis
    // Negative control: without self-shadowing the transfer would be Y00.
    EXPECT_GT(std::abs(r.values[0] - y00), 0.5 * y00);
    // Henyey–Greenstein: the same M_p with band l scaled by G^l; row 0 is
    // iso's vector over Y00.
    s.phase = {PhaseKind::HenyeyGreenstein, 0.5};
    const VolumeResult hg = computeVolumeTransfer(nullptr, nullptr, s);
    s.phase = {PhaseKind::HenyeyGreenstein, 0.25};
    const VolumeResult hg2 = computeVolumeTransfer(nullptr, nullptr, s);
    ASSERT_EQ(hg.layout.valuesPerPoint, 81);
    for (int j = 0; j < 9; ++j) EXPECT_NEAR(hg.values[j] * y00, r.values[j], 1e-7) << j;  // float rounding
    for (int i = 0; i < 9; ++i) {
        const int l = i == 0 ? 0 : i < 4 ? 1 : 2;
        for (int j = 0; j < 9; ++j)
            EXPECT_NEAR(hg.values[i * 9 + j], std::pow(2.0, l) * hg2.values[i * 9 + j], 1e-6) << i << "," << j;
    }
}

// The same bake on 1 and 4 threads: bit-identical (each point's rays are
// its own, and so are its interreflection walks' sequences).
TEST(VolumeTransfer, ResultsDoNotDependOnTheThreadCount) {
    for (int bounces : {0, 3}) {
        VolumeSettings s;
        s.size = {3, 4, 2};
        s.boundsMin = {-2, -2, -2}, s.boundsMax = {2, 2, 2};
        s.rays = 16;
        s.bounces = bounces;
        std::vector<float> one, four;
        {
            tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
            one = bake({box({-1, -1, -1}, {1, 0.5, 1}), test::plane(3, 2)}, s)->result.values;
        }
        {
            tbb::global_control c(tbb::global_control::max_allowed_parallelism, 4);
            four = bake({box({-1, -1, -1}, {1, 0.5, 1}), test::plane(3, 2)}, s)->result.values;
        }
        ASSERT_EQ(one.size(), four.size());
        EXPECT_EQ(0, std::memcmp(one.data(), four.data(), one.size() * sizeof(float))) << bounces;
    }
}

TEST(VolumeTransfer, BadSettingsAreRefused) {
    VolumeSettings s = onePoint({0, 0, 0}, 8);
    s.boundsMax[1] = s.boundsMin[1];
    EXPECT_THROW(bake({box({-1, 2, -1}, {1, 3, 1})}, s), Error);  // zero volume
    s = onePoint({0, 0, 0}, 8);
    s.lmax = kMaxVolumeLmax + 1;
    EXPECT_THROW(bake({box({-1, 2, -1}, {1, 3, 1})}, s), Error);
    s = onePoint({0, 0, 0}, 8);
    s.phase = {PhaseKind::Isotropic, 0};  // a phase without a medium
    EXPECT_THROW(bake({box({-1, 2, -1}, {1, 3, 1})}, s), Error);
    EXPECT_THROW(parsePhase("hg=1"), Error);
    EXPECT_THROW(parsePhase("hg="), Error);
    EXPECT_THROW(parsePhase("rayleigh"), Error);
    EXPECT_NEAR(parsePhase("hg=-0.3").g, -0.3, 0);
    EXPECT_THROW(parseGridSize("1000x1000x1000"), Error);  // 10^9 points: refused by the parse, nothing allocated
    EXPECT_THROW(parseGridSize("8x8"), Error);
    EXPECT_THROW(parseGridSize("0x8x8"), Error);
    EXPECT_EQ(parseGridSize("2x3x4"), (std::array<int, 3>{2, 3, 4}));
}

TEST(VolumeTransfer, TrianglesInBounds) {
    Scene scene;
    scene.primitives.push_back(box({-1, -1, -1}, {1, 1, 1}));
    EXPECT_EQ(trianglesInBounds(scene, {-2, -2, -2}, {2, 2, 2}), 12u);
    EXPECT_EQ(trianglesInBounds(scene, {5, 5, 5}, {6, 6, 6}), 0u);
}

// Encode, write, read back: float exactly, half to binary16's rounding.
TEST(VolumeFormat, RoundTripAndLayout) {
    VolumeLayout L;
    L.size = {2, 3, 1};
    L.boundsMin = {0, 0, 0}, L.boundsMax = {2, 3, 1};
    L.lmax = 1;
    L.valuesPerPoint = 16;  // a 4x4 matrix: 4 RGBA textures
    L.quantity = "test";
    std::vector<float> values(6 * 16);
    for (std::size_t k = 0; k < values.size(); ++k) values[k] = float(k) * 0.37f - 3;
    std::vector<std::uint8_t> flags{1, 2, 3, 4, 5, 255};
    EXPECT_EQ(L.point(1, 2, 0), (Float3{1.5f, 2.5f, 0.5f}));  // cell-centred
    const std::string dir = test::tempDir("volume_format");
    for (bool half : {false, true}) {
        L.half = half;
        const std::string bytes = encodeVolumeGrid(L, values, flags);
        ASSERT_EQ(bytes.size(), L.byteLength());
        EXPECT_EQ(L.byteLength(), 4 * 6 * 4 * std::uint64_t(half ? 2 : 4) + 6);
        // Texture 1, point (1, 0, 0), channel 2: value 1*16 + 4 + 2.
        if (!half) {
            float v;
            std::memcpy(&v, &bytes[L.textureBytes() + (1 * 4 + 2) * 4], 4);
            EXPECT_EQ(v, values[1 * 16 + 6]);
        }
        const std::string header = dir + "/g.json";
        std::ofstream(dir + "/g.bin", std::ios::binary) << bytes;
        std::ofstream(header) << volumeFormatMetadata(L, "g.bin").dump();
        const VolumeGridData g = readVolumeGrid(header);
        EXPECT_EQ(g.flags, flags);
        for (std::size_t k = 0; k < values.size(); ++k)
            EXPECT_NEAR(g.values[k], values[k], half ? std::abs(values[k]) * 4.9e-4 : 0.0) << k;  // binary16: 2^-11 relative
    }
}

TEST(VolumeFormat, BadHeadersAreRefused) {
    VolumeLayout L;
    L.size = {1, 1, 1};
    L.boundsMax = {1, 1, 1};
    L.valuesPerPoint = 81;
    const nlohmann::json good = volumeFormatMetadata(L, "g.bin");
    EXPECT_NO_THROW(volumeLayoutOf(good, "g.json"));
    auto bad = good;
    bad["schema"] = "shbake-prt/2";
    EXPECT_THROW(volumeLayoutOf(bad, "g.json"), Error);
    bad = good;
    bad["grid"]["size"] = {1000, 1000, 1000};  // 10^9 points
    try {
        volumeLayoutOf(bad, "g.json");
        ADD_FAILURE() << "10^9 points accepted";
    } catch (const Error& e) {
        EXPECT_NE(e.cause().find("1000000000 points"), std::string::npos) << e.cause();
    }
    bad = good;
    bad["grid"]["boundsMax"] = {1, 0, 1};  // zero volume
    EXPECT_THROW(volumeLayoutOf(bad, "g.json"), Error);
    bad = good;
    bad["valuesPerPoint"] = 7;
    EXPECT_THROW(volumeLayoutOf(bad, "g.json"), Error);
    bad = good;
    bad["encoding"] = "vertex-attributes";
    EXPECT_THROW(volumeLayoutOf(bad, "g.json"), Error);
    // A data file of the wrong size, and a uri that leaves the folder.
    const std::string dir = test::tempDir("volume_format_bad");
    std::ofstream(dir + "/g.bin", std::ios::binary) << std::string(10, '\0');
    std::ofstream(dir + "/g.json") << good.dump();
    EXPECT_THROW(readVolumeGrid(dir + "/g.json"), Error);
    bad = good;
    bad["data"]["uri"] = "../g.bin";
    std::ofstream(dir + "/h.json") << bad.dump();
    EXPECT_THROW(readVolumeGrid(dir + "/h.json"), Error);
    EXPECT_THROW(readVolumeGrid(dir + "/missing.json"), Error);
}

TEST(Medium, RawDensityIsCheckedBeforeReading) {
    const std::string dir = test::tempDir("volume_raw");
    const std::string path = dir + "/d.raw";
    std::vector<float> d(8, 0.5f);
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(d.data()), 32);
    const DensityGrid g = readRawDensity(path, {2, 2, 2}, {0, 0, 0}, {1, 1, 1});
    EXPECT_EQ(g.at({0.5, 0.5, 0.5}), 0.5);
    EXPECT_EQ(g.at({1.5, 0.5, 0.5}), 0.0);  // outside
    EXPECT_THROW(readRawDensity(path, {2, 2, 3}, {0, 0, 0}, {1, 1, 1}), Error);         // size mismatch
    EXPECT_THROW(readRawDensity(path, {1000, 1000, 1000}, {0, 0, 0}, {1, 1, 1}), Error); // 10^9 voxels
    EXPECT_THROW(readRawDensity(dir + "/missing.raw", {2, 2, 2}, {0, 0, 0}, {1, 1, 1}), Error);
    d[3] = -1;
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(d.data()), 32);
    EXPECT_THROW(readRawDensity(path, {2, 2, 2}, {0, 0, 0}, {1, 1, 1}), Error);
}

// Interpolation (sampleVolumeGrid): trilinear between two points; a blocked
// segment keeps the nearest side only; a filled corner gives way to a valid one.
TEST(VolumeSample, TrilinearUnlessAWallOrAGuessIsInTheWay) {
    VolumeGridData g;
    g.layout.size = {2, 1, 1};
    g.layout.boundsMin = {0, 0, 0}, g.layout.boundsMax = {2, 1, 1};  // points at x = 0.5 and 1.5
    g.layout.lmax = 0;
    g.layout.valuesPerPoint = 1;
    g.values = {1, 3};
    const std::uint8_t clear0 = volumeClearBit(0, false), clear1 = volumeClearBit(0, true);
    g.flags = {std::uint8_t(kVolumeValid | clear0), std::uint8_t(kVolumeValid | clear1)};
    EXPECT_DOUBLE_EQ(sampleVolumeGrid(g, {0.75f, 0.5f, 0.5f})[0], 1.5);  // 0.75 · 1 + 0.25 · 3
    EXPECT_DOUBLE_EQ(sampleVolumeGrid(g, {0.0f, 0.5f, 0.5f})[0], 1.0);   // clamped to the first point
    EXPECT_DOUBLE_EQ(sampleVolumeGrid(g, {9.0f, 9.0f, -9.0f})[0], 3.0);  // and to the last
    g.flags = {kVolumeValid, kVolumeValid};  // a wall between them
    EXPECT_DOUBLE_EQ(sampleVolumeGrid(g, {0.75f, 0.5f, 0.5f})[0], 1.0);
    EXPECT_DOUBLE_EQ(sampleVolumeGrid(g, {1.25f, 0.5f, 0.5f})[0], 3.0);
    g.flags = {std::uint8_t(kVolumeValid | clear0), std::uint8_t(kVolumeFilled | clear1)};  // point 1 is a guess
    EXPECT_DOUBLE_EQ(sampleVolumeGrid(g, {1.25f, 0.5f, 0.5f})[0], 1.0);
}

// A wall at x = 0 with a roof over its −x side only: the two points differ,
// the segment between them is blocked, and a point just left of the wall
// gets the left point's light alone (plain trilinear would mix in 40% of the
// right's). In the open, L' = L everywhere (M = I, weights summing to 1).
TEST(VolumeSample, LightDoesNotLeakThroughAWall) {
    VolumeSettings s;
    s.size = {2, 1, 1};
    s.boundsMin = {-1, -0.5f, -0.5f}, s.boundsMax = {1, 0.5f, 0.5f};
    s.rays = 256;
    const auto b = bake({box({-0.05, -10, -10}, {0.05, 10, 10}), box({-10, 1, -10}, {-0.05, 1.1, 10})}, s);
    VolumeGridData g{b->result.layout, {}, b->result.values, b->result.flags};
    EXPECT_FALSE(g.flags[0] & volumeClearBit(0, false));
    EXPECT_EQ(b->result.invalid, 0u);
    const int V = g.layout.valuesPerPoint;
    EXPECT_GT(std::abs(g.values[0] - g.values[V]), 0.1);  // the roof: M_00 differs by about 1/4
    const std::vector<double> left = sampleVolumeGrid(g, {-0.1f, 0, 0});
    for (int e = 0; e < V; ++e) EXPECT_EQ(left[e], g.values[e]) << e;
    // Negative control: the same grid with the segment marked clear mixes the two.
    g.flags[0] |= volumeClearBit(0, false), g.flags[1] |= volumeClearBit(0, true);
    EXPECT_NEAR(sampleVolumeGrid(g, {-0.1f, 0, 0})[0], 0.6 * g.values[0] + 0.4 * g.values[V], 1e-6);  // float values
    // The open sky.
    VolumeSettings open = s;
    open.size = {3, 3, 3};
    const auto far = bake({box({1000, 1000, 1000}, {1000.01, 1000.01, 1000.01})}, open);
    VolumeGridData o{far->result.layout, {}, far->result.values, far->result.flags};
    std::vector<std::array<double, 3>> L(9);
    for (int i = 0; i < 9; ++i) L[i] = {1.0 / (i + 1), -0.5 * i, 0.25};
    for (const Float3& p : {Float3{0.1f, 0.2f, -0.3f}, Float3{-1, -1, -1}, Float3{0.7f, 0, 0.33f}}) {
        const auto out = incidentRadianceAt(o, L, p);
        for (int i = 0; i < 9; ++i)
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(out[i][c], L[i][c], 1e-12) << i;  // renormalised weights: rounding only
    }
    EXPECT_THROW(incidentRadianceAt(o, std::vector<std::array<double, 3>>(4), {0, 0, 0}), Error);
}

// evaluate --grid per vertex (grid_light.h). A roof over x < 0 (1 above
// the grid's row of 4 points at x = −1.5, −0.5, 0.5, 1.5): an upward-facing
// receiver of 4 vertices without transfer (so unshadowed, l ≤ 2) under a
// sky brighter from above, turned 60° about +Y. Each vertex's radiance is
// the grid's own value there, by hand: t = T(n)ᵀ (Σ_k w_k M_k) R L with
// T_i = Â_l Y_i(+y)/π and the linear weights along x (the segments are
// clear): one point at x = ±1.5, halves at −1, quarters at 0.25. Float
// z_v and sums of ~1: tolerance 1e-5 relative. The shadowed side is darker
// (red, measured: 0.124 and 0.243 under the roof, 0.718 and 0.994 beyond
// it). Negative control: the one-point path (M(centre) R L for every
// vertex, 0.599) misses the hand values by 0.39 or more.
TEST(GridLight, VerticesTakeTheGridsRadianceWhereTheyStand) {
    VolumeSettings s;
    s.size = {4, 1, 1};
    s.boundsMin = {-2, -0.5f, -0.5f}, s.boundsMax = {2, 0.5f, 0.5f};
    s.rays = 1024;
    const auto b = bake({box({-100, 1, -100}, {0, 1.1, 100})}, s);
    const VolumeGridData g{b->result.layout, {}, b->result.values, b->result.flags};
    for (int p = 0; p + 1 < 4; ++p) ASSERT_TRUE(g.flags[p] & volumeClearBit(0, false)) << p;
    RenderScene rs;
    ScenePrimitive r;
    r.positions = {{-1.5f, 0, 0}, {-1, 0, 0}, {0.25f, 0, 0}, {1.5f, 0, 0}};
    r.normals.assign(4, {0, 1, 0});
    r.triangles = {0, 1, 2, 1, 3, 2};
    rs.scene.primitives = {r};
    addUnshadowedTransfer(rs, 2);
    ASSERT_EQ(rs.transfer.size(), 1u);
    EXPECT_EQ(rs.transfer[0].mode, "unshadowed");
    const GridVertexLight light = gridVertexLight(g, rs, {0, 0, 0});
    EXPECT_EQ(light.vertices, 4u);
    EXPECT_EQ(light.outside, 0u);
    SHCoefficients L;
    L.lmax = 2;
    L.rgb.assign(9, {0, 0, 0});
    const double y00 = 0.5 / std::sqrt(kPi), y10 = std::sqrt(3 / (4 * kPi));
    L.rgb[0] = {1 / y00, 0.5 / y00, 0.25 / y00};
    L.rgb[2] = {0.5 / y10, 0.25 / y10, 0.125 / y10};  // + 0.5 y: brighter from above
    L.rgb[1] = {0.2, 0.1, 0.3};                        // and a little from the side, which the turn moves
    const Mat3 R = rotationY(60);
    const std::vector<float> t = gridVertexRadiance(light, L, R);
    ASSERT_EQ(t.size(), 16u);
    SHCoefficients RL = L;
    rotateCoefficients(RL, R);
    std::vector<double> T(9);
    evalSH(2, 0, 1, 0, T);
    for (int l = 0; l <= 2; ++l)
        for (int m = -l; m <= l; ++m) T[shIndex(l, m)] *= cosineLobe(l) / kPi;
    const auto byHand = [&](std::vector<std::pair<int, double>> corners, int c) {
        double sum = 0;
        for (auto [p, w] : corners)
            for (int i = 0; i < 9; ++i)
                for (int j = 0; j < 9; ++j) sum += w * T[i] * g.values[p * 81 + i * 9 + j] * RL.rgb[j][c];
        return sum;
    };
    const std::vector<std::pair<int, double>> at[4] = {{{0, 1.0}}, {{0, 0.5}, {1, 0.5}}, {{1, 0.25}, {2, 0.75}}, {{3, 1.0}}};
    for (int v = 0; v < 4; ++v)
        for (int c = 0; c < 3; ++c) {
            const double want = byHand(at[v], c);
            EXPECT_NEAR(t[v * 4 + c], want, 1e-5 * std::abs(want)) << v << " " << c;
        }
    EXPECT_LT(t[0], 0.5 * t[12]);  // under the roof
    EXPECT_LT(t[4], t[8]);
    // Negative control: the one-point path, M(centre) R L for every vertex,
    // gives all four the same value, far from the hand ones.
    const std::vector<std::array<double, 3>> centre = incidentRadianceAt(g, RL.rgb, {0, 0, 0});
    double one = 0;
    for (int i = 0; i < 9; ++i) one += T[i] * centre[i][0];
    EXPECT_GT(std::abs(one - byHand(at[0], 0)), 0.1);
    EXPECT_GT(std::abs(one - byHand(at[3], 0)), 0.1);
}
