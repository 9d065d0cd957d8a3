// Transfer against closed forms (unshadowed = (1/π) Â_l Y_lm(n); a convex
// mesh casts no shadow on itself), an analytic occlusion (a sphere resting
// on a plane hides a spherical cap of sky), Monte Carlo convergence rates,
// scale and thread invariance, and interreflection in a closed box against
// the geometric series of a uniform-radiosity enclosure. Scenes are built in
// memory; glTF reading has its own tests (scene_test.cpp).
#include "shbake/transfer/transfer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <numbers>
#include <span>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "test_util.h"
#include "shbake/core/sh.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kY00 = 0.282094791773878;  // REFERENCE-VALUES.md

ScenePrimitive sphere(double cx, double cy, double cz, double r, int stacks, int slices, const std::string& name = "sphere") {
    ScenePrimitive p = test::sphere(cx, cy, cz, r, stacks, slices);
    p.nodeName = name;
    p.node = 0;
    return p;
}

// An n×n-cell grid on a face of the cube: origin o, edge vectors u and v
// (cells in `skip` left out), normal u×v.
ScenePrimitive grid(std::array<double, 3> o, std::array<double, 3> u, std::array<double, 3> v, int n,
                    const std::function<bool(double, double)>& skip = {}, const std::string& name = "grid") {
    ScenePrimitive p;
    p.nodeName = name;
    const std::array<double, 3> nrm{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    const double len = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
            const double a = double(i) / n, b = double(j) / n;
            p.positions.push_back({float(o[0] + a * u[0] + b * v[0]), float(o[1] + a * u[1] + b * v[1]),
                                   float(o[2] + a * u[2] + b * v[2])});
            p.normals.push_back({float(nrm[0] / len), float(nrm[1] / len), float(nrm[2] / len)});
        }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            if (skip && skip((i + 0.5) / n, (j + 0.5) / n)) continue;
            const std::uint32_t a = i * (n + 1) + j, b = (i + 1) * (n + 1) + j, c = b + 1, d = a + 1;
            p.triangles.insert(p.triangles.end(), {a, b, c, a, c, d});
        }
    return p;
}

Scene sphereOverPlane(double scale, int planeCells = 40) {
    Scene s;
    s.primitives.push_back(sphere(0, scale, 0, scale, 48, 96));
    // The plane y = 0 over [-3, 3]², normal +y: u = +z, v = +x.
    s.primitives.push_back(grid({-3 * scale, 0, -3 * scale}, {0, 0, 6 * scale}, {6 * scale, 0, 0}, planeCells, {}, "plane"));
    return s;
}

struct Baked {
    std::vector<TriangleMeshView> views;
    std::unique_ptr<RayTracer> tracer;
    std::vector<std::int64_t> offset;
    SampleSet samples;
    std::unique_ptr<SceneHitShading> shading;
    TransferResult result;
};

std::unique_ptr<Baked> bake(const Scene& scene, const TransferSettings& settings, std::vector<char> receivers = {}) {
    auto b = std::make_unique<Baked>();
    const std::size_t P = scene.primitives.size();
    if (receivers.empty()) receivers.assign(P, 1);
    for (std::size_t p = 0; p < P; ++p) b->views.push_back({scene.primitives[p].positions, scene.primitives[p].triangles});
    b->tracer = std::make_unique<RayTracer>(b->views);
    b->samples = vertexSamples(scene, receivers, b->offset);
    b->shading = std::make_unique<SceneHitShading>(scene);
    b->result = computeTransfer(*b->tracer, b->samples, b->shading.get(), settings);
    return b;
}

TransferSettings shadowed(int rays, Sequence sequence = Sequence::Sobol, int lmax = 4) {
    TransferSettings s;
    s.mode = TransferMode::Shadowed;
    s.rays = rays;
    s.sequence = sequence;
    s.lmax = lmax;
    return s;
}

}  // namespace

// REFERENCE-VALUES.md: the clamped cosine about +z projects to √π/2,
// √(π/3), √(5π)/8 on the zonal terms (l = 4: −0.110778, odd l > 1: 0);
// unshadowed transfer is that divided by π. About +x the zonal kernel moves
// to Y11, Y20 and Y22 (Y20(x) = −0.315392, Y22(x) = 0.546274). The tolerance
// is the precision of the published 6-digit values.
TEST(Transfer, UnshadowedIsTheClosedForm) {
    SampleSet s;
    s.positions = {{0, 0, 0}, {0, 0, 0}};
    s.normals = {{0, 0, 1}, {1, 0, 0}};
    s.origins = s.positions;
    s.excludedStart = {0, 0, 0};
    const TransferResult t = unshadowedTransfer(s, 4);
    ASSERT_EQ(t.values.size(), 2u * 25u);
    EXPECT_EQ(t.channels, 1);
    const double z[25] = {0.886227, 0, 1.023327, 0, 0, 0, 0.495416, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -0.110778};
    for (int i = 0; i < 25; ++i) EXPECT_NEAR(t.values[i], z[i] / kPi, 2e-6) << "i " << i;
    const float* x = &t.values[25];
    EXPECT_NEAR(x[0], 0.886227 / kPi, 2e-6);
    EXPECT_NEAR(x[3], 1.023327 / kPi, 2e-6);
    EXPECT_NEAR(x[6], 0.25 * -0.315392, 2e-6);   // Â_2/π = 1/4
    EXPECT_NEAR(x[8], 0.25 * 0.546274, 2e-6);
    EXPECT_NEAR(x[1], 0.0, 1e-7);
    EXPECT_NEAR(x[2], 0.0, 1e-7);
}

