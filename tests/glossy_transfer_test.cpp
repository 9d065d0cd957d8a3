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
#include <optional>
#include <random>
#include <tuple>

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

// ---------------------------------------------------------------------------
// Interreflected glossy transfer (issue 15, item 1).

namespace {

// A w × w grid of quads from corner o along u and v, wound so u × v is its
// front; then turned to face the point `inside`.
ScenePrimitive quadGrid(Vec3 o, Vec3 u, Vec3 v, int w, const Vec3& inside, const RGB& albedo) {
    ScenePrimitive p;
    p.nodeName = "wall";
    Vec3 nrm = normalized(cross(u, v));
    const Vec3 centre{o[0] + 0.5 * (u[0] + v[0]), o[1] + 0.5 * (u[1] + v[1]), o[2] + 0.5 * (u[2] + v[2])};
    const bool flip = dot(nrm, sub(inside, centre)) < 0;
    if (flip) nrm = {-nrm[0], -nrm[1], -nrm[2]};
    for (int i = 0; i <= w; ++i)
        for (int j = 0; j <= w; ++j) {
            p.positions.push_back(toFloat3({o[0] + u[0] * j / w + v[0] * i / w, o[1] + u[1] * j / w + v[1] * i / w,
                                            o[2] + u[2] * j / w + v[2] * i / w}));
            p.normals.push_back(toFloat3(nrm));
        }
    for (int i = 0; i < w; ++i)
        for (int j = 0; j < w; ++j) {
            const std::uint32_t a = i * (w + 1) + j, b = a + 1, c = a + w + 1, d = c + 1;
            if (flip) p.triangles.insert(p.triangles.end(), {a, c, b, b, c, d});
            else p.triangles.insert(p.triangles.end(), {a, b, c, b, d, c});
        }
    p.baseColorFactor = {float(albedo[0]), float(albedo[1]), float(albedo[2]), 1};
    return p;
}

// An open box: the floor y = 0 and four walls of height 1 over [-1, 1]²,
// all facing in, open at the top (primitive 0 the floor).
Scene openBox(const RGB& floorAlbedo, const RGB& wallAlbedo, int w) {
    Scene scene;
    const Vec3 inside{0, 0.5, 0};
    scene.primitives.push_back(quadGrid({-1, 0, -1}, {2, 0, 0}, {0, 0, 2}, w, inside, floorAlbedo));
    scene.primitives.push_back(quadGrid({-1, 0, -1}, {0, 0, 2}, {0, 1, 0}, w, inside, wallAlbedo));
    scene.primitives.push_back(quadGrid({1, 0, -1}, {0, 0, 2}, {0, 1, 0}, w, inside, wallAlbedo));
    scene.primitives.push_back(quadGrid({-1, 0, -1}, {2, 0, 0}, {0, 1, 0}, w, inside, wallAlbedo));
    scene.primitives.push_back(quadGrid({-1, 0, 1}, {2, 0, 0}, {0, 1, 0}, w, inside, wallAlbedo));
    return scene;
}

struct BoxBake {
    std::vector<TriangleMeshView> views;
    std::unique_ptr<RayTracer> tracer;
    std::unique_ptr<SceneHitShading> shading;
    std::vector<std::int64_t> offset;
    SampleSet samples;
};

// Samples on the floor only, every primitive blocks and reflects.
std::unique_ptr<BoxBake> boxSetup(const Scene& scene) {
    auto b = std::make_unique<BoxBake>();
    for (const ScenePrimitive& p : scene.primitives) b->views.push_back({p.positions, p.triangles});
    b->tracer = std::make_unique<RayTracer>(b->views);
    b->shading = std::make_unique<SceneHitShading>(scene);
    std::vector<char> floorOnly(scene.primitives.size(), 0);
    floorOnly[0] = 1;
    b->samples = vertexSamples(scene, floorOnly, b->offset);
    return b;
}

// (M L_c − L_c) of sample s, channel c (C = 1 or 3 matrices a sample).
std::vector<double> transferredChange(const GlossyTransferResult& r, std::size_t s, int c, const std::vector<double>& L) {
    const int n = shCount(r.lmax), C = r.channels;
    const float* M = &r.matrices[(s * C + (C == 3 ? c : 0)) * std::size_t(n) * n];
    std::vector<double> d(n);
    for (int i = 0; i < n; ++i) {
        double t = 0;
        for (int k = 0; k < n; ++k) t += M[i * n + k] * L[k];
        d[i] = t - L[i];
    }
    return d;
}

}  // namespace

