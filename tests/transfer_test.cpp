// Transfer against closed forms (unshadowed = (1/π) Â_l Y_lm(n); a convex
// mesh casts no shadow on itself), an analytic occlusion (a sphere resting
// on a plane hides a spherical cap of sky), Monte Carlo convergence rates,
// scale and thread invariance, and interreflection in a closed box against
// the geometric series of a uniform-radiosity enclosure. Scenes are built in
// memory; glTF reading has its own tests (scene_test.cpp).
#include "shbake/transfer.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "shbake/sh.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kY00 = 0.282094791773878;  // REFERENCE-VALUES.md

ScenePrimitive sphere(double cx, double cy, double cz, double r, int stacks, int slices, const std::string& name = "sphere") {
    ScenePrimitive p;
    p.nodeName = name;
    p.node = 0;
    for (int i = 0; i <= stacks; ++i) {
        const double theta = kPi * i / stacks;
        const int ring = (i == 0 || i == stacks) ? 1 : slices;
        for (int j = 0; j < ring; ++j) {
            const double phi = 2 * kPi * j / slices;
            const double n[3] = {std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi)};
            p.positions.push_back({float(cx + r * n[0]), float(cy + r * n[1]), float(cz + r * n[2])});
            p.normals.push_back({float(n[0]), float(n[1]), float(n[2])});
        }
    }
    auto index = [&](int i, int j) -> std::uint32_t {
        if (i == 0) return 0;
        if (i == stacks) return std::uint32_t(1 + (stacks - 1) * slices);
        return std::uint32_t(1 + (i - 1) * slices + (j % slices));
    };
    for (int i = 0; i < stacks; ++i)
        for (int j = 0; j < slices; ++j) {
            // Counter-clockwise seen from outside (y up, φ toward +z).
            const std::uint32_t a = index(i, j), b = index(i, j + 1), c = index(i + 1, j), d = index(i + 1, j + 1);
            if (i != 0) p.triangles.insert(p.triangles.end(), {a, b, c});
            if (i != stacks - 1) p.triangles.insert(p.triangles.end(), {b, d, c});
        }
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
    TransferSettings s = shadowed(512, Sequence::Sobol, 2);
    s.mode = TransferMode::Interreflected;
    s.tolerance = 1e-4;
    auto b = bake(scene, s);
    const TransferResult& t = b->result;
    ASSERT_EQ(t.mode, TransferMode::Interreflected);
    ASSERT_EQ(t.channels, 3);
    const double F = 4 * a * a / (24 - 4 * a * a);
    // Direct transfer from the same rays (shadowed).
    auto direct = bake(scene, shadowed(512, Sequence::Sobol, 2));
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
    // Ratios up to bounce 5 only: about 300 of the 887,808 paths still
    // escape at bounce 5 (direct ~9,300 × 0.49^4), a ~6% Monte Carlo error on
    // e_5; deeper bounces are too few paths to test a ratio.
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

// Packing: ⌈(lmax+1)²/4⌉ VEC4 per channel, channel-major, zero padded.
TEST(Transfer, AttributePacking) {
    TransferResult t;
    t.lmax = 2;
    t.channels = 3;
    for (int s = 0; s < 2; ++s)
        for (int c = 0; c < 3; ++c)
            for (int i = 0; i < 9; ++i) t.values.push_back(float(100 * s + 10 * c + i));
    EXPECT_EQ(transferAttributesPerChannel(2), 3);
    EXPECT_EQ(transferAttributesPerChannel(4), 7);
    EXPECT_EQ(transferAttributesPerChannel(8), 21);
    const auto attrs = transferAttributes(t, 1, 1);
    ASSERT_EQ(attrs.size(), 9u);
    EXPECT_EQ(attrs[0].name, "_PRT_0");
    EXPECT_EQ(attrs[8].name, "_PRT_8");
    EXPECT_EQ(attrs[0].values[0], (std::array<float, 4>{100, 101, 102, 103}));
    EXPECT_EQ(attrs[2].values[0], (std::array<float, 4>{108, 0, 0, 0}));
    EXPECT_EQ(attrs[3].values[0], (std::array<float, 4>{110, 111, 112, 113}));
    EXPECT_EQ(attrs[8].values[0], (std::array<float, 4>{128, 0, 0, 0}));
}