// A convex mesh never occludes itself: not one ray may hit (vertex rays
// skip the faces around them), so shadowed transfer is the unshadowed
// integral estimated with the same directions; it matches the closed form
// within the QMC error of 1024 Owen-scrambled Sobol directions
// (|error| ≲ 0.01 per coefficient for these smooth integrands), and auto
// chooses unshadowed.
TEST(Transfer, ConvexSphereShadowedEqualsUnshadowed) {
    Scene scene;
    scene.primitives.push_back(sphere(0.3, -0.2, 0.1, 1.5, 24, 48));
    auto b = bake(scene, shadowed(1024));
    const TransferResult& sh = b->result;
    EXPECT_EQ(sh.hits, 0u);
    EXPECT_EQ(sh.visibilityChange, 0.0);
    const TransferResult un = unshadowedTransfer(b->samples, 4);
    ASSERT_EQ(sh.values.size(), un.values.size());
    double maxErr = 0, sum2 = 0;
    for (std::size_t k = 0; k < sh.values.size(); ++k) {
        const double e = std::abs(sh.values[k] - un.values[k]);
        maxErr = std::max(maxErr, e);
        sum2 += e * e;
    }
    const double rms = std::sqrt(sum2 / sh.values.size());
    std::printf("convex sphere, 1024 rays: max |shadowed - unshadowed| %.2e, RMS %.2e\n", maxErr, rms);
    EXPECT_LT(maxErr, 0.01);
    EXPECT_LT(rms, 1e-3);
    TransferSettings a = shadowed(256);
    a.mode = TransferMode::Auto;
    auto autoBake = bake(scene, a);
    EXPECT_EQ(autoBake->result.mode, TransferMode::Unshadowed) << autoBake->result.reason;
    EXPECT_EQ(autoBake->result.values, un.values);
}

// A sphere of radius R resting on a plane hides, from a plane point at
// distance D from its centre, a cap of half-angle α (sin α = R/D) centred
// at θc from the normal (cos θc = R/D), just touching the horizon. The
// cosine-weighted solid angle of such a cap is π sin²α cos θc, so
// T_00 = Y00 (1 − (R/D)³). Tolerances: the faceted sphere (96×48) is
// inscribed in the true one (radius smaller by up to 1 − cos(π/96) ≈ 5e-4,
// about 0.2% of the occluded term), and the QMC error of 4096 directions for
// a visibility edge is about 1e-3 of Y00 per vertex; we allow 0.006 Y00 per
// vertex and 0.002 Y00 RMS.
TEST(Transfer, SphereOverPlaneHidesTheAnalyticCap) {
    const Scene scene = sphereOverPlane(1.0);
    std::vector<char> receivers = {0, 1};
    auto b = bake(scene, shadowed(4096, Sequence::Sobol, 2), receivers);
    const std::size_t plane = std::size_t(b->offset[1]);
    double maxErr = 0, sum2 = 0;
    int count = 0;
    for (std::size_t v = 0; v < scene.primitives[1].positions.size(); ++v) {
        const Float3& p = scene.primitives[1].positions[v];
        const double D = std::sqrt(p[0] * p[0] + p[2] * p[2] + 1.0);
        const double expected = kY00 * (1 - std::pow(1.0 / D, 3));
        const double got = b->result.values[(plane + v) * 9];
        const double e = std::abs(got - expected) / kY00;
        if (std::hypot(p[0], p[2]) < 1e-6) continue;  // the contact point: the sphere touches the vertex
        maxErr = std::max(maxErr, e);
        sum2 += e * e;
        ++count;
        EXPECT_LT(e, 0.006) << "plane vertex (" << p[0] << ", " << p[2] << "): T00 " << got << ", analytic " << expected;
    }
    const double rms = std::sqrt(sum2 / count);
    std::printf("cap occlusion, %d plane vertices, 4096 rays: max error %.2e Y00, RMS %.2e Y00\n", count, maxErr, rms);
    EXPECT_LT(rms, 0.002);
}

// RMS error against a 65536-ray Sobol reference over plane vertices near the
// sphere (where the visibility edge crosses the hemisphere), for N = 16 …
// 4096. Independent directions converge as N^-½ (slope −0.5 ± 0.15 over
// these 9 octaves, the spread of a 64-vertex average); Owen-scrambled Sobol
// points integrate such edges with error about N^-¾ (Owen 1997; slope below
// −0.6 asserted).
TEST(Transfer, MonteCarloConvergenceRates) {
    Scene scene;
    scene.primitives.push_back(sphere(0, 1, 0, 1, 32, 64));
    scene.primitives.push_back(grid({-1.6, 0, -1.6}, {0, 0, 3.2}, {3.2, 0, 0}, 7, {}, "plane"));
    std::vector<char> receivers = {0, 1};
    const auto ref = bake(scene, shadowed(65536, Sequence::Sobol, 2), receivers);
    const std::size_t plane = std::size_t(ref->offset[1]), V = scene.primitives[1].positions.size();
    for (Sequence seq : {Sequence::Random, Sequence::Sobol}) {
        std::vector<double> logN, logE;
        for (int N = 16; N <= 4096; N *= 4) {
            const auto b = bake(scene, shadowed(N, seq, 2), receivers);
            double sum2 = 0;
            for (std::size_t v = 0; v < V; ++v)
                for (int i = 0; i < 9; ++i) {
                    const double e = b->result.values[(plane + v) * 9 + i] - ref->result.values[(plane + v) * 9 + i];
                    sum2 += e * e;
                }
            logN.push_back(std::log(double(N)));
            logE.push_back(std::log(std::sqrt(sum2 / (V * 9))));
        }
        double mx = 0, my = 0;
        for (std::size_t k = 0; k < logN.size(); ++k) mx += logN[k], my += logE[k];
        mx /= logN.size(), my /= logN.size();
        double sxy = 0, sxx = 0;
        for (std::size_t k = 0; k < logN.size(); ++k) sxy += (logN[k] - mx) * (logE[k] - my), sxx += (logN[k] - mx) * (logN[k] - mx);
        const double slope = sxy / sxx;
        std::printf("convergence %s: RMS error slope %.3f (N = 16..4096, log-log)\n",
                    seq == Sequence::Sobol ? "sobol" : "random", slope);
        if (seq == Sequence::Random) {
            EXPECT_NEAR(slope, -0.5, 0.15);
        } else {
            EXPECT_LT(slope, -0.6);
        }
    }
}