// White furnace: with every albedo 1 (no roulette: β stays 1) each blocked
// ray's path escapes carrying Y_00 exactly, so a constant environment
// arrives undiminished from every direction: column 0 of every M_c is e_0
// (its bounced term cancels the shadow term ray by ray; only paths still
// inside after the bounce limit would break it). 2e-6: float32 storage of
// sums of ~0.3 (a few ulps at 1). Negative control: the shadowed matrices of
// the same scene lose the blocked fraction (M_00 ≤ 0.9 at the floor's middle).
TEST(GlossyInterreflection, WhiteFurnaceKeepsAConstantEnvironment) {
    const Scene scene = openBox({1, 1, 1}, {1, 1, 1}, 4);
    const auto b = boxSetup(scene);
    TransferSettings s = shadowed(256, 2);
    s.mode = TransferMode::Interreflected;
    const GlossyTransferResult r = computeGlossyTransfer(*b->tracer, b->samples, s, b->shading.get());
    ASSERT_EQ(r.channels, 3);
    EXPECT_EQ(r.bounceLimit, kDefaultBounces);  // ρmax = 1: only --bounces bounds the walk
    EXPECT_GT(r.hits, 0u);
    EXPECT_GT(r.bounceRays, r.hits);  // every blocked ray walks on
    const int n = 9;
    double worst = 0;
    for (std::size_t v = 0; v < b->samples.size(); ++v)
        for (int c = 0; c < 3; ++c)
            for (int i = 0; i < n; ++i) {
                const double m = r.matrices[((v * 3 + c) * n + i) * n];
                worst = std::max(worst, std::abs(m - (i == 0 ? 1.0 : 0.0)));
            }
    std::printf("white furnace: worst |M_i0 - delta_i0| %.2e over %zu floor vertices\n", worst, b->samples.size());
    EXPECT_LT(worst, 2e-6);
    const GlossyTransferResult sh = computeGlossyTransfer(*b->tracer, b->samples, shadowed(256, 2));
    const std::size_t middle = 12;  // vertex (2, 2) of the 5 × 5 floor: (0, 0, 0)
    EXPECT_LT(sh.matrices[middle * n * n], 0.9);
    EXPECT_GT(r.matrices[middle * 3 * n * n], 1 - 2e-6);
}

