// Diffuse radiance transfer (Sloan, Kautz & Snyder 2002, §5) for a set of
// sample points, against a scene's ray tracer.
//
// The conventions (SPEC §2), which every output states:
//  - T_i = (1/π) ∫ Y_i(s) max(n·s, 0) V(s) ds for shadowed transfer, and
//    (1/π) Â_l Y_i(n) for unshadowed transfer: 1/π included, the receiver's
//    albedo excluded, so a renderer computes B = ρ(x) Σ_i L_i T_i with L_i
//    the radiance coefficients of `shbake project` (sh.h basis);
//  - interreflected transfer adds light arriving from hit points q,
//    ρ_q · T(q) with T(q) interpolated over q's triangle, bounce after bounce:
//    it is RGB (bounced light takes the colour of what it hits); the other
//    modes are monochrome.
//
// Samples (where transfer is computed: vertices now, texels later) are kept
// apart from transfer (a vector per sample now, a matrix later): a SampleSet
// says where and what rays from each sample must ignore, a HitShading says
// how a hit point's transfer follows from the samples' transfer.
//
// Monte Carlo: directions are cosine-weighted, pdf = cos θ / π, so the
// estimator is T_i ≈ (1/N) Σ_j Y_i(s_j) V(s_j). Sample s uses the sequence
// seeded by hashSeed(seed, s): results do not depend on thread count or on
// the order samples are processed in, and any subset of samples can be baked
// alone (shards) with the same result.
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/gltf.h"
#include "shbake/raytrace.h"
#include "shbake/sampling.h"
#include "shbake/scene.h"

namespace shbake {

enum class TransferMode { Unshadowed, Shadowed, Interreflected, Auto };
const char* transferModeName(TransferMode mode);  // "unshadowed", ...

// Points where transfer is computed, in the world frame.
struct SampleSet {
    std::vector<Float3> positions;  // the sample point itself (what T describes)
    std::vector<Float3> normals;    // unit
    std::vector<Float3> origins;    // where its rays start (see vertexSamples)
    // Global triangle ids of the tracer that rays from sample s ignore:
    // excluded[excludedStart[s] .. excludedStart[s+1]), sorted.
    std::vector<std::uint64_t> excludedStart{0};
    std::vector<std::uint32_t> excluded;
    std::size_t size() const { return positions.size(); }
    std::span<const std::uint32_t> excludedOf(std::size_t s) const {
        return {excluded.data() + excludedStart[s], excluded.data() + excludedStart[s + 1]};
    }
};

// The samples at the vertices of the scene primitives with withSamples[p]:
// sample offset[p] + i is vertex i of primitive p (offset[p] = -1 when it
// has none). The tracer must hold primitive p as its geometry p.
//
// Ray origins (robust at any scene scale, SPEC §3): rays from a vertex
//  - ignore the triangles that use the vertex, and the triangles of other
//    primitives or seams that have a corner at the same position and face
//    within 45° of the vertex normal (the same surface): at t = 0 their hit
//    is an accident of rounding;
//  - start from the vertex moved by δ toward the centroid of its triangles
//    and δ along its normal, δ = 10^-3 × the mean length of its edges (at
//    least 4 ulps of the scene's largest coordinate). A face meeting the
//    surface at a crease (the wall beside a floor) is then in front of the
//    origin and occludes as it does for points just inside the face; and the
//    whole construction scales with the scene.
SampleSet vertexSamples(const Scene& scene, const std::vector<char>& withSamples, const std::vector<char>& blockers,
                        const RayTracer& tracer, std::vector<std::int64_t>& offset);

// How the transfer at a ray's hit point follows from the samples': a sum of
// up to four (sample, RGB weight) terms with the hit surface's albedo folded
// into the weights. shade() returns false for a hit that reflects nothing
// towards the ray (a back face, or black albedo).
struct HitTerm {
    std::uint32_t sample;
    std::array<float, 3> weight;
};
class HitShading {
public:
    virtual ~HitShading() = default;
    virtual bool shade(const RayHit& hit, const float dir[3], HitTerm terms[4], int& count) const = 0;
};

// Hits on the vertex samples of vertexSamples(): barycentric interpolation
// of the triangle's three vertices; ρ from albedoAt() (base colour factor ×
// texture); a hit on the back of a face (the ray meets it along its
// interpolated normal) reflects nothing.
class VertexHitShading : public HitShading {
public:
    VertexHitShading(const Scene& scene, const std::vector<std::int64_t>& offset) : scene_(scene), offset_(offset) {}
    bool shade(const RayHit& hit, const float dir[3], HitTerm terms[4], int& count) const override;

private:
    const Scene& scene_;
    const std::vector<std::int64_t>& offset_;
};

constexpr int kDefaultLmax = 4;          // the 2002 paper's 25 coefficients
constexpr int kMaxTransferLmax = 8;
constexpr int kDefaultRays = 256;
constexpr int kDefaultBounces = 100;     // the most; --tolerance usually stops first
constexpr double kDefaultTolerance = 1e-3;

struct TransferSettings {
    TransferMode mode = TransferMode::Shadowed;
    int lmax = kDefaultLmax;
    int rays = kDefaultRays;          // per sample
    Sequence sequence = Sequence::Sobol;
    std::uint64_t seed = 0;
    int bounces = kDefaultBounces;    // the most interreflection bounces
    double tolerance = kDefaultTolerance;
    // Called now and then with the fraction of rays traced, from any thread
    // (never twice at once).
    std::function<void(double)> progress;
};

struct TransferResult {
    TransferMode mode = TransferMode::Unshadowed;  // the mode computed (auto resolved)
    int lmax = 0;
    int channels = 1;                 // 1 (mono) or 3 (RGB)
    // values[(s * channels + c) * shCount(lmax) + i]: T_i of channel c at sample s.
    std::vector<float> values;
    std::uint64_t rays = 0;           // rays traced
    std::uint64_t hits = 0;           // rays that hit the scene
    // Interreflection: the energy each bounce added, bounceEnergy[b-1] for
    // bounce b, as a fraction of the direct transfer's (energy: the sum over
    // samples and channels of T_00, the response to a constant environment).
    std::vector<double> bounceEnergy;
    // Auto: how much visibility changes the transfer (relative L2 over all
    // samples and coefficients, same directions with and without V), and how
    // the mode was chosen.
    double visibilityChange = 0;
    std::string reason;
    // Wall-clock seconds of the ray pass and of all bounces (for benchmarks).
    double traceSeconds = 0, bounceSeconds = 0;
    std::size_t sampleCount() const { return values.size() / (std::size_t(channels) * std::size_t((lmax + 1) * (lmax + 1))); }
};

// The closed form (1/π) Â_l Y_lm(n): no rays.
TransferResult unshadowedTransfer(const SampleSet& samples, int lmax);

// Any mode. `shading` may be null for unshadowed and shadowed transfer.
// Throws Error("", ...) on a bad setting.
TransferResult computeTransfer(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
                               const TransferSettings& settings);

// The glTF vertex attributes of samples [first, first + count) (a primitive's
// vertices), in the transfer format's vertex-attributes encoding
// (transfer_format.h).
std::vector<AddedAttribute> transferAttributes(const TransferResult& t, std::size_t first, std::size_t count);

// The conventions and bake settings written into the glTF's extras.
nlohmann::json transferConventions(const TransferResult& t, const TransferSettings& settings);

}  // namespace shbake