// The same scene at 1e-3, 1 and 1e4: ray origins and offsets scale with it,
// so transfer agrees up to float rounding of the scaled coordinates, which
// can flip a ray grazing a silhouette: one ray of 256 changes T_i by
// |Y_i(s)|/256 ≤ 0.95/256 ≈ 3.7e-3 (|Y_i| < 0.95 for l ≤ 4). We allow two
// such flips per value (7.5e-3) and 1e-4 RMS, a few flips in the whole bake.
TEST(Transfer, ScaleInvariance) {
    std::vector<std::vector<float>> results;
    for (double scale : {1e-3, 1.0, 1e4}) {
        const Scene scene = sphereOverPlane(scale, 16);
        results.push_back(bake(scene, shadowed(256))->result.values);
    }
    for (int k : {0, 2}) {
        ASSERT_EQ(results[k].size(), results[1].size());
        double maxErr = 0, sum2 = 0;
        for (std::size_t i = 0; i < results[1].size(); ++i) {
            const double e = std::abs(results[k][i] - results[1][i]);
            maxErr = std::max(maxErr, e);
            sum2 += e * e;
        }
        const double rms = std::sqrt(sum2 / results[1].size());
        std::printf("scale %s vs 1: max difference %.2e, RMS %.2e\n", k == 0 ? "1e-3" : "1e4", maxErr, rms);
        EXPECT_LT(maxErr, 7.5e-3) << "scale " << (k == 0 ? "1e-3" : "1e4");
        EXPECT_LT(rms, 1e-4);
    }
}

// The sums in each direction set's frame, turned by one SH rotation per
// sample, against the direct sums over the same rays in the world frame:
// T_i = (1/N) Σ_j V_j Y_i(R_s l_j), the directions from rayFrame() and the
// set's sequence, visibility from the tracer with the same ray lists (300
// rays: two passes of 256 and 44 directions for these 4,683 samples), the
// basis from evalSH of each world direction. Tolerance: one float ulp below 1
// (the stored T, |T| < 1) over the doubles' ~1e-14 rounding of the two ways.
TEST(Transfer, RotatedSumsAreThePerRayWorldSums) {
    const Scene scene = sphereOverPlane(1.0, 12);
    for (Sequence seq : {Sequence::Sobol, Sequence::Random}) {
        TransferSettings s = shadowed(300, seq, 6);
        s.seed = 17;
        const auto b = bake(scene, s);
        const std::size_t S = b->samples.size();
        ASSERT_EQ(S, 4683u);
        const int n = shCount(6), N = s.rays;
        std::vector<double> lx(N), ly(N), lz(N), y(n);
        std::vector<std::array<float, 3>> dirs(N);
        std::vector<Vec3> world(N);
        std::unique_ptr<bool[]> blocked(new bool[N]);
        double worst = 0;
        std::size_t open = 0, shut = 0;
        for (std::size_t k = 0; k < S; k += 7) {
            const RayFrame f = rayFrame(s.seed, S, k, b->samples.normals[k]);
            cosineHemisphereSamples(seq, directionSetSeed(s.seed, f.set), 0, std::uint32_t(N), lx.data(), ly.data(), lz.data());
            const Mat3 r = f.frame.matrix();
            for (int j = 0; j < N; ++j) {
                world[j] = multiply(r, Vec3{lx[j], ly[j], lz[j]});
                dirs[j] = toFloat3(world[j]);
            }
            const float* origin = b->samples.origins[k].data();
            b->tracer->occluded(origin, std::span(dirs.data(), 256), {}, blocked.get());
            b->tracer->occluded(origin, std::span(dirs.data() + 256, N - 256), {}, blocked.get() + 256);
            std::vector<double> t(n, 0.0);
            for (int j = 0; j < N; ++j) {
                if (blocked[j]) {
                    ++shut;
                    continue;
                }
                ++open;
                evalSH(6, world[j][0], world[j][1], world[j][2], y);
                for (int i = 0; i < n; ++i) t[i] += y[i];
            }
            for (int i = 0; i < n; ++i)
                worst = std::max(worst, std::abs(double(b->result.values[k * n + i]) - t[i] / N));
        }
        std::printf("%s: rotated against per-ray world sums, largest difference %.2e (%zu open, %zu blocked rays)\n",
                    seq == Sequence::Sobol ? "sobol" : "random", worst, open, shut);
        EXPECT_GT(shut, open / 20);  // the sphere shadows the plane and itself: visibility is tested
        EXPECT_LT(worst, 6e-8);
    }
}

// SPEC §4: bit-identical results for any thread count (fixed per-sample
// sequences; no order-dependent reductions), for shadowed and
// interreflected transfer.
TEST(Transfer, BitIdenticalForAnyThreadCount) {
    const Scene scene = sphereOverPlane(1.0, 12);
    for (TransferMode mode : {TransferMode::Shadowed, TransferMode::Interreflected}) {
        std::vector<std::vector<float>> results;
        for (int threads : {1, 2, 8}) {
            tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
            TransferSettings s = shadowed(128);
            s.mode = mode;
            results.push_back(bake(scene, s)->result.values);
        }
        ASSERT_FALSE(results[0].empty());
        EXPECT_EQ(std::memcmp(results[0].data(), results[1].data(), results[0].size() * 4), 0) << transferModeName(mode);
        EXPECT_EQ(std::memcmp(results[0].data(), results[2].data(), results[0].size() * 4), 0) << transferModeName(mode);
    }
}

