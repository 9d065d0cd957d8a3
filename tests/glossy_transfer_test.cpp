// Glossy transfer matrices against closed forms (a convex mesh: M = I
// exactly; a sphere resting on a plane hides a cap of known solid angle),
// the world → local SH rotation against the basis, thread invariance, the
// memory refusal, and the exit radiance of a white rough metal sphere against
// an independent numerical integration of B(v) (issue 15, item 5).
#include "shbake/transfer/glossy_transfer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "shbake/core/error.h"
#include "shbake/probe/probe.h"
#include "shbake/lighting/projection.h"
#include "shbake/core/sh.h"
#include "shbake/lighting/window.h"
#include "test_util.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;

using test::plane;
using test::sphere;

struct Bake {
    std::vector<TriangleMeshView> views;
    std::unique_ptr<RayTracer> tracer;
    std::vector<std::int64_t> offset;
    SampleSet samples;
    GlossyTransferResult result;
};

std::unique_ptr<Bake> bake(const Scene& scene, const TransferSettings& settings) {
    auto b = std::make_unique<Bake>();
    for (const ScenePrimitive& p : scene.primitives) b->views.push_back({p.positions, p.triangles});
    b->tracer = std::make_unique<RayTracer>(b->views);
    b->samples = vertexSamples(scene, std::vector<char>(scene.primitives.size(), 1), b->offset);
    b->result = computeGlossyTransfer(*b->tracer, b->samples, settings);
    return b;
}

TransferSettings shadowed(int rays, int lmax = 4) {
    TransferSettings s;
    s.mode = TransferMode::Shadowed;
    s.rays = rays;
    s.lmax = lmax;
    return s;
}

}  // namespace

// No ray from a convex mesh meets it, so every blocked-ray sum is empty and
// M_p is the identity bit for bit: shadowed = unshadowed (stored as nothing).
TEST(GlossyTransfer, ConvexSphereMatricesAreTheIdentity) {
    Scene scene;
    scene.primitives.push_back(sphere(0.2, -0.1, 0.3, 1.3, 16, 32));
    const auto b = bake(scene, shadowed(256));
    EXPECT_EQ(b->result.hits, 0u);
    const std::size_t n = 25;
    ASSERT_EQ(b->result.matrices.size(), b->samples.size() * n * n);
    for (std::size_t s = 0; s < b->samples.size(); ++s)
        for (std::size_t i = 0; i < n; ++i)
            for (std::size_t j = 0; j < n; ++j)
                ASSERT_EQ(b->result.matrices[(s * n + i) * n + j], i == j ? 1.0f : 0.0f) << s << " " << i << " " << j;
    TransferSettings u = shadowed(256);
    u.mode = TransferMode::Unshadowed;
    EXPECT_TRUE(bake(scene, u)->result.matrices.empty());
}

// A sphere of radius R resting on the plane hides, from a plane point at
// distance D from its centre, a cap of half-angle α (sin α = R/D, solid
// angle 2π(1 − cos α)), entirely above the horizon. M_00 = 1 − Ω/(4π) and,
// for the cap's axis a, the l = 1 block is I − ∫_cap y yᵀ with
// ∫_cap Y1(ω)Y1(ω)ᵀ = (3/(4π)) ∫_cap ω ωᵀ, whose a-a entry is
// (3/(4π)) 2π (1 − cos³α)/3. Tolerances: 4096 QMC directions give ~1e-3
// per vertex on a visibility edge, and the 64 × 32 sphere is inscribed in
// the true one (radius short by ≤ 1 − cos(π/32) ≈ 5e-3: Ω short by ~1%);
// 0.004 per entry. Negative control: with the plane and sphere apart
// (sphere lifted out of view of the plane's upper side it is not), the
// entries move by far more than that (checked by the sign of the change).
TEST(GlossyTransfer, SphereOverPlaneHidesTheAnalyticCap) {
    Scene scene;
    const double R = 1;
    scene.primitives.push_back(sphere(0, R, 0, R, 32, 64));
    scene.primitives.push_back(plane(3, 12));
    const auto b = bake(scene, shadowed(4096));
    const std::size_t n = 25, first = b->offset[1];
    int checked = 0;
    double worst = 0;
    for (std::size_t v = 0; v < scene.primitives[1].positions.size(); ++v) {
        const Float3& p = scene.primitives[1].positions[v];
        const double D = std::sqrt(p[0] * p[0] + R * R + p[2] * p[2]);
        if (std::abs(p[0]) > 2.6 || std::abs(p[2]) > 2.6 || D < 1.3) continue;  // away from the edge and the contact
        const double ca = std::sqrt(1 - R * R / (D * D)), omega = 2 * kPi * (1 - ca);
        const Vec3 a = normalized({-p[0], R, -p[2]});
        const float* M = &b->result.matrices[(first + v) * n * n];
        const double m00 = 1 - omega / (4 * kPi);
        // The l = 1 block in the direction a: Y1 = √(3/(4π)) (y, z, x).
        const double y1[3] = {a[1], a[2], a[0]};
        double aMa = 0;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) aMa += y1[i] * M[(1 + i) * n + 1 + j] * y1[j];
        const double expectAMa = 1 - 3 / (4 * kPi) * 2 * kPi * (1 - ca * ca * ca) / 3;
        EXPECT_NEAR(M[0], m00, 0.004) << "vertex " << v << " D " << D;
        EXPECT_NEAR(aMa, expectAMa, 0.004) << "vertex " << v << " D " << D;
        EXPECT_LT(M[0], 1 - 0.5 * omega / (4 * kPi));  // the cap is really hidden
        worst = std::max({worst, std::abs(M[0] - m00), std::abs(aMa - expectAMa)});
        ++checked;
    }
    std::printf("sphere over plane, 4096 rays: %d plane vertices, worst |M - closed form| %.2e\n", checked, worst);
    EXPECT_GT(checked, 40);
}

