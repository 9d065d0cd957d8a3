// Glossy bakes' auto choices and quality gate (glossy_quality.h): the
// standard error and the shadowing change against closed forms, --transfer
// auto on a convex mesh (M = I exactly: unshadowed) and on a sphere over a
// plane (shadowed), --rays auto's doubling and its stopping rule, and
// --max-error's replicate (another seed: a replicate with the same seed
// would give 0).
#include "shbake/quality/glossy_quality.h"

#include <cmath>

#include <gtest/gtest.h>

#include "shbake/quality/quality.h"
#include "shbake/core/sampling.h"
#include "test_util.h"

using namespace shbake;

namespace {

struct Fixture {
    Scene scene;
    std::vector<TriangleMeshView> views;
    std::unique_ptr<RayTracer> tracer;
    std::vector<std::int64_t> offset;
    SampleSet samples;
    explicit Fixture(bool withPlane) {
        scene.primitives.push_back(test::sphere(0, 1, 0, 1, 8, 16));
        if (withPlane) scene.primitives.push_back(test::plane(3, 6));
        for (const ScenePrimitive& p : scene.primitives) views.push_back({p.positions, p.triangles});
        tracer = std::make_unique<RayTracer>(views);
        samples = vertexSamples(scene, std::vector<char>(scene.primitives.size(), 1), offset);
    }
};

TransferSettings settingsOf(TransferMode mode, int rays) {
    TransferSettings s;
    s.mode = mode;
    s.rays = rays;
    s.lmax = 2;
    return s;
}

}  // namespace

// Closed forms: RMS((a − b)/√2) / RMS(a) = √((1/2) / 5) for a = (1, 0, 2),
// b = (0, 0, 2); ‖M − I‖ / ‖M‖ = √(0.0625 / 1.5625) = 0.2 for two 1 × 1
// matrices 0.75 and 1. Tolerance: double round-off of a few operations.
TEST(GlossyQuality, StandardErrorAndShadowChangeClosedForms) {
    EXPECT_NEAR(replicateStandardError({1, 0, 2}, {0, 0, 2}), std::sqrt(0.1), 1e-15);
    GlossyTransferResult r;
    r.mode = TransferMode::Shadowed, r.lmax = 0, r.matrices = {0.75f, 1.0f};
    EXPECT_NEAR(glossyShadowChange(r), 0.2, 1e-15);
    r.matrices.clear();  // unshadowed: M = I
    EXPECT_EQ(glossyShadowChange(r), 0.0);
}

// --transfer auto: a convex sphere blocks nothing (change 0: unshadowed,
// nothing stored); over a plane it hides part of the plane's sky (shadowed,
// the change the same as a shadowed bake's with the same settings, bit for
// bit).
TEST(GlossyQuality, TransferAutoChoosesByTheShadowingChange) {
    const Fixture convex(false), shadowed(true);
    GlossyBake a = bakeGlossy(*convex.tracer, convex.samples, settingsOf(TransferMode::Auto, 64), false, false, 0.01, 4096);
    EXPECT_EQ(a.result.mode, TransferMode::Unshadowed);
    EXPECT_TRUE(a.result.matrices.empty());
    EXPECT_EQ(a.shadowChange, 0.0);
    EXPECT_EQ(a.reason.rfind("unshadowed: ", 0), 0u) << a.reason;
    GlossyBake b = bakeGlossy(*shadowed.tracer, shadowed.samples, settingsOf(TransferMode::Auto, 64), false, false, 0.01, 4096);
    EXPECT_EQ(b.result.mode, TransferMode::Shadowed);
    const double change = glossyShadowChange(computeGlossyTransfer(*shadowed.tracer, shadowed.samples, settingsOf(TransferMode::Shadowed, 64)));
    EXPECT_EQ(b.shadowChange, change);
    EXPECT_GT(change, 0.01);
    EXPECT_EQ(b.reason.rfind("shadowed: ", 0), 0u) << b.reason;
    // A tolerance above the change: unshadowed.
    GlossyBake c = bakeGlossy(*shadowed.tracer, shadowed.samples, settingsOf(TransferMode::Auto, 64), false, false, change * 1.01, 4096);
    EXPECT_EQ(c.result.mode, TransferMode::Unshadowed);
}

// --rays auto doubles from 16 and stops at the first count within the
// tolerance; the errors fall with the rays (Monte Carlo N^-1/2, scrambled
// Sobol up to ~N^-3/4 on visibility edges: a factor 1.4 .. 4 from 16 to 64
// rays). --max-error's error is that of a replicate with seed hashSeed(seed, 1).
TEST(GlossyQuality, RaysAutoAndReplicate) {
    const Fixture f(true);
    const double tolerance = 0.03;
    GlossyBake b = bakeGlossy(*f.tracer, f.samples, settingsOf(TransferMode::Shadowed, 1), true, false, tolerance, 4096);
    ASSERT_GE(b.raysTried.size(), 3u);
    for (std::size_t k = 0; k < b.raysTried.size(); ++k) EXPECT_EQ(b.raysTried[k].first, 16 << k);
    EXPECT_TRUE(b.raysMet);
    EXPECT_LE(b.raysTried.back().second, tolerance);
    EXPECT_GT(b.raysTried[b.raysTried.size() - 2].second, tolerance);
    const double ratio = b.raysTried[0].second / b.raysTried[2].second;
    EXPECT_GT(ratio, 1.4);
    EXPECT_LT(ratio, 4.0);
    EXPECT_EQ(*b.standardError, b.raysTried.back().second);

    TransferSettings s = settingsOf(TransferMode::Shadowed, 16);
    GlossyBake m = bakeGlossy(*f.tracer, f.samples, s, false, true, tolerance, 4096);
    TransferSettings r = s;
    r.seed = hashSeed(s.seed, 1);
    const GlossyTransferResult replicate = computeGlossyTransfer(*f.tracer, f.samples, r);
    EXPECT_EQ(*m.standardError, glossyStandardError(m.result, replicate));
    EXPECT_EQ(*m.standardError, b.raysTried[0].second);  // the same bake and replicate as rays auto's first
    EXPECT_GT(*m.standardError, 0.0);                     // the same seed would give exactly 0
    EXPECT_EQ(m.raysTraced, 2 * m.result.rays);
}