// The bake's sums (local-frame sums over tabulated basis values, the
// tiled kernel, the complement for mostly blocked samples, the rotation
// D A Dᵀ; glossy_transfer.h) against the definition summed the plain way:
// per sample, glossyRayDirections' world rays traced here, then for each
// blocked ray in the order j evalSH in the world frame and a rank-1 update
// in double (for interreflection the walk's β_c Y(d) of each escape,
// BounceWalker in the same order). lmax 3 (n = 16, no padding of the
// kernel's tiles), 4 and 6, 61 rays (no multiple of anything), shadowed
// and interreflected (lmax 3), on two scenes: samples with at most and with
// more than half of their rays blocked (both paths of the sums). Tolerance 1.2e-7 × max(1, |M|):
// the float32 rounding of the stored entry (half an ulp, ≤ 6e-8 below 1)
// plus the double round-off of the rotation and the complement (~1e-14).
// Negative controls: the sums without each sample's last blocked ray miss
// by more than the tolerance; so does the bake with the rotation's
// transpose in place of D (checked by hand: this test fails, and the cap
// test's worst error is 0.22 against 2.3e-3).
TEST(GlossyTransfer, SumsAreThePerRayWorldSums) {
    // The box's floor (most rays blocked) and a sphere resting on a plane
    // (the sphere's samples: from none to all).
    const Scene box = openBox({0.5, 0.6, 0.7}, {0.8, 0.5, 0.3}, 3);
    Scene ball;
    ball.primitives.push_back(sphere(0, 1, 0, 1, 6, 12));
    ball.primitives.push_back(plane(3, 4));
    const auto boxBake = boxSetup(box), ballBake = boxSetup(ball);
    std::size_t fewBlocked = 0, mostBlocked = 0;
    for (const auto& [lmax, bounces, b] : {std::tuple{3, false, boxBake.get()}, {4, false, boxBake.get()}, {6, false, boxBake.get()},
                                           {3, true, boxBake.get()}, {4, false, ballBake.get()}, {3, true, ballBake.get()}}) {
        TransferSettings s = shadowed(61, lmax);
        if (bounces) s.mode = TransferMode::Interreflected;
        const GlossyTransferResult r = computeGlossyTransfer(*b->tracer, b->samples, s, b->shading.get());
        const int n = shCount(lmax), N = s.rays, C = bounces ? 3 : 1;
        const double w = 2 * kPi / N;
        std::optional<BounceWalker> walker;
        if (bounces) walker.emplace(*b->tracer, *b->shading, s, r.bounceLimit);
        std::size_t droppedDiffers = 0;
        double worst = 0;
        std::vector<double> x(N), y(N), z(N), bounced(3 * std::size_t(n));
        std::vector<std::array<float, 3>> dirs(N);
        std::vector<RayHit> hits(N);
        for (std::size_t v = 0; v < b->samples.size(); ++v) {
            glossyRayDirections(s, b->samples.size(), v, b->samples.normals[v], x.data(), y.data(), z.data());
            for (int j = 0; j < N; ++j) dirs[j] = {float(x[j]), float(y[j]), float(z[j])};
            std::unique_ptr<bool[]> blocked(new bool[N]);  // traced as the bake does: occlusion, or closest hits
            if (bounces) {
                b->tracer->intersect(b->samples.origins[v].data(), dirs, b->samples.excludedOf(v), hits.data());
                for (int j = 0; j < N; ++j) blocked[j] = hits[j].hit;
            } else {
                b->tracer->occluded(b->samples.origins[v].data(), dirs, b->samples.excludedOf(v), blocked.get());
            }
            std::vector<double> acc(std::size_t(n) * n, 0.0), dropped(acc), accB(3 * acc.size(), 0.0);
            std::vector<std::vector<double>> ys;
            for (int j = 0; j < N; ++j) {
                if (!blocked[j]) continue;
                ys.push_back(evalSH(lmax, x[j], y[j], z[j]));
                const std::vector<double>& yj = ys.back();
                for (int i = 0; i < n; ++i)
                    for (int k = 0; k < n; ++k) acc[i * n + k] += yj[i] * yj[k];
                if (!bounces) continue;
                walker->walk(hits[j], dirs[j].data(), std::uint32_t(j), hashSeed(s.seed, v), bounced);
                for (int c = 0; c < 3; ++c)
                    if (bounced[std::size_t(c) * n] != 0)
                        for (int i = 0; i < n; ++i)
                            for (int k = 0; k < n; ++k) accB[(c * n + i) * n + k] += yj[i] * bounced[std::size_t(c) * n + k];
            }
            (2 * ys.size() > std::size_t(N) ? mostBlocked : fewBlocked) += !ys.empty();
            for (std::size_t q = 0; q + 1 < ys.size(); ++q)
                for (int i = 0; i < n; ++i)
                    for (int k = 0; k < n; ++k) dropped[i * n + k] += ys[q][i] * ys[q][k];
            for (int c = 0; c < C; ++c) {
                const float* m = &r.matrices[(v * C + c) * n * n];
                for (int i = 0; i < n; ++i)
                    for (int k = 0; k < n; ++k) {
                        const double expected = (i == k ? 1.0 : 0.0) - w * acc[i * n + k] + (bounces ? w * accB[(c * n + i) * n + k] : 0.0);
                        const double tolerance = 1.2e-7 * std::max(1.0, std::abs(expected));
                        ASSERT_NEAR(m[i * n + k], expected, tolerance)
                            << "lmax " << lmax << " sample " << v << " channel " << c << " entry " << i << "," << k;
                        worst = std::max(worst, std::abs(m[i * n + k] - expected));
                        if (!bounces)
                            droppedDiffers += std::abs(m[i * n + k] - ((i == k ? 1.0 : 0.0) - w * dropped[i * n + k])) > tolerance;
                    }
            }
        }
        std::printf("%s, lmax %d%s: worst |M - per-ray world sums| %.2e\n", b == boxBake.get() ? "box" : "ball", lmax,
                    bounces ? " interreflected" : "", worst);
        if (!bounces) {
            EXPECT_GT(droppedDiffers, 0u) << "lmax " << lmax;
        }
        EXPECT_GT(r.hits, 0u);
    }
    std::printf("samples with at most half of their rays blocked %zu, with more than half %zu\n", fewBlocked, mostBlocked);
    EXPECT_GT(fewBlocked, 0u);
    EXPECT_GT(mostBlocked, 0u);
}