TEST(GlossyTransfer, BitIdenticalForAnyThreadCount) {
    Scene scene;
    scene.primitives.push_back(sphere(0, 1, 0, 1, 12, 24));
    scene.primitives.push_back(plane(3, 8));
    std::vector<float> one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = bake(scene, shadowed(128))->result.matrices;
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = bake(scene, shadowed(128))->result.matrices;
    }
    EXPECT_FALSE(one.empty());
    EXPECT_EQ(one, two);
}

// R_p maps world coefficients to local ones: for f = Y_i (world), the local
// function f(Rᵀu) has coefficients R e_i, so Σ_k R_ki Y_k(R ω) = Y_i(ω).
// 1e-12: the rotation's exact quadrature leaves round-off only.
TEST(GlossyTransfer, LocalFrameRotationTurnsTheBasis) {
    std::mt19937_64 rng(3);
    std::normal_distribution<double> g;
    const int lmax = 6, n = shCount(lmax);
    for (int trial = 0; trial < 5; ++trial) {
        const Vec3 nrm = normalized({g(rng), g(rng), g(rng)});
        const std::vector<double> R = localFrameRotation(nrm, lmax);
        std::array<double, 3> t, b;
        orthonormalBasis(nrm, t, b);
        for (int k = 0; k < 5; ++k) {
            const Vec3 w = normalized({g(rng), g(rng), g(rng)});
            const Vec3 u{dot(t, w), dot(b, w), dot(nrm, w)};
            const std::vector<double> yw = evalSH(lmax, w[0], w[1], w[2]), yu = evalSH(lmax, u[0], u[1], u[2]);
            for (int i = 0; i < n; ++i) {
                double s = 0;
                for (int q = 0; q < n; ++q) s += R[q * n + i] * yu[q];
                EXPECT_NEAR(s, yw[i], 1e-12);
            }
        }
    }
}

TEST(GlossyTransfer, RefusesMatricesThatDoNotFit) {
    EXPECT_EQ(glossyMatrixBytes(1000, 4, 4), 1000u * 625 * 4);
    try {
        checkGlossyMemory("big.glb", 100000000, 6, 4, std::uint64_t(1) << 30);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("960400000000 bytes"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("big.glb"), std::string::npos) << e.what();
    }
    EXPECT_NO_THROW(checkGlossyMemory("small.glb", 1000, 6, 4, std::uint64_t(1) << 30));
    Scene scene;
    scene.primitives.push_back(sphere(0, 0, 0, 1, 4, 8));
    EXPECT_THROW(bake(scene, shadowed(16, kMaxGlossyLmax + 1)), Error);
    TransferSettings inter = shadowed(16);
    inter.mode = TransferMode::Interreflected;
    EXPECT_THROW(bake(scene, inter), Error);
}