// Hard edges and creases: a vertex on the floor at the foot of a wall sees
// only the half of its hemisphere in front of the wall (no light leaks
// through the crease). Exactly: T00 = Y00 / 2 for an infinite wall; the
// 8×8 wall seen from its foot hides a little less (its top edge at 45° from
// the vertex at the far corners, a few percent), so T00 ∈ [0.5, 0.56] Y00.
TEST(Transfer, NoLightLeaksAtACrease) {
    Scene scene;
    scene.primitives.push_back(grid({-4, 0, -4}, {0, 0, 8}, {8, 0, 0}, 8, {}, "floor"));  // y = 0, normal +y
    scene.primitives.push_back(grid({0, 0, -4}, {0, 8, 0}, {0, 0, 8}, 8, {}, "wall"));   // x = 0, normal +x
    auto b = bake(scene, shadowed(2048), {1, 0});
    const ScenePrimitive& floor = scene.primitives[0];
    int checked = 0;
    for (std::size_t v = 0; v < floor.positions.size(); ++v) {
        const Float3& p = floor.positions[v];
        if (p[0] != 0 || std::abs(p[2]) > 2) continue;  // on the crease, away from the wall's ends
        const double t00 = b->result.values[v * 25] / kY00;
        EXPECT_GE(t00, 0.49) << "z " << p[2];
        EXPECT_LE(t00, 0.56) << "z " << p[2];
        ++checked;
    }
    EXPECT_EQ(checked, 5);
}

// A closed box (inward faces, albedo ρ = 0.5) lit by a constant environment
// through a small square opening in its top. In a uniform-radiosity
// enclosure every wall sees the opening with the mean form factor
// F = A_opening / A_walls (reciprocity: the opening sees only walls), and
// each bounce multiplies the light by ρ(1 − F), so
//   direct:  T00 / Y00 ≈ F,
//   total:   T00 / Y00 ≈ F / (1 − ρ (1 − F)),
//   bounce b adds e_b with e_(b+1) / e_b → ρ (1 − F).
// (Before the random walk this test also asked the last bounce to add less
// than the tolerance: the stop rule is now the bound ρ^(K+1)/(1−ρ).)
// The radiosity is not uniform (the floor under the opening is brightest), so
// vertex means agree with these to about 10%; ratios of successive bounces,
// dominated by the enclosure's first eigenvalue, within 10% after bounce 2.
TEST(Transfer, InterreflectionInABoxConvergesToTheGeometricSeries) {
    const double rho = 0.5, a = 0.25;  // opening |x|, |z| < a in the top face y = 1
    Scene scene;
    const int n = 16;
    auto wall = [&](std::array<double, 3> o, std::array<double, 3> u, std::array<double, 3> v, bool top) {
        auto skip = [&, o, u, v](double s, double t) {
            if (!top) return false;
            const double x = o[0] + s * u[0] + t * v[0], z = o[2] + s * u[2] + t * v[2];
            return std::abs(x) < a && std::abs(z) < a;
        };
        ScenePrimitive p = grid(o, u, v, n, skip, "wall");
        p.baseColorFactor = {float(rho), float(rho), float(rho), 1};
        scene.primitives.push_back(std::move(p));
    };
    // Normals u × v point into the box [-1, 1]³.
    wall({-1, -1, -1}, {2, 0, 0}, {0, 0, 2}, false);   // floor y = -1: x × z = -y? (see check below)
    wall({-1, 1, -1}, {0, 0, 2}, {2, 0, 0}, true);     // ceiling y = 1
    wall({-1, -1, -1}, {0, 2, 0}, {2, 0, 0}, false);   // z = -1
    wall({-1, -1, 1}, {2, 0, 0}, {0, 2, 0}, false);    // z = 1
    wall({-1, -1, -1}, {0, 0, 2}, {0, 2, 0}, false);   // x = -1
    wall({1, -1, -1}, {0, 2, 0}, {0, 0, 2}, false);    // x = 1
    // Orient every wall inward whatever the vector order above.
    for (ScenePrimitive& p : scene.primitives) {
        const Float3 c = p.positions[p.positions.size() / 2];
        const double d = c[0] * p.normals[0][0] + c[1] * p.normals[0][1] + c[2] * p.normals[0][2];
        if (d > 0) {
            for (Float3& nn : p.normals) nn = {-nn[0], -nn[1], -nn[2]};
            for (std::size_t t = 0; t < p.triangles.size(); t += 3) std::swap(p.triangles[t + 1], p.triangles[t + 2]);
        }
    }
    TransferSettings s = shadowed(2048, Sequence::Sobol, 2);
    s.mode = TransferMode::Interreflected;
    s.tolerance = 1e-4;
    auto b = bake(scene, s);
    const TransferResult& t = b->result;
    ASSERT_EQ(t.mode, TransferMode::Interreflected);
    ASSERT_EQ(t.channels, 3);
    const double F = 4 * a * a / (24 - 4 * a * a);
    // Direct transfer from the same rays (shadowed).
    auto direct = bake(scene, shadowed(2048, Sequence::Sobol, 2));
    double d00 = 0, t00 = 0;
    const std::size_t S = b->samples.size();
    for (std::size_t k = 0; k < S; ++k) d00 += direct->result.values[k * 9] / kY00, t00 += t.values[k * 27] / kY00;
    d00 /= S, t00 /= S;
    const double series = F / (1 - rho * (1 - F));
    std::printf("box: F %.4f, direct %.4f; total %.4f, geometric series %.4f; %zu bounces:", F, d00, t00, series,
                t.bounceEnergy.size());
    for (double e : t.bounceEnergy) std::printf(" %.3g", e);
    std::printf("\n");
    EXPECT_NEAR(d00 / F, 1.0, 0.1);
    EXPECT_NEAR(t00 / series, 1.0, 0.1);
    // The stop rule: ρmax^(K+1) / (1 − ρmax) ≤ 1e-4 first at K = 14.
    EXPECT_EQ(t.bounceLimit, 14);
    EXPECT_LE(t.bounceBound, s.tolerance);
    ASSERT_EQ(t.bounceEnergy.size(), 14u);
    // Ratios up to bounce 5 only: about 1,200 of the 3,551,232 paths still
    // escape at bounce 5 (direct ~37,000 × 0.49^4), a ~3% Monte Carlo error
    // on e_5; deeper bounces are too few paths to test a ratio. (With 512
    // rays, ~6%, the bounce-5 ratio missed its 10% in 2 of 12 seeds under
    // both the per-sample and the shared direction sets; with 2048, 0 of 10.)
    for (std::size_t k = 2; k < 5; ++k) {
        const double ratio = t.bounceEnergy[k] / t.bounceEnergy[k - 1];
        EXPECT_NEAR(ratio / (rho * (1 - F)), 1.0, 0.1) << "bounce " << k + 1;
    }
    // Grey walls: the three channels are equal.
    for (std::size_t k = 0; k < S; ++k) {
        EXPECT_EQ(t.values[k * 27], t.values[k * 27 + 9]);
        EXPECT_EQ(t.values[k * 27], t.values[k * 27 + 18]);
    }
    // The interreflected DC term exceeds the direct one everywhere.
    for (std::size_t k = 0; k < S; ++k) EXPECT_GE(t.values[k * 27], direct->result.values[k * 9]);
}