// SHEulerRotation::matrix (the glossy bake's D) is apply's linear map: its
// column k is apply of the k-th basis vector, band by band. 1e-13: both are
// products of the same orthogonal factors in different orders (round-off
// ~1e-15 an entry at lmax 8).
TEST(GlossyTransfer, EulerRotationMatrixIsApply) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> angle(-kPi, kPi);
    const int lmax = kMaxGlossyLmax, n = shCount(lmax);
    const SHEulerRotation rotation(lmax);
    std::vector<double> D(rotation.blockCount()), e(n), col(n);
    for (int trial = 0; trial < 4; ++trial) {
        const double a = angle(rng), bb = angle(rng) / 2 + kPi / 2, g = angle(rng);
        const EulerZYZ r{std::cos(a), std::sin(a), std::cos(bb), std::sin(bb), std::cos(g), std::sin(g)};
        rotation.matrix(r, D.data());
        std::size_t at = 0;
        for (int l = 0; l <= lmax; ++l) {
            const int w = 2 * l + 1;
            for (int k = 0; k < w; ++k) {
                std::fill(e.begin(), e.end(), 0.0);
                e[l * l + k] = 1;
                rotation.apply(r, e.data(), col.data());
                for (int i = 0; i < n; ++i) {
                    const bool inBand = i >= l * l && i < l * l + w;
                    EXPECT_NEAR(inBand ? D[at + (i - l * l) * w + k] : 0.0, col[i], 1e-13) << "l " << l << " k " << k << " i " << i;
                }
            }
            at += std::size_t(w) * w;
        }
    }
}

