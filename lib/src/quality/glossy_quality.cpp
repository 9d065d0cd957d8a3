#include "shbake/quality/glossy_quality.h"

#include <cmath>
#include <cstdio>


#include "shbake/core/error.h"
#include "shbake/quality/quality.h"
#include "shbake/core/sampling.h"
#include "shbake/core/sh.h"

namespace shbake {

double glossyStandardError(const GlossyTransferResult& a, const GlossyTransferResult& b) {
    return replicateStandardError(a.matrices, b.matrices);
}

double glossyShadowChange(const GlossyTransferResult& baked) {
    if (baked.matrices.empty()) return 0;
    const std::size_t n = baked.coefficients(), nn = n * n;
    double d2 = 0, m2 = 0;
    for (std::size_t k = 0; k < baked.matrices.size(); ++k) {
        const std::size_t e = k % nn;
        const double m = baked.matrices[k], d = m - (e / n == e % n ? 1.0 : 0.0);
        d2 += d * d, m2 += m * m;
    }
    return m2 == 0 ? 0 : std::sqrt(d2 / m2);
}

namespace {

GlossyTransferResult replicate(const RayTracer& tracer, const SampleSet& samples, TransferSettings settings,
                               const HitShading* shading) {
    settings.seed = hashSeed(settings.seed, 1);
    return computeGlossyTransfer(tracer, samples, settings, shading);
}

}  // namespace

GlossyBake bakeGlossy(const RayTracer& tracer, const SampleSet& samples, const TransferSettings& settings, bool raysAuto,
                      bool measureError, double tolerance, int maxRays, const HitShading* shading) {
    GlossyBake bake;
    TransferSettings s = settings;
    if (s.mode == TransferMode::Auto) s.mode = TransferMode::Shadowed;
    const bool shadowed = s.mode != TransferMode::Unshadowed;  // traced: shadowed or interreflected
    if (shadowed && raysAuto) {
        for (int rays = 16;; rays *= 2) {
            s.rays = rays;
            bake.result = {};  // at most a bake and its replicate at once (prt's memory check)
            GlossyTransferResult a = computeGlossyTransfer(tracer, samples, s, shading),
                                 b = replicate(tracer, samples, s, shading);
            const double e = glossyStandardError(a, b);
            bake.raysTried.push_back({rays, e});
            bake.raysTraced += a.rays + b.rays;
            bake.result = std::move(a);
            bake.standardError = e;
            if (e <= tolerance || 2 * rays > maxRays) {
                bake.raysMet = e <= tolerance;
                break;
            }
        }
    } else {
        bake.result = computeGlossyTransfer(tracer, samples, s, shading);
        bake.raysTraced = bake.result.rays;
        if (!shadowed) bake.standardError = 0.0;  // the closed form
        else if (measureError) {
            const GlossyTransferResult b = replicate(tracer, samples, s, shading);
            bake.raysTraced += b.rays;
            bake.standardError = glossyStandardError(bake.result, b);
        }
    }
    if (settings.mode == TransferMode::Auto) {
        bake.shadowChange = glossyShadowChange(bake.result);
        char change[160];
        std::snprintf(change, sizeof change, "shadowing changes the matrices by %.3g%% (relative RMS of M - I), tolerance %.3g%%",
                      100 * bake.shadowChange, 100 * tolerance);
        if (bake.shadowChange <= tolerance) {
            bake.result.mode = TransferMode::Unshadowed;
            bake.result.matrices.clear();
            bake.result.matrices.shrink_to_fit();
            bake.standardError = 0.0;
            bake.reason = std::string("unshadowed: ") + change;
        } else {
            bake.reason = std::string("shadowed: ") + change;
        }
    }
    return bake;
}

}  // namespace shbake