// Issue 15, item 5: a unit sphere (convex: M = I) of white rough metal
// (base colour 1, metallic 1: F = 1, f = D V) under sky.exr projected to
// lmax L with a Hann window (studio.exr's band-limited radiance, windowed or
// not, is negative over part of the sphere, where a relative error means
// nothing; the test asserts the reference is positive everywhere it looks).
// At 120 surface points p, each seen from its own view direction v
// (between 0° and 80° from the normal), the bake's exit radiance
// Σ_k w_k y(v_local)ᵀ B_kᵀ R_p M_p L is compared with B(v) =
// ∫ L_L(ω) f(ω, v) max(0, n·ω) dω integrated over 2^17 Fibonacci directions
// (65,536 above each point's horizon, ~0.01 rad apart: ≥ 10 across the
// narrowest lobe, α = 0.0625) with the BRDF evaluated in full
// (brdfValue). What remains is the method's own error: the view dependence
// band-limited to L. The bounds are the measured errors (lmax 4: mean
// 2.75 / 0.55 / 0.38%, lmax 6: 1.67 / 0.30 / 0.13% at roughness 0.25 / 0.5
// / 0.8) with ~30% margin, and the goal (≤ 2% mean at roughness
// 0.5, lmax 4).
TEST(GlossyTransfer, RoughMetalSphereMatchesNumericalIntegration) {
    const std::vector<Vec3> dirs = fibonacciSphere(1 << 17);
    const double dw = 4 * kPi / double(dirs.size());
    const BrdfSpec material = parseBrdf("material");
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> uni(0, 1);
    struct Pixel {
        Vec3 n, v;
    };
    std::vector<Pixel> pixels;
    for (int k = 0; k < 120; ++k) {
        const Vec3 n = normalized({2 * uni(rng) - 1, 2 * uni(rng) - 1, 2 * uni(rng) - 1});
        std::array<double, 3> t, b;
        orthonormalBasis(n, t, b);
        const double th = 80.0 / 180 * kPi * std::sqrt(uni(rng)), ph = 2 * kPi * uni(rng);
        Vec3 v;
        for (int c = 0; c < 3; ++c)
            v[c] = std::sin(th) * std::cos(ph) * t[c] + std::sin(th) * std::sin(ph) * b[c] + std::cos(th) * n[c];
        pixels.push_back({n, v});
    }
    struct Bound {
        int lmax;
        double roughness, mean, max;
    };
    const Bound bounds[] = {{4, 0.25, 0.036, 0.16}, {4, 0.5, 0.0072, 0.039}, {4, 0.8, 0.005, 0.021},
                            {6, 0.25, 0.022, 0.13}, {6, 0.5, 0.004, 0.03}, {6, 0.8, 0.0017, 0.0056}};
    for (const Bound& bound : bounds) {
        const int lmax = bound.lmax, n = shCount(lmax);
        ProbeReader probe(test::samplePath("sky.exr"), {});
        const SHCoefficients L = applyWindow(projectProbe(probe, {lmax, {}}), parseWindow("hann")).sh;
        // L_L at every integration direction.
        std::vector<RGB> radiance(dirs.size());
        for (std::size_t d = 0; d < dirs.size(); ++d) {
            const std::vector<double> y = evalSH(lmax, dirs[d][0], dirs[d][1], dirs[d][2]);
            RGB c{0, 0, 0};
            for (int i = 0; i < n; ++i)
                for (int ch = 0; ch < 3; ++ch) c[ch] += L.rgb[i][ch] * y[i];
            radiance[d] = c;
        }
        const std::vector<BrdfLobe> lobes = brdfLobes(material, bound.roughness);
        const std::vector<RGB> weights = brdfLobeWeights(material, {1, 1, 1}, 1.0);
        std::vector<std::vector<double>> B;
        for (const BrdfLobe& lobe : lobes) B.push_back(brdfMatrix(lobe, lmax));
        double sum = 0, worst = 0;
        for (const Pixel& px : pixels) {
            std::array<double, 3> t, b;
            orthonormalBasis(px.n, t, b);
            const Vec3 vl{dot(t, px.v), dot(b, px.v), dot(px.n, px.v)};
            // The bake's side: t_local = R_p M_p L with M_p = I (convex).
            const std::vector<double> R = localFrameRotation(px.n, lmax), yv = evalSH(lmax, vl[0], vl[1], vl[2]);
            RGB bake{0, 0, 0};
            for (int ch = 0; ch < 3; ++ch) {
                std::vector<double> tl(n, 0.0);
                for (int i = 0; i < n; ++i)
                    for (int q = 0; q < n; ++q) tl[i] += R[i * n + q] * L.rgb[q][ch];
                for (std::size_t k = 0; k < lobes.size(); ++k) bake[ch] += weights[k][ch] * lobeExitRadiance(B[k], tl, yv);
            }
            // The reference.
            RGB ref{0, 0, 0};
            for (std::size_t d = 0; d < dirs.size(); ++d) {
                const Vec3& w = dirs[d];
                const double cn = dot(px.n, w);
                if (cn <= 0) continue;
                const RGB f = brdfValue(material, {1, 1, 1}, 1.0, bound.roughness, {dot(t, w), dot(b, w), cn}, vl);
                for (int ch = 0; ch < 3; ++ch) ref[ch] += radiance[d][ch] * f[ch] * cn * dw;
            }
            const double e = std::abs(luminance(bake) - luminance(ref)) / luminance(ref);
            ASSERT_GT(luminance(ref), 0) << "the band-limited lighting must be positive for relative errors";
            sum += e;
            worst = std::max(worst, e);
        }
        const double mean = sum / pixels.size();
        std::printf("white metal sphere, sky.exr (Hann), lmax %d, roughness %.2f: mean relative error %.2f%%, max %.2f%% (%zu pixels)\n",
                    lmax, bound.roughness, 100 * mean, 100 * worst, pixels.size());
        EXPECT_LE(mean, bound.mean) << "lmax " << lmax << " roughness " << bound.roughness;
        EXPECT_LE(worst, bound.max) << "lmax " << lmax << " roughness " << bound.roughness;
    }
}