// auto: black walls reflect nothing, so no bounces (shadowed); grey walls
// bounce (interreflected); the sphere alone is convex (unshadowed, above).
TEST(Transfer, AutoSkipsBouncesWhenEveryAlbedoIsBlack) {
    Scene scene = sphereOverPlane(1.0, 8);
    for (ScenePrimitive& p : scene.primitives) p.baseColorFactor = {0, 0, 0, 1};
    TransferSettings s = shadowed(64);
    s.mode = TransferMode::Auto;
    auto black = bake(scene, s);
    EXPECT_EQ(black->result.mode, TransferMode::Shadowed) << black->result.reason;
    EXPECT_EQ(black->result.channels, 1);
    for (ScenePrimitive& p : scene.primitives) p.baseColorFactor = {0.8f, 0.8f, 0.8f, 1};
    auto grey = bake(scene, s);
    EXPECT_EQ(grey->result.mode, TransferMode::Interreflected) << grey->result.reason;
    EXPECT_EQ(grey->result.channels, 3);
}

// ---------------------------------------------------------------------------
// Interreflection as a random walk (issue 13): closed forms, and coarse
// against dense tessellations of the same geometry.

namespace {

// A sphere of radius r about the origin facing inward (normals toward the
// centre, triangles counter-clockwise seen from inside), without the cap
// θ < alpha about +y (alpha = 0: closed).
ScenePrimitive innerSphere(double r, int stacks, int slices, double alpha, const std::string& name = "shell") {
    ScenePrimitive p = sphere(0, 0, 0, r, stacks, slices, name);
    for (Float3& n : p.normals) n = {-n[0], -n[1], -n[2]};
    std::vector<std::uint32_t> kept;
    for (std::size_t t = 0; t < p.triangles.size(); t += 3) {
        const std::uint32_t* i = &p.triangles[t];
        bool inCap = false;
        for (int k = 0; k < 3; ++k) inCap = inCap || std::acos(std::clamp(double(p.positions[i[k]][1]) / r, -1.0, 1.0)) < alpha - 1e-5;  // float positions
        if (!inCap) kept.insert(kept.end(), {i[0], i[2], i[1]});
    }
    p.triangles = kept;
    return p;
}

// A receiver that blocks nothing: a 1e-3 triangle whose vertex 0 is at
// `at` with normal `n` (its other corners in the plane of n).
ScenePrimitive probe(Float3 at, Float3 n, const std::string& name = "probe") {
    ScenePrimitive p;
    p.nodeName = name;
    std::array<double, 3> t, b;
    orthonormalBasis({n[0], n[1], n[2]}, t, b);
    p.positions = {at, {float(at[0] + 1e-3 * t[0]), float(at[1] + 1e-3 * t[1]), float(at[2] + 1e-3 * t[2])},
                   {float(at[0] + 1e-3 * b[0]), float(at[1] + 1e-3 * b[1]), float(at[2] + 1e-3 * b[2])}};
    p.normals = {n, n, n};
    p.triangles = {0, 1, 2};
    return p;
}

struct Bake2 {
    std::vector<TriangleMeshView> views;
    std::unique_ptr<RayTracer> tracer;
    std::vector<std::int64_t> offset;
    SampleSet samples;
    std::unique_ptr<SceneHitShading> shading;
    TransferResult result;
};

// Like bake(), with blockers chosen (probes block nothing).
std::unique_ptr<Bake2> bakeWith(const Scene& scene, const TransferSettings& settings, const std::vector<char>& receivers,
                                const std::vector<char>& blockers) {
    auto b = std::make_unique<Bake2>();
    for (std::size_t p = 0; p < scene.primitives.size(); ++p) {
        if (blockers[p]) b->views.push_back({scene.primitives[p].positions, scene.primitives[p].triangles});
        else b->views.emplace_back();
    }
    b->tracer = std::make_unique<RayTracer>(b->views);
    b->samples = vertexSamples(scene, receivers, b->offset);
    b->shading = std::make_unique<SceneHitShading>(scene);
    b->result = computeTransfer(*b->tracer, b->samples, b->shading.get(), settings);
    return b;
}

TransferSettings interreflected(int rays, Sequence sequence = Sequence::Random, int lmax = 2) {
    TransferSettings s = shadowed(rays, sequence, lmax);
    s.mode = TransferMode::Interreflected;
    return s;
}

void setAlbedo(ScenePrimitive& p, std::array<float, 3> rho) { p.baseColorFactor = {rho[0], rho[1], rho[2], 1}; }

// The seed of the statistical comparisons: $SHBAKE_TEST_SEED (to run them
// over many seeds by hand), 1 by default.
std::uint64_t testSeed() {
    const char* s = std::getenv("SHBAKE_TEST_SEED");
    return s ? std::strtoull(s, nullptr, 10) : 1;
}

}  // namespace

