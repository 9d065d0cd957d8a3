// Diffuse radiance transfer (Sloan, Kautz & Snyder 2002, §5) for a set of
// sample points, against a scene's ray tracer.
//
// The conventions (SPEC §2), which every output states:
//  - T_i = (1/π) ∫ Y_i(s) max(n·s, 0) V(s) ds for shadowed transfer, and
//    (1/π) Â_l Y_i(n) for unshadowed transfer: 1/π included, the receiver's
//    albedo excluded, so a renderer computes B = ρ(x) Σ_i L_i T_i with L_i
//    the radiance coefficients of `shbake project` (sh.h basis);
//  - interreflected transfer adds the light that reaches the sample after
//    bouncing off the scene's surfaces (diffusely, with their albedo): it is
//    RGB (bounced light takes the colour of what it hits); the other modes
//    are monochrome.
//
// Interreflection is a random walk from each ray's hit point (path tracing
// with the sample's ray as its first segment): at a hit y the path takes
// the diffuse albedo ρ(y) (albedoAt(): base colour × (1 − metallic)) into
// its RGB throughput β, and goes on in a cosine-weighted direction about
// the hit triangle's geometric normal on the side the ray arrived from;
// when a segment escapes the scene in direction d, T_i += β Y_i(d) / N.
// Since the cosine pdf cancels the cosine and 1/π of each diffuse bounce,
// this is an unbiased estimate of the transfer with any number of bounces
// up to the limit, for any tessellation: no light is interpolated from the
// hit triangle's corners.
//  - Front and back: a hit's front face is its triangle's winding
//    (counter-clockwise in the node's frame, so the world winding is
//    reversed under a node transform of negative determinant). A front hit
//    reflects; a back hit reflects with the flipped normal on a doubleSided
//    material and otherwise ends the path (it blocks and reflects nothing).
//  - Stop rule: a path ends when it escapes, at a surface that reflects
//    nothing, by Russian roulette (after each hit it survives with
//    probability q = max_c β_c and β is divided by q: unbiased, and β never
//    exceeds 1), or after K bounces. K = min(--bounces, the smallest K with
//    ρmax^(K+1) / (1 − ρmax) ≤ tolerance), ρmax the largest albedo of the
//    scene: the transfer that paths of more than K bounces would add is at
//    most ρmax^(K+1) / (1 − ρmax) of an unoccluded sample's T_00 (each bounce
//    multiplies the light by at most ρmax). With ρmax = 1 only --bounces
//    bounds the walk.
//  - Robust origins: a bounce ray starts at the hit point (from the
//    triangle's corners and the barycentrics, in double) moved along the
//    geometric normal by max(1e-5 × the triangle's longest edge, 32 ulps of
//    its largest coordinate), and ignores the triangle it leaves (a flat
//    triangle cannot be met again from its own side).
//  - Directions: ray j of sample s leaves along R_s l_j. l_j is point j of
//    direction set p_s, the cosine-weighted hemisphere (concentric map) of
//    the 2-D sequence seeded by directionSetSeed(seed, p_s); there are
//    P = min(64, samples) sets, shared by the samples. R_s = normalFrame(n_s)
//    (sampling.h) turned about n_s by τ_s = 2π u_s: p_s is
//    hashSeed(hashSeed(seed, s), 1) mod P, u_s the top 53 bits of
//    hashSeed(hashSeed(seed, s), 0) as a fraction (rayFrame()). So each sample's N directions are a stratified
//    cosine-weighted set about its normal, and samples' errors decorrelate
//    through their sets and twists. Σ_j V_j Y(R_s l_j) = D(R_s) Σ_j V_j Y(l_j)
//    (sh.h, SHEulerRotation): the basis is evaluated once per set, each
//    sample's sums are rotated to the world frame once.
//  - Determinism: ray j of sample s uses, at bounce b, point j of the 2-D
//    sequences seeded by hashSeed(hashSeed(seed, s), 2b) (direction) and
//    hashSeed(hashSeed(seed, s), 2b + 1) (roulette), and each sample's rays
//    are summed in the order j: results do not depend on the thread count.
//
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/mesh/gltf.h"
#include "shbake/transfer/raytrace.h"
#include "shbake/core/sampling.h"
#include "shbake/mesh/scene.h"

