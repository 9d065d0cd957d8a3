// --transfer auto, --rays auto and --max-error for glossy bakes (prt --brdf):
// the diffuse bake's rules (quality.h) applied to transfer matrices M_p.
//  - The standard error of a bake: the relative RMS over every matrix value
//    of (M − M')/√2, M' a replicate (the same settings, seed
//    hashSeed(seed, 1)), as transferStandardError.
//  - --transfer auto: shadowed unless its matrices differ from unshadowed
//    transfer (M_p = I) by at most the tolerance, relative RMS
//    ‖M − I‖ / ‖M‖ over every value: then unshadowed (nothing stored).
//    Auto chooses between those two; interreflected glossy transfer is
//    baked when asked for (--transfer interreflected).
//  - --rays auto: 16, 32, 64, … rays (as chooseRays), the first whose
//    standard error is ≤ the tolerance.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "shbake/transfer/glossy_transfer.h"

namespace shbake {

// Relative RMS standard error of `a` from its replicate `b`.
double glossyStandardError(const GlossyTransferResult& a, const GlossyTransferResult& b);
// ‖M − I‖ / ‖M‖ over every matrix of a shadowed bake; 0 for unshadowed.
double glossyShadowChange(const GlossyTransferResult& baked);

struct GlossyBake {
    GlossyTransferResult result;
    std::optional<double> standardError;             // when measured (rays auto, max-error, auto)
    std::vector<std::pair<int, double>> raysTried;   // --rays auto: (rays, standard error)
    bool raysMet = true;                             // --rays auto met the tolerance
    double shadowChange = -1;                        // --transfer auto: glossyShadowChange of the shadowed bake
    std::string reason;                              // --transfer auto's choice, for the log and metadata
    std::uint64_t raysTraced = 0;                    // every ray traced, replicates included
};

// A glossy bake of settings.mode (Auto: as above) with `raysAuto` (up to
// maxRays) and, with `measureError`, the standard error from a replicate.
// `shading`: the hits' shading, for interreflected transfer.
GlossyBake bakeGlossy(const RayTracer& tracer, const SampleSet& samples, const TransferSettings& settings, bool raysAuto,
                      bool measureError, double tolerance, int maxRays, const HitShading* shading = nullptr);

}  // namespace shbake