// Inside a closed, inward-facing sphere no ray escapes, whatever the
// direction: every coefficient of shadowed and interreflected transfer is
// exactly 0 under any lighting, at every vertex (concave ones included:
// their neighbouring faces occlude), and every ray hits. (Ignoring the
// vertex's own triangles, as before, let 0.66% of the sky through.)
TEST(Interreflection, InsideAClosedSphereTransferIsExactlyZero) {
    Scene scene;
    scene.primitives.push_back(innerSphere(1.0, 24, 48, 0));
    setAlbedo(scene.primitives[0], {0.9f, 0.7f, 0.5f});
    for (TransferMode mode : {TransferMode::Shadowed, TransferMode::Interreflected}) {
        TransferSettings s = interreflected(256, Sequence::Sobol, 4);
        s.mode = mode;
        const auto b = bake(scene, s);
        const TransferResult& t = b->result;
        EXPECT_EQ(t.hits, t.rays) << transferModeName(mode);
        double largest = 0;
        for (float v : t.values) largest = std::max(largest, double(std::abs(v)));
        EXPECT_EQ(largest, 0.0) << transferModeName(mode);
        if (mode == TransferMode::Interreflected) {
            EXPECT_GT(t.bounceRays, t.rays);  // the walks did bounce
        }
    }
}

// A sphere of radius R with the cap θ < α cut away, facing inward, under a
// uniform sky L ≡ 1. Every point x of an exact sphere sees any region of it
// with the cosine-weighted fraction area / (4πR²) (the form factor from a
// point of a sphere to any patch of it, dF = dA / (4πR²)), so x sees the
// sky through the opening with F = A_cap / (4πR²) = (1 − cos α) / 2 and the
// shell with 1 − F, the same everywhere. Hence uniform radiosity, exactly:
// direct light F, and each bounce multiplies by q = ρ (1 − F):
//   T_00 / Y00 = F (1 + q + … + q^K) = F (1 − q^(K+1)) / (1 − q)
// with K bounces, and bounce b adds q^b of the direct light.
// Tolerances: 4.5 standard errors of the mean over vertices (independent
// directions, per-ray variance), plus 0.5% of the value for the faceting of
// the 24 × 48 shell (its rim is a 48-gon 0.3% smaller in area than the
// circle, and the facets lie inside the sphere by up to 1 − cos(π/48) =
// 0.2% of R); bounce energies within 3% (about 4.5 standard errors).
TEST(Interreflection, OpenSphereMatchesTheClosedFormFor1_2AndKBounces) {
    // α on ring 8 of the 24 stacks: the rim is a ring of vertices.
    const double alpha = kPi * 8 / 24, F = (1 - std::cos(alpha)) / 2, rho = 0.6, q = rho * (1 - F);
    Scene scene;
    scene.primitives.push_back(innerSphere(1.0, 24, 48, alpha));
    setAlbedo(scene.primitives[0], {float(rho), float(rho), float(rho)});
    for (int K : {0, 1, 2, 19}) {
        TransferSettings s = interreflected(256);
        s.bounces = K;
        s.tolerance = 1e-4;  // ρ^(K+1) / (1 − ρ) ≤ 1e-4 first at K = 19
        s.seed = testSeed();
        const auto b = bake(scene, s);
        const TransferResult& t = b->result;
        ASSERT_EQ(t.bounceLimit, K);
        const std::size_t S = b->samples.size();
        double mean = 0, var = 0;
        for (std::size_t k = 0; k < S; ++k) {
            mean += t.values[(k * 3) * 9] / kY00;
            var += std::pow(t.standardError00[k * 3] / kY00, 2);
        }
        mean /= S;
        const double se = std::sqrt(var) / S, expected = F * (1 - std::pow(q, K + 1)) / (1 - q);
        std::printf("open sphere, K = %d: T00/Y00 %.5f, closed form %.5f (%+.2f%%), standard error %.5f; bounces:", K, mean,
                    expected, 100 * (mean / expected - 1), se);
        for (double e : t.bounceEnergy) std::printf(" %.4f", e);
        std::printf(" (q^b: %.4f %.4f ...)\n", q, q * q);
        EXPECT_NEAR(mean, expected, 4.5 * se + 0.005 * expected) << "K " << K;
        for (int bounce = 1; bounce <= std::min(K, 3); ++bounce)
            EXPECT_NEAR(t.bounceEnergy[bounce - 1], std::pow(q, bounce), 0.03 * std::pow(q, bounce)) << "bounce " << bounce;
    }
}