// Against an independent brute-force path tracer: coloured walls (albedo
// 0.8, 0.5, 0.2) and a grey floor (0.4) under an lmax-2 environment L_c.
// The reference estimates Δ_c = ∫ Y(ω) (L_in,c(ω) − L_c(ω)) dω over the
// upper hemisphere with 30,000 uniformly random directions per vertex
// (mt19937, no quasi-random points), each blocked one followed by a plain
// path (cosine-weighted bounces, no roulette, 40 bounces: 0.8^40 ≈ 1e-4 of
// the light left), its hit normals and albedos from the test's own box, and
// L evaluated in the escape direction; the bake's Δ_c = M_c L_c − L_c.
// Tolerance: relative L2 error of Δ ≤ 6% per vertex and channel: Monte
// Carlo noise of both (measured worst 3.9%; the reference's standard
// error, printed, ≤ 1.8% without credit for its strata; the bake's 8192
// rays about as much; with 32768 bake rays and 120,000 reference
// directions the worst falls to 1.3%: noise, not bias). Negative controls:
// the shadowed bake (no bounces) misses the bounced light, its error ≥ 18%
// on every vertex and channel (measured ≥ 23%); the bounce term with one
// channel's throughput for all three fails the 6% (checked by hand).
TEST(GlossyInterreflection, MatchesABruteForcePathTracer) {
    const RGB wall{0.9, 0.75, 0.6}, floorAlbedo{0.4, 0.4, 0.4};
    const Scene scene = openBox(floorAlbedo, wall, 4);
    const auto b = boxSetup(scene);
    const int lmax = 2, n = shCount(lmax);
    TransferSettings s = shadowed(8192, lmax);
    s.mode = TransferMode::Interreflected;
    const GlossyTransferResult r = computeGlossyTransfer(*b->tracer, b->samples, s, b->shading.get());
    const GlossyTransferResult sh = computeGlossyTransfer(*b->tracer, b->samples, shadowed(8192, lmax));
    ASSERT_EQ(r.channels, 3);
    // The environment: a bright DC term and some structure, per channel.
    std::vector<std::vector<double>> L(3, std::vector<double>(n));
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> uni(-0.4, 0.4);
    for (int c = 0; c < 3; ++c) {
        L[c][0] = 2.0 + 0.3 * c;
        for (int i = 1; i < n; ++i) L[c][i] = uni(rng);
    }
    auto envAt = [&](const double d[3], int c) {
        const std::vector<double> y = evalSH(lmax, d[0], d[1], d[2]);
        double x = 0;
        for (int i = 0; i < n; ++i) x += L[c][i] * y[i];
        return x;
    };
    auto surfaceOf = [&](const RayHit& h, RGB& albedo, Vec3& nrm, Vec3& pos) {
        const ScenePrimitive& p = scene.primitives[h.geometry];
        const std::uint32_t* t = &p.triangles[3 * std::size_t(h.triangle)];
        const Vec3 a = toVec3(p.positions[t[0]]), e1 = sub(toVec3(p.positions[t[1]]), a), e2 = sub(toVec3(p.positions[t[2]]), a);
        nrm = normalized(cross(e1, e2));
        for (int k = 0; k < 3; ++k) pos[k] = a[k] + double(h.u) * e1[k] + double(h.v) * e2[k];
        albedo = {p.baseColorFactor[0], p.baseColorFactor[1], p.baseColorFactor[2]};
    };
    std::uniform_real_distribution<double> u01(0, 1);
    double worst = 0, worstShadowed = 1e9, worstSe = 0;
    int checked = 0;
    for (std::size_t v : {6u, 12u, 13u, 18u}) {  // interior floor vertices
        const Float3 o = b->samples.origins[v];
        const Vec3 nrm = toVec3(b->samples.normals[v]);
        std::array<double, 3> tb, bb;
        orthonormalBasis(nrm, tb, bb);
        const int M = 30000, rows = 200, cols = M / rows;
        std::vector<double> sum(3 * std::size_t(n), 0.0), sum2(3 * std::size_t(n), 0.0);
        for (int k = 0; k < M; ++k) {
            // Jittered strata in (cos θ, φ).
            const double z = (k / cols + u01(rng)) / rows, phi = 2 * kPi * (k % cols + u01(rng)) / cols, rr = std::sqrt(std::max(0.0, 1 - z * z));
            const double l[3] = {rr * std::cos(phi), rr * std::sin(phi), z};
            double w[3];
            for (int q = 0; q < 3; ++q) w[q] = tb[q] * l[0] + bb[q] * l[1] + nrm[q] * l[2];
            const float wf[3] = {float(w[0]), float(w[1]), float(w[2])};
            RayHit hit = b->tracer->intersect1(o.data(), wf, {});
            if (!hit.hit) continue;
            // Radiance arriving along −w, per channel, minus the environment's.
            std::array<double, 3> beta{1, 1, 1}, Lin{0, 0, 0};
            float dir[3] = {wf[0], wf[1], wf[2]};
            for (int bounce = 0; bounce < 40 && hit.hit; ++bounce) {
                RGB albedo;
                Vec3 hn, hp;
                surfaceOf(hit, albedo, hn, hp);
                if (hn[0] * dir[0] + hn[1] * dir[1] + hn[2] * dir[2] >= 0) break;  // a back face: black
                for (int c = 0; c < 3; ++c) beta[c] *= albedo[c];
                std::array<double, 3> ht, hb;
                orthonormalBasis(hn, ht, hb);
                const double r2 = u01(rng), ph = 2 * kPi * u01(rng), sr = std::sqrt(r2);
                const double cl[3] = {sr * std::cos(ph), sr * std::sin(ph), std::sqrt(1 - r2)};
                double d[3];
                float from[3];
                for (int q = 0; q < 3; ++q) {
                    d[q] = ht[q] * cl[0] + hb[q] * cl[1] + hn[q] * cl[2];
                    dir[q] = float(d[q]);
                    from[q] = float(hp[q] + 1e-5 * hn[q]);
                }
                const std::uint32_t leaving = b->tracer->triangleOffset(hit.geometry) + hit.triangle;
                hit = b->tracer->intersect1(from, dir, std::span<const std::uint32_t>(&leaving, 1));
                if (!hit.hit)
                    for (int c = 0; c < 3; ++c) Lin[c] = beta[c] * envAt(d, c);
            }
            const std::vector<double> yw = evalSH(lmax, w[0], w[1], w[2]);
            for (int c = 0; c < 3; ++c)
                for (int i = 0; i < n; ++i) {
                    const double x = 2 * kPi * yw[i] * (Lin[c] - envAt(w, c));
                    sum[c * n + i] += x, sum2[c * n + i] += x * x;
                }
        }
        for (int c = 0; c < 3; ++c) {
            double e2 = 0, es2 = 0, ref2 = 0, se2 = 0;
            const std::vector<double> d = transferredChange(r, v, c, L[c]), ds = transferredChange(sh, v, c, L[c]);
            for (int i = 0; i < n; ++i) {
                const double mean = sum[c * n + i] / M, var = sum2[c * n + i] / M - mean * mean;
                e2 += (d[i] - mean) * (d[i] - mean), es2 += (ds[i] - mean) * (ds[i] - mean), ref2 += mean * mean;
                se2 += var / M;
            }
            const double e = std::sqrt(e2 / ref2), es = std::sqrt(es2 / ref2), se = std::sqrt(se2 / ref2);
            std::printf("vertex %zu channel %d: |dM L - ref| / |ref| %.4f (shadowed only %.3f), reference standard error %.4f\n",
                        v, c, e, es, se);
            worst = std::max(worst, e), worstShadowed = std::min(worstShadowed, es), worstSe = std::max(worstSe, se);
            ++checked;
        }
    }
    std::printf("interreflected glossy vs brute force: worst relative error %.4f, shadowed-only best %.3f, reference SE <= %.4f\n",
                worst, worstShadowed, worstSe);
    EXPECT_EQ(checked, 12);
    EXPECT_LT(worst, 0.06);
    EXPECT_GT(worstShadowed, 0.18);
    // The walls' colour reaches the floor: red's bounced light exceeds blue's.
    const std::vector<double> dr = transferredChange(r, 12, 0, L[0]), db = transferredChange(r, 12, 2, L[2]);
    EXPECT_GT(dr[0] / L[0][0], db[0] / L[2][0]);
}