namespace shbake {

enum class TransferMode { Unshadowed, Shadowed, Interreflected, Auto };
const char* transferModeName(TransferMode mode);  // "unshadowed", ...

// Points where transfer is computed, in the world frame.
struct SampleSet {
    std::vector<Float3> positions;  // the sample point itself (what T describes)
    std::vector<Float3> normals;    // unit
    std::vector<Float3> origins;    // where its rays start (see vertexSamples)
    // Global triangle ids of the tracer that rays from sample s ignore:
    // excluded[excludedStart[s] .. excludedStart[s+1]), sorted (none for
    // vertex samples).
    std::vector<std::uint64_t> excludedStart{0};
    std::vector<std::uint32_t> excluded;
    std::size_t size() const { return positions.size(); }
    std::span<const std::uint32_t> excludedOf(std::size_t s) const {
        return {excluded.data() + excludedStart[s], excluded.data() + excludedStart[s + 1]};
    }
};

// The samples at the vertices of the scene primitives with withSamples[p]:
// sample offset[p] + i is vertex i of primitive p (offset[p] = -1 when it
// has none).
//
// Ray origins (robust at any scene scale, SPEC §3): rays from a vertex start
// from the vertex moved by δ toward the centroid of its triangles and δ
// along its normal, δ = 10^-3 × the mean length of its edges (at least 4
// ulps of the scene's largest coordinate), and ignore no triangle. The
// origin is then in front of the vertex's own faces and of coincident ones,
// so a ray meets them only where they really stand in its way: the
// neighbouring faces of a concave vertex occlude (inside a closed mesh no
// ray escapes), a face meeting the surface at a crease (the wall beside a
// floor) occludes as it does for points just inside the face, and the
// whole construction scales with the scene.
SampleSet vertexSamples(const Scene& scene, const std::vector<char>& withSamples, std::vector<std::int64_t>& offset);

// What a ray's hit reflects (see the header comment).
struct HitSurface {
    std::array<double, 3> position{};  // the hit point, from the triangle's corners and barycentrics
    std::array<double, 3> normal{};    // unit geometric normal on the side the ray came from
    std::array<float, 3> albedo{};     // diffuse ρ, each channel ≥ 0, not all 0
    double offset = 0;                 // how far along `normal` the next ray starts
};
class HitShading {
public:
    virtual ~HitShading() = default;
    // False for a hit that reflects nothing toward the ray (the back of a
    // single-sided face, or black albedo).
    virtual bool surface(const RayHit& hit, const float dir[3], HitSurface& out) const = 0;
    // An upper bound of every albedo channel surface() returns.
    virtual double maxAlbedo() const = 0;
    // A hint that surface() will be asked about `hit` soon (its data may be
    // fetched into cache now, overlapping the misses of many hits).
    virtual void prefetch(const RayHit&) const {}
};

// Hits on the triangles of a Scene whose primitive p is the tracer's
// geometry p: albedo from albedoAt(), front faces from the winding and the
// node transform's determinant, ScenePrimitive::doubleSided honoured.
class SceneHitShading : public HitShading {
public:
    explicit SceneHitShading(const Scene& scene);
    bool surface(const RayHit& hit, const float dir[3], HitSurface& out) const override;
    double maxAlbedo() const override { return maxAlbedo_; }
    void prefetch(const RayHit& hit) const override;

private:
    struct TriangleShading {
        std::array<double, 3> normal;  // unit, from the winding and the node transform's mirroring
        double offset;                 // HitSurface::offset of its hits
    };
    const Scene& scene_;
    std::vector<std::vector<TriangleShading>> triangles_;  // per primitive, per triangle
    double maxAlbedo_ = 0;
};

constexpr int kDefaultLmax = 4;          // the 2002 paper's 25 coefficients
constexpr int kMaxTransferLmax = 8;
constexpr int kDefaultRays = 256;
constexpr int kDefaultBounces = 100;     // the most; the --tolerance bound usually stops first
constexpr double kDefaultTolerance = 1e-3;

struct TransferSettings {
    TransferMode mode = TransferMode::Shadowed;
    int lmax = kDefaultLmax;
    int rays = kDefaultRays;          // per sample
    Sequence sequence = Sequence::Sobol;
    std::uint64_t seed = 0;
    int bounces = kDefaultBounces;    // the most interreflection bounces
    // Bounds the transfer dropped by the bounce limit (header comment), and
    // auto's thresholds.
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
    std::uint64_t rays = 0;           // rays traced from the samples (samples × rays)
    std::uint64_t hits = 0;           // of those, rays that hit the scene
    std::uint64_t bounceRays = 0;     // rays traced from hit points (interreflection)
    // Interreflection: the energy each bounce added, bounceEnergy[b-1] for
    // bounce b, as a fraction of the direct transfer's (energy: the sum over
    // samples and channels of T_00, the response to a constant environment);
    // one entry per bounce up to the limit.
    std::vector<double> bounceEnergy;
    int bounceLimit = 0;              // K of the stop rule
    double maxAlbedo = 0;             // ρmax of the stop rule
    double bounceBound = 0;           // ρmax^(K+1) / (1 − ρmax): the most the limit drops, of an open sample's T_00
    // The standard error of each sample's T_00, per channel (index
    // s * channels + c), from the variance of its rays' contributions: exact
    // for independent directions (Sequence::Random), an overestimate for
    // Sobol points.
    std::vector<float> standardError00;
    // Auto: how much visibility changes the transfer (relative L2 over all
    // samples and coefficients, same directions with and without V), and how
    // the mode was chosen.
    double visibilityChange = 0;
    std::string reason;
    double traceSeconds = 0;          // wall-clock seconds of the rays (for benchmarks)
    std::size_t sampleCount() const { return values.size() / (std::size_t(channels) * std::size_t((lmax + 1) * (lmax + 1))); }
};

// The ray directions of computeTransfer (header comment, Directions): the
// number of direction sets for `samples` samples, set p's sequence seed,
// and sample s's set and frame (normal: the sample's normal).
constexpr std::size_t kTransferDirectionSets = 64;
std::size_t directionSetCount(std::size_t samples);
std::uint64_t directionSetSeed(std::uint64_t seed, std::size_t set);
struct RayFrame {
    std::size_t set = 0;
    EulerZYZ frame;
};
RayFrame rayFrame(std::uint64_t seed, std::size_t sampleCount, std::size_t s, const Float3& normal);

// The closed form (1/π) Â_l Y_lm(n): no rays.
TransferResult unshadowedTransfer(const SampleSet& samples, int lmax);

// Any mode. `shading` may be null for unshadowed and shadowed transfer.
// Throws Error("", ...) on a bad setting.
TransferResult computeTransfer(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
                               const TransferSettings& settings);

// The interreflection's random walk (header comment) for other bakes
// (glossy transfer, glossy_transfer.h), the same code as computeTransfer's:
// the light a blocked ray brings back after bouncing off the scene.
// bounceLimit() is K of the stop rule for the settings and ρmax.
int interreflectionBounceLimit(const TransferSettings& settings, double maxAlbedo);
class BounceWalker {
public:
    BounceWalker(const RayTracer& tracer, const HitShading& shading, const TransferSettings& settings, int K);
    ~BounceWalker();
    // Ray j of the sample whose seed is hashSeed(settings.seed, s), first hit
    // `hit` along `dir`: out (3 n values, channel-major) = β_c Y_i(d) for a
    // path that escapes in direction d with throughput β, else 0 (the bounce
    // sequences as computeTransfer's for ray j).
    void walk(const RayHit& hit, const float dir[3], std::uint32_t j, std::uint64_t seed, std::span<double> out);
    std::uint64_t bounceRays() const;   // rays traced from hit points so far
    std::uint64_t reflections() const;  // hits that reflected so far

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// The glTF vertex attributes of samples [first, first + count) (a primitive's
// vertices), in the transfer format's vertex-attributes encoding
// (transfer_format.h).
std::vector<AddedAttribute> transferAttributes(const TransferResult& t, std::size_t first, std::size_t count);

// The conventions and bake settings written into the glTF's extras.
nlohmann::json transferConventions(const TransferResult& t, const TransferSettings& settings);

}  // namespace shbake