// Front and back by the triangle's winding; doubleSided. A unit square at
// height 1 over a probe that points up at its centre, nothing else in the
// scene. From the probe the square covers the cosine-weighted fraction
// F = 4 · (1/2π) (X/√(1+X²) atan(X/√(1+X²)) · 2) with X = 1/2 (a point
// under the corner of a parallel rectangle, the standard form factor),
// and its underside sees only open sky below, so under L ≡ 1 it reflects
// radiance ρ toward the probe:
//   the probe sees its back (single-sided): T_00/Y00 = 1 − F, no bounce;
//   double-sided, or its front (winding turned, or mirrored by the node):
//   T_00/Y00 = 1 − F + ρ F, exactly one bounce.
// Vertex normals that point the other way than the winding change nothing.
// Tolerance 4.5 standard errors (independent directions).
TEST(Interreflection, BackFacesBlockAndDoubleSidedOnesReflect) {
    const double X = 0.5, F = 4 * (1 / (2 * kPi)) * 2 * X / std::sqrt(1 + X * X) * std::atan(X / std::sqrt(1 + X * X));
    const std::array<float, 3> rho{0.8f, 0.5f, 0.2f};
    enum Case { Back, DoubleSided, Front, Mirrored };
    for (Case c : {Back, DoubleSided, Front, Mirrored}) {
        Scene scene;
        // Square over [-0.5, 0.5]² at y = 1: u = +x, v = +z, so u × v = −y: faces the probe.
        ScenePrimitive sq = grid({-0.5, 1, -0.5}, {1, 0, 0}, {0, 0, 1}, 1, {}, "square");
        if (c != Front)
            for (std::size_t t = 0; t < sq.triangles.size(); t += 3) std::swap(sq.triangles[t + 1], sq.triangles[t + 2]);
        for (Float3& n : sq.normals) n = {0, -1, 0};  // toward the probe in every case: not what decides
        if (c == Mirrored) sq.world[0][0] = -1;  // x → −x: the winding turns
        sq.doubleSided = c == DoubleSided;
        setAlbedo(sq, rho);
        scene.primitives.push_back(sq);
        scene.primitives.push_back(probe({0, 0, 0}, {0, 1, 0}));
        TransferSettings s = interreflected(16384);
        s.seed = testSeed();
        const auto b = bakeWith(scene, s, {0, 1}, {1, 0});
        const TransferResult& t = b->result;
        for (int ch = 0; ch < 3; ++ch) {
            const double got = t.values[ch * 9] / kY00, se = t.standardError00[ch] / kY00;
            const double expected = c == Back ? 1 - F : 1 - F + rho[ch] * F;
            EXPECT_NEAR(got, expected, 4.5 * se) << "case " << c << " channel " << ch;
        }
        ASSERT_EQ(t.bounceEnergy.size(), std::size_t(t.bounceLimit));
        if (c == Back) EXPECT_EQ(t.bounceRays, 0u);
        else EXPECT_GT(t.bounceEnergy[0], 0.0);
        for (std::size_t k = 1; k < t.bounceEnergy.size(); ++k) EXPECT_EQ(t.bounceEnergy[k], 0.0) << "case " << c;
    }
}

namespace {

// Per (sample, channel) of two bakes of the same points: how many T_00
// differ by at most 4.5 combined standard errors, and the relative
// difference of their sums per channel (the bias).
struct Agreement {
    double within = 0;                     // fraction of values within 4.5 σ
    std::array<double, 3> bias{0, 0, 0};   // Σ (a − b) / Σ b per channel
    std::array<double, 3> biasSe{0, 0, 0}; // its standard error
};
Agreement agreement(const TransferResult& a, const std::vector<std::size_t>& sa, const TransferResult& b,
                    const std::vector<std::size_t>& sb) {
    Agreement g;
    int within = 0;
    std::array<double, 3> diff{0, 0, 0}, ref{0, 0, 0}, var{0, 0, 0};
    const int n = shCount(a.lmax);
    for (std::size_t k = 0; k < sa.size(); ++k)
        for (int c = 0; c < 3; ++c) {
            const double x = a.values[(sa[k] * 3 + c) * n], y = b.values[(sb[k] * 3 + c) * n];
            const double v = std::pow(a.standardError00[sa[k] * 3 + c], 2) + std::pow(b.standardError00[sb[k] * 3 + c], 2);
            within += std::abs(x - y) <= 4.5 * std::sqrt(v);
            diff[c] += x - y, ref[c] += y, var[c] += v;
        }
    g.within = double(within) / (3.0 * sa.size());
    for (int c = 0; c < 3; ++c) g.bias[c] = diff[c] / ref[c], g.biasSe[c] = std::sqrt(var[c]) / ref[c];
    return g;
}

// The samples of `dense` at the positions of `coarse`'s samples (the
// corners of a grid of n cells are vertices of the grid of k·n cells).
std::vector<std::size_t> samePositions(const SampleSet& coarse, const SampleSet& dense) {
    std::vector<std::size_t> out;
    for (std::size_t s = 0; s < coarse.size(); ++s) {
        std::size_t found = dense.size();
        for (std::size_t d = 0; d < dense.size() && found == dense.size(); ++d)
            if (dense.positions[d] == coarse.positions[s] && dense.normals[d] == coarse.normals[s]) found = d;
        EXPECT_LT(found, dense.size()) << "sample " << s;
        out.push_back(found);
    }
    return out;
}

// An axis-aligned box [lo, hi] as six outward grids of n × n cells.
void box(Scene& scene, std::array<double, 3> lo, std::array<double, 3> hi, int n, std::array<float, 3> rho) {
    const double dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    const std::array<double, 3> X{dx, 0, 0}, Y{0, dy, 0}, Z{0, 0, dz};
    auto face = [&](std::array<double, 3> o, std::array<double, 3> u, std::array<double, 3> v) {
        ScenePrimitive p = grid(o, u, v, n, {}, "box");
        setAlbedo(p, rho);
        scene.primitives.push_back(std::move(p));
    };
    face(lo, Z, Y);                             // x = lo, normal −x
    face({hi[0], lo[1], lo[2]}, Y, Z);          // x = hi, +x
    face(lo, X, Z);                             // y = lo, −y
    face({lo[0], hi[1], lo[2]}, Z, X);          // y = hi, +y
    face(lo, Y, X);                             // z = lo, −z
    face({lo[0], lo[1], hi[2]}, X, Y);          // z = hi, +z
}

}  // namespace

// A point on a large two-triangle floor beside a tall two-triangle wall,
// under a uniform sky: the random walk's transfer is the same (in
// expectation) whatever the tessellation, so it matches the same floor and
// wall cut into 32 × 32 cells within Monte Carlo error (4.5 standard errors
// of the difference, independent directions). The old method, which took
// the wall's light from its four corners, could not.
TEST(Interreflection, TwoTriangleFloorAndWallMatchTheirDenseTessellation) {
    std::vector<TransferResult> results;
    std::vector<SampleSet> samples;
    for (int cells : {1, 32}) {
        Scene scene;
        scene.primitives.push_back(grid({-10, 0, -10}, {0, 0, 20}, {11, 0, 0}, cells, {}, "floor"));  // y = 0, +y; x ∈ [-10, 1]
        scene.primitives.push_back(grid({1, 0, -10}, {0, 0, 20}, {0, 10, 0}, cells, {}, "wall"));     // x = 1, −x
        setAlbedo(scene.primitives[0], {0.5f, 0.5f, 0.5f});
        setAlbedo(scene.primitives[1], {0.8f, 0.4f, 0.2f});
        for (Float3 at : {Float3{0.5f, 0, 0}, Float3{0, 0, 3}, Float3{-2, 0, -1}, Float3{-6, 0, 5}})
            scene.primitives.push_back(probe(at, {0, 1, 0}));
        TransferSettings s = interreflected(8192);
        s.seed = testSeed() + cells;  // independent directions for the two bakes
        const std::vector<char> receivers{0, 0, 1, 1, 1, 1}, blockers{1, 1, 0, 0, 0, 0};
        auto b = bakeWith(scene, s, receivers, blockers);
        results.push_back(std::move(b->result));
        samples.push_back(std::move(b->samples));
    }
    for (std::size_t k = 0; k < samples[0].size(); k += 3) {  // vertex 0 of each probe
        for (int c = 0; c < 3; ++c) {
            const double a = results[0].values[(k * 3 + c) * 9], d = results[1].values[(k * 3 + c) * 9];
            const double se = std::hypot(results[0].standardError00[k * 3 + c], results[1].standardError00[k * 3 + c]);
            if (c == 0)
                std::printf("floor point (%g, %g): two triangles %.5f, 32x32 cells %.5f Y00 (difference %.2f sigma)\n",
                            samples[0].positions[k][0], samples[0].positions[k][2], a / kY00, d / kY00, (a - d) / se);
            EXPECT_NEAR(a, d, 4.5 * se) << "probe " << k / 3 << " channel " << c;
        }
    }
}

// Scenes whose blockers are large triangles (a sphere on a two-triangle
// floor; a box and a sphere in a corner of two-triangle walls) against the
// same geometry with every large quad cut into 16 × 16 cells (the spheres
// as they are): at every vertex of the coarse scene, T_00 of each channel.
// The bias (the relative difference of the sums) is within 1%, and at
// least 95% of the values are within 4.5 combined standard errors
// (independent directions); with no bias about all of them are (a normal
// deviate exceeds 4.5 σ with probability 7e-6). Ran with 20 seeds
// (SHBAKE_TEST_SEED=1..20) without a failure.
TEST(Interreflection, LargeBlockerTrianglesMatchADenseTessellation) {
    for (int sceneIndex : {0, 1}) {
        std::vector<TransferResult> results;
        std::vector<SampleSet> samples;
        for (int cells : {1, 16}) {
            Scene scene;
            if (sceneIndex == 0) {
                scene.primitives.push_back(grid({-2, 0, -2}, {0, 0, 4}, {4, 0, 0}, cells, {}, "floor"));
                setAlbedo(scene.primitives.back(), {0.8f, 0.6f, 0.4f});
                scene.primitives.push_back(sphere(0, 0.5, 0, 0.5, 12, 24));
                setAlbedo(scene.primitives.back(), {0.3f, 0.7f, 0.5f});
            } else {
                scene.primitives.push_back(grid({0, 0, 0}, {0, 0, 3}, {3, 0, 0}, cells, {}, "floor"));   // y = 0, +y
                scene.primitives.push_back(grid({0, 0, 0}, {0, 2, 0}, {0, 0, 3}, cells, {}, "wallx"));   // x = 0, +x
                scene.primitives.push_back(grid({0, 0, 0}, {3, 0, 0}, {0, 2, 0}, cells, {}, "wallz"));   // z = 0, +z
                for (ScenePrimitive& p : scene.primitives) setAlbedo(p, {0.7f, 0.7f, 0.6f});
                box(scene, {0, 0, 0}, {0.8, 0.8, 0.8}, cells, {0.9f, 0.3f, 0.2f});
                scene.primitives.push_back(sphere(1.6, 0.4, 1.2, 0.4, 10, 20));
                setAlbedo(scene.primitives.back(), {0.2f, 0.4f, 0.9f});
            }
            TransferSettings s = interreflected(1024);
            s.seed = testSeed() * 2 + (cells > 1);
            auto b = bake(scene, s);
            results.push_back(std::move(b->result));
            samples.push_back(std::move(b->samples));
        }
        std::vector<std::size_t> coarse(samples[0].size());
        for (std::size_t k = 0; k < coarse.size(); ++k) coarse[k] = k;
        const Agreement g = agreement(results[0], coarse, results[1], samePositions(samples[0], samples[1]));
        std::printf("large blockers, scene %d, %zu vertices: %.1f%% within 4.5 sigma; bias R %+.3f%% G %+.3f%% B %+.3f%% "
                    "(standard error %.3f%%)\n",
                    sceneIndex, coarse.size(), 100 * g.within, 100 * g.bias[0], 100 * g.bias[1], 100 * g.bias[2],
                    100 * g.biasSe[0]);
        EXPECT_GE(g.within, 0.95) << "scene " << sceneIndex;
        for (int c = 0; c < 3; ++c) EXPECT_LT(std::abs(g.bias[c]), 0.01) << "scene " << sceneIndex << " channel " << c;
    }
}

// auto: a concave white bowl bounces light (interreflected); the convex
// and black cases are above.
TEST(Interreflection, AutoChoosesInterreflectedInAConcaveWhiteBowl) {
    Scene scene;
    scene.primitives.push_back(innerSphere(1.0, 12, 24, kPi / 3));
    TransferSettings s = interreflected(64, Sequence::Sobol);
    s.mode = TransferMode::Auto;
    const auto b = bake(scene, s);
    EXPECT_EQ(b->result.mode, TransferMode::Interreflected) << b->result.reason;
    EXPECT_EQ(b->result.channels, 3);
    EXPECT_EQ(b->result.bounceLimit, kDefaultBounces);  // albedo 1: only --bounces bounds the walk
    EXPECT_FALSE(std::isfinite(b->result.bounceBound));
}
