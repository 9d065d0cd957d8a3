#include "shbake/transfer/transfer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"
#include "shbake/mesh/transfer_format.h"

namespace shbake {

namespace {

// -1 where the node transform mirrors (front faces then turn clockwise).
double determinantSign(const Mat4& world) { return linearDeterminant(world) < 0 ? -1.0 : 1.0; }

constexpr double kOriginShift = 1e-3;  // δ relative to the mean edge length
constexpr double kHitShift = 1e-5;     // a bounce origin's offset relative to the longest edge
constexpr double kHitUlps = 32;        // ... and its floor, in ulps of the largest coordinate
// The directions of all of computeTransfer's sets tabulated at a time,
// with their basis values (lmax 4: 3.3 MB, lmax 8: 10.6 MB).
constexpr std::size_t kTableDirections = 16384;

}  // namespace

const char* transferModeName(TransferMode mode) {
    switch (mode) {
        case TransferMode::Unshadowed: return "unshadowed";
        case TransferMode::Shadowed: return "shadowed";
        case TransferMode::Interreflected: return "interreflected";
        case TransferMode::Auto: return "auto";
    }
    return "?";
}

std::size_t directionSetCount(std::size_t samples) {
    return std::max<std::size_t>(1, std::min(kTransferDirectionSets, samples));
}

std::uint64_t directionSetSeed(std::uint64_t seed, std::size_t set) {
    return hashSeed(hashSeed(seed, ~std::uint64_t(0)), set);
}

RayFrame rayFrame(std::uint64_t seed, std::size_t sampleCount, std::size_t s, const Float3& normal) {
    const std::uint64_t own = hashSeed(seed, s);
    const double tau = 2 * std::numbers::pi * double(hashSeed(own, 0) >> 11) * 0x1p-53;
    return {std::size_t(hashSeed(own, 1) % directionSetCount(sampleCount)),
            normalFrame({normal[0], normal[1], normal[2]}, std::cos(tau), std::sin(tau))};
}

SampleSet vertexSamples(const Scene& scene, const std::vector<char>& withSamples, std::vector<std::int64_t>& offset) {
    const std::size_t P = scene.primitives.size();
    offset.assign(P, -1);
    std::size_t total = 0;
    float maxCoord = 0;
    for (std::size_t p = 0; p < P; ++p) {
        if (withSamples[p]) offset[p] = std::int64_t(total), total += scene.primitives[p].positions.size();
        for (const Float3& v : scene.primitives[p].positions)
            for (float c : v) maxCoord = std::max(maxCoord, std::abs(c));
    }
    // The smallest shift that moves a float at the scene's largest coordinate.
    const double ulpFloor = 4.0 * ulpAt(maxCoord);

    SampleSet s;
    s.positions.reserve(total);
    s.normals.reserve(total);
    s.origins.reserve(total);
    s.excludedStart.assign(total + 1, 0);
    for (std::size_t p = 0; p < P; ++p) {
        if (!withSamples[p]) continue;
        const ScenePrimitive& prim = scene.primitives[p];
        const std::size_t V = prim.positions.size();
        const double sign = determinantSign(prim.world);  // front faces turn clockwise under a mirror
        // Per vertex: the number of its triangles, the sum of the unit
        // directions to their centroids, and the sum of its edge lengths.
        std::vector<std::uint32_t> degree(V, 0);
        std::vector<Vec3> toCentroid(V, Vec3{0, 0, 0});
        std::vector<double> edgeSum(V, 0.0);
        for (std::size_t t = 0; t < prim.triangles.size() / 3; ++t) {
            const std::uint32_t* i = &prim.triangles[3 * t];
            const Vec3 q[3] = {toVec3(prim.positions[i[0]]), toVec3(prim.positions[i[1]]), toVec3(prim.positions[i[2]])};
            const Vec3 centroid{(q[0][0] + q[1][0] + q[2][0]) / 3, (q[0][1] + q[1][1] + q[2][1]) / 3,
                                (q[0][2] + q[1][2] + q[2][2]) / 3};
            for (int k = 0; k < 3; ++k) {
                ++degree[i[k]];
                const Vec3 d = normalized(sub(centroid, q[k]));
                for (int c = 0; c < 3; ++c) toCentroid[i[k]][c] += d[c];
                const Vec3 e1 = sub(q[(k + 1) % 3], q[k]), e2 = sub(q[(k + 2) % 3], q[k]);
                edgeSum[i[k]] += 0.5 * (std::sqrt(dot(e1, e1)) + std::sqrt(dot(e2, e2)));
            }
        }
        // The shift direction m = n + c, c the mean of the tangential parts
        // of the directions to the centroids (|c| ≤ 1, about 0 where the
        // triangles surround the vertex evenly), must put the origin in
        // front of every triangle of the vertex (m · n_F > 0); where it does
        // not (a fold), m = n.
        std::vector<Vec3> shift(V);
        for (std::size_t v = 0; v < V; ++v) {
            const Vec3 n = normalized(toVec3(prim.normals[v]));
            const Vec3& d = toCentroid[v];
            const double along = dot(d, n), k = degree[v] ? 1.0 / degree[v] : 0.0;
            for (int c = 0; c < 3; ++c) shift[v][c] = n[c] + k * (d[c] - along * n[c]);
        }
        for (std::size_t t = 0; t < prim.triangles.size() / 3; ++t) {
            const std::uint32_t* i = &prim.triangles[3 * t];
            const Vec3 a = toVec3(prim.positions[i[0]]);
            const Vec3 nf = cross(sub(toVec3(prim.positions[i[1]]), a), sub(toVec3(prim.positions[i[2]]), a));
            for (int k = 0; k < 3; ++k)
                if (!(dot(shift[i[k]], nf) * sign > 0)) shift[i[k]] = normalized(toVec3(prim.normals[i[k]]));
        }
        for (std::size_t v = 0; v < V; ++v) {
            const Float3& pos = prim.positions[v];
            const Vec3 n = normalized(toVec3(prim.normals[v]));
            const double delta = degree[v] ? std::max(kOriginShift * edgeSum[v] / degree[v], ulpFloor) : ulpFloor;
            Float3 origin;
            for (int k = 0; k < 3; ++k) origin[k] = float(pos[k] + delta * shift[v][k]);
            s.positions.push_back(pos);
            s.normals.push_back({float(n[0]), float(n[1]), float(n[2])});
            s.origins.push_back(origin);
        }
    }
    return s;
}

SceneHitShading::SceneHitShading(const Scene& scene) : scene_(scene) {
    triangles_.resize(scene.primitives.size());
    for (std::size_t p = 0; p < scene.primitives.size(); ++p) {
        const ScenePrimitive& prim = scene.primitives[p];
        maxAlbedo_ = std::max(maxAlbedo_, double(shbake::maxAlbedo(scene, prim)));
        // Per triangle, once: the unit winding normal (turned where the node
        // transform mirrors) and the offset of the rays that leave it.
        const double sign = determinantSign(prim.world);
        std::vector<TriangleShading>& tris = triangles_[p];
        tris.resize(prim.triangles.size() / 3);
        for (std::size_t t = 0; t < tris.size(); ++t) {
            const std::uint32_t* i = &prim.triangles[3 * t];
            const Vec3 a = toVec3(prim.positions[i[0]]), b = toVec3(prim.positions[i[1]]), c = toVec3(prim.positions[i[2]]);
            const Vec3 e1 = sub(b, a), e2 = sub(c, a), e3 = sub(c, b);
            Vec3 n = normalized(cross(e1, e2));
            for (double& x : n) x *= sign;
            double largest = 0;
            for (int k = 0; k < 3; ++k) largest = std::max({largest, std::abs(a[k]), std::abs(b[k]), std::abs(c[k])});
            const double edge = std::sqrt(std::max({dot(e1, e1), dot(e2, e2), dot(e3, e3)}));
            tris[t] = {n, std::max(kHitShift * edge, kHitUlps * ulpAt(largest))};
        }
    }
}

bool SceneHitShading::surface(const RayHit& hit, const float dir[3], HitSurface& out) const {
    if (hit.geometry >= scene_.primitives.size()) return false;
    const ScenePrimitive& prim = scene_.primitives[hit.geometry];
    const TriangleShading& tri = triangles_[hit.geometry][hit.triangle];
    Vec3 n = tri.normal;
    // Front or back: the winding's normal against the ray.
    const double facing = n[0] * dir[0] + n[1] * dir[1] + n[2] * dir[2];
    if (facing > 0 && prim.doubleSided) {
        for (double& x : n) x = -x;
    } else if (!(facing < 0)) {
        return false;
    }
    out.albedo = albedoAt(scene_, prim, hit.triangle, hit.u, hit.v);
    for (float& r : out.albedo) r = std::max(r, 0.0f);
    if (out.albedo[0] <= 0 && out.albedo[1] <= 0 && out.albedo[2] <= 0) return false;
    const std::uint32_t* i = &prim.triangles[3 * std::size_t(hit.triangle)];
    const Vec3 a = toVec3(prim.positions[i[0]]), b = toVec3(prim.positions[i[1]]), c = toVec3(prim.positions[i[2]]);
    const double w0 = 1.0 - double(hit.u) - double(hit.v);
    for (int k = 0; k < 3; ++k) out.position[k] = w0 * a[k] + double(hit.u) * b[k] + double(hit.v) * c[k];
    out.normal = n;
    out.offset = tri.offset;
    return true;
}

void SceneHitShading::prefetch(const RayHit& hit) const {
    if (hit.geometry >= scene_.primitives.size()) return;
    const ScenePrimitive& prim = scene_.primitives[hit.geometry];
    __builtin_prefetch(&triangles_[hit.geometry][hit.triangle]);
    __builtin_prefetch(&prim.triangles[3 * std::size_t(hit.triangle)]);
}

TransferResult unshadowedTransfer(const SampleSet& samples, int lmax) {
    if (lmax < 0 || lmax > kMaxTransferLmax) throw Error("", "lmax " + std::to_string(lmax) + " is outside 0..8");
    const int n = shCount(lmax);
    TransferResult r;
    r.mode = TransferMode::Unshadowed;
    r.lmax = lmax;
    r.channels = 1;
    r.values.resize(samples.size() * n);
    std::vector<double> kernel(n);
    for (int l = 0; l <= lmax; ++l)
        for (int m = -l; m <= l; ++m) kernel[shIndex(l, m)] = cosineLobe(l) / std::numbers::pi;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, samples.size(), 256), [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<double> y(n);
        for (std::size_t s = range.begin(); s < range.end(); ++s) {
            const Float3& nn = samples.normals[s];
            evalSH(lmax, nn[0], nn[1], nn[2], y);
            for (int i = 0; i < n; ++i) r.values[s * n + i] = float(kernel[i] * y[i]);
        }
    });
    return r;
}

namespace {

// What tracing one sample's rays gives.
struct Traced {
    std::vector<double> direct;   // Σ_j Y(s_j) V(s_j)
    std::vector<double> bounced;  // Σ_j β Y(escape direction), per channel (3n), paths of ≥ 1 bounce
    std::vector<double> energy;   // energy[b-1]: Σ_j Σ_c β_c Y_00 of the paths that escape after b bounces
    double diff2 = 0, open2 = 0;  // Σ_i (Σ Y V − Σ Y)², Σ_i (Σ Y)²: visibility's effect
    // Σ_j x_j² of each ray's T_00 contribution x_j: direct only, and per
    // channel with the bounces.
    double direct2 = 0;
    std::array<double, 3> total2{0, 0, 0};
    std::uint32_t hits = 0, reflections = 0;
    std::uint64_t bounceRays = 0;
};

class Progress {
public:
    Progress(const std::function<void(double)>& fn, std::uint64_t total) : fn_(fn), total_(total) {}
    void add(std::uint64_t n) {
        if (!fn_ || total_ == 0) return;
        const std::uint64_t before = done_.fetch_add(n), after = before + n;
        if (after * 100 / total_ != before * 100 / total_ && mutex_.try_lock()) {
            fn_(double(after) / double(total_));
            mutex_.unlock();
        }
    }

private:
    const std::function<void(double)>& fn_;
    std::uint64_t total_;
    std::atomic<std::uint64_t> done_{0};
    std::mutex mutex_;
};

// K of the stop rule: the fewest bounces whose bound ρ^(K+1) / (1 − ρ) on
// the dropped transfer is at most `tolerance`, and at most `most`.
int bounceLimit(int most, double tolerance, double rho) {
    if (rho <= 0) return 0;
    if (rho >= 1) return most;
    int k = 0;
    for (double bound = rho / (1 - rho); k < most && bound > tolerance; bound *= rho) ++k;
    return k;
}

// The standard error of a mean of N values from their sum and sum of squares.
double standardError(double sum, double sum2, int N) {
    if (N < 2) return 0;
    const double var = std::max(0.0, (sum2 - sum * sum / N) / (N - 1));
    return std::sqrt(var / N);
}

void checkSettings(const TransferSettings& settings, const HitShading* shading) {
    const int lmax = settings.lmax;
    if (lmax < 0 || lmax > kMaxTransferLmax) throw Error("", "lmax " + std::to_string(lmax) + " is outside 0..8");
    if (settings.rays < 1) throw Error("", "the number of rays must be at least 1");
    if (settings.bounces < 0) throw Error("", "the number of bounces must not be negative");
    if (!(settings.tolerance >= 0)) throw Error("", "the tolerance must not be negative");
    const bool wantBounces = settings.mode == TransferMode::Interreflected || settings.mode == TransferMode::Auto;
    if (wantBounces && !shading) throw Error("", "interreflection needs a hit shading");
}

// Ray j of sample s takes direction R_s l_j: l_j point j of one of P
// shared direction sets (the cosine-warped sequence seeded by set p's
// own seed), R_s the sample's frame, normalFrame(n_s) turned about n_s by
// its own angle τ_s. Σ_j V_j Y(R_s l_j) = D(R_s) Σ_j V_j Y(l_j): the sums
// run in the local frame over basis values computed once per set, and
// one SH rotation per sample takes them to the world frame. Sets and
// twists decorrelate the samples' errors (one set for all: the mean over
// an open sphere's vertices off by 1.2%, 4 standard errors). Directions
// and basis values are tabulated `chunk` directions of every set at a
// time, one pass over the samples per chunk.
struct DirectionTables {
    DirectionTables(std::size_t sets, int chunk, int n)
        : P(sets), chunk(chunk), n(n), lx(P * chunk), ly(P * chunk), lz(P * chunk), table(P * chunk * n),
          openLocal(P * n, 0.0), openNorm2(P) {}

    // Directions j0 … j0 + count − 1 of every set, their basis values, and
    // the sets' open sums so far.
    void tabulate(const TransferSettings& settings, int j0, int count) {
        const int lmax = settings.lmax;
        tbb::parallel_for(std::size_t(0), P, [&](std::size_t p) {
            const std::size_t at = p * chunk;
            cosineHemisphereSamples(settings.sequence, directionSetSeed(settings.seed, p), std::uint32_t(j0),
                                    std::uint32_t(count), &lx[at], &ly[at], &lz[at]);
            double* y = &table[at * n];
            evalSHUnit(lmax, std::size_t(count), &lx[at], &ly[at], &lz[at], y);
            double* open = &openLocal[p * n];
            for (int k = 0; k < count; ++k)
                for (int i = 0; i < n; ++i) open[i] += y[std::size_t(k) * n + i];
            openNorm2[p] = 0;
            for (int i = 0; i < n; ++i) openNorm2[p] += open[i] * open[i];
        });
    }

    std::size_t P;
    int chunk, n;
    std::vector<double> lx, ly, lz;  // directions, `chunk` per set, in the local frame
    std::vector<double> table;       // their basis values, n per direction
    std::vector<double> openLocal;   // per set: Σ_j Y(l_j) over the directions so far
    std::vector<double> openNorm2;   // per set: |openLocal|²
};

// The random walk of a blocked ray from its first hit (interreflection):
// Russian roulette on the throughput β, cosine-weighted reflections, and at
// the escape β Y(direction) added to the sample's bounced sums.
class PathWalker {
public:
    PathWalker(const RayTracer& tracer, const HitShading& shading, const TransferSettings& settings, int K)
        : tracer_(tracer), shading_(shading), settings_(settings), K_(K), n_(shCount(settings.lmax)),
          y00_(evalSH(0, 0, 0, 1)[0]) {}

    // The sample whose rays walk next, by its seed.
    void startSample(std::uint64_t seed) { seed_ = seed, points_.clear(); }

    // Adds the escapes recorded since the last call to the sample's bounced
    // sums, in the order they escaped: their basis values in one batch
    // (evalSHUnit, vectorised) rather than one evalSH per escape.
    void flush(Traced& out) {
        const std::size_t count = ex_.size();
        if (count == 0) return;
        y_.resize(count * n_);
        evalSHUnit(settings_.lmax, count, ex_.data(), ey_.data(), ez_.data(), y_.data());
        for (std::size_t e = 0; e < count; ++e) {
            const double* y = &y_[e * n_];
            const Escape& x = escapes_[e];
            for (int c = 0; c < 3; ++c)
                for (int i = 0; i < n_; ++i) out.bounced[c * n_ + i] += x.beta[c] * y[i];
            if (out.energy.size() < std::size_t(x.bounce)) out.energy.resize(x.bounce, 0.0);
            out.energy[x.bounce - 1] += (x.beta[0] + x.beta[1] + x.beta[2]) * y00_;
        }
        ex_.clear(), ey_.clear(), ez_.clear(), escapes_.clear();
    }

    // Ray j of the sample; returns the path's T_00 contribution per channel.
    std::array<double, 3> walk(RayHit hit, const float firstDir[3], std::uint32_t j, Traced& out) {
        std::array<double, 3> beta{1, 1, 1};
        float dir[3] = {firstDir[0], firstDir[1], firstDir[2]};
        for (int bounce = 1; bounce <= K_; ++bounce) {
            HitSurface hs;
            if (!shading_.surface(hit, dir, hs)) break;
            ++out.reflections;
            double q = 0;
            for (int c = 0; c < 3; ++c) beta[c] *= hs.albedo[c], q = std::max(q, beta[c]);
            if (q < 1) {
                // Russian roulette: survive with probability q.
                if (points(bounce).roulette(j)[0] >= q) break;
                for (double& x : beta) x /= q;
            }
            const auto u = points(bounce).direction(j);
            const auto l = squareToCosineHemisphere(u[0], u[1]);
            std::array<double, 3> bt, bb;
            orthonormalBasis(hs.normal, bt, bb);
            double d[3], len2 = 0;
            for (int c = 0; c < 3; ++c) d[c] = bt[c] * l[0] + bb[c] * l[1] + hs.normal[c] * l[2], len2 += d[c] * d[c];
            const double inv = 1 / std::sqrt(len2);
            float origin[3];
            for (int c = 0; c < 3; ++c) {
                d[c] *= inv;
                dir[c] = float(d[c]);
                origin[c] = float(hs.position[c] + hs.offset * hs.normal[c]);
            }
            const std::uint32_t leaving = tracer_.triangleOffset(hit.geometry) + hit.triangle;
            ++out.bounceRays;
            hit = tracer_.intersect1(origin, dir, std::span<const std::uint32_t>(&leaving, 1));
            if (hit.hit) continue;
            // Escaped: its basis values wait for flush(); Y_00 is a constant.
            ex_.push_back(d[0]), ey_.push_back(d[1]), ez_.push_back(d[2]);
            escapes_.push_back({beta, bounce});
            return {beta[0] * y00_, beta[1] * y00_, beta[2] * y00_};
        }
        return {0, 0, 0};
    }

private:
    // Bounce b's two sequences of the sample: samplePoint2D's with the seeds
    // hashSeed(seed, 2b + 1) (roulette) and hashSeed(seed, 2b) (direction),
    // seeded once per sample on first use rather than once per ray.
    struct BouncePoints {
        SeededPoints2D roulette, direction;
    };
    const BouncePoints& points(int bounce) {
        while (points_.size() < std::size_t(bounce)) {
            const std::uint64_t b = points_.size() + 1;
            points_.push_back({SeededPoints2D(settings_.sequence, hashSeed(seed_, 2 * b + 1)),
                               SeededPoints2D(settings_.sequence, hashSeed(seed_, 2 * b))});
        }
        return points_[bounce - 1];
    }

    const RayTracer& tracer_;
    const HitShading& shading_;
    const TransferSettings& settings_;
    int K_, n_;
    double y00_;  // Y_00, the same for every direction
    struct Escape {
        std::array<double, 3> beta;
        int bounce;
    };
    std::vector<double> ex_, ey_, ez_;  // the escape directions not yet flushed
    std::vector<Escape> escapes_;       // and their throughputs and bounces
    std::vector<double> y_;             // their basis values
    std::uint64_t seed_ = 0;
    std::vector<BouncePoints> points_;
};

// The trace pass: every sample's rays, chunk after chunk of directions, into
// traced[s] (direct sums in the world frame after the last chunk).
void tracePass(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
               const TransferSettings& settings, bool wantBounces, int K, std::vector<Traced>& traced) {
    const int lmax = settings.lmax, n = shCount(lmax), N = settings.rays;
    const std::size_t S = samples.size();
    Progress progress(settings.progress, std::uint64_t(S) * N);
    const std::size_t P = directionSetCount(S);
    DirectionTables tables(P, int(std::clamp<std::size_t>(kTableDirections / P, 1, std::size_t(N))), n);
    const int chunk = tables.chunk;
    const SHEulerRotation rotation(lmax);

    for (int j0 = 0; j0 < N; j0 += chunk) {
        const int count = std::min(chunk, N - j0);
        const bool lastChunk = j0 + count == N;
        tables.tabulate(settings, j0, count);

        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S, 8), [&](const tbb::blocked_range<std::size_t>& range) {
            std::vector<std::array<float, 3>> dirs(count);
            std::unique_ptr<bool[]> blocked(new bool[count]);
            std::vector<RayHit> hits(wantBounces ? count : 0);
            std::vector<double> world(n);
            std::optional<PathWalker> walker;
            if (wantBounces) walker.emplace(tracer, *shading, settings, K);
            for (std::size_t s = range.begin(); s < range.end(); ++s) {
                Traced& out = traced[s];
                if (j0 == 0) {
                    out.direct.assign(n, 0.0);  // in the local frame until the last chunk
                    if (wantBounces) out.bounced.assign(3 * std::size_t(n), 0.0);
                }
                if (wantBounces) walker->startSample(hashSeed(settings.seed, s));
                const RayFrame rf = rayFrame(settings.seed, S, s, samples.normals[s]);
                const std::size_t set = rf.set, at = set * chunk;
                const EulerZYZ& frame = rf.frame;
                const Mat3 R = frame.matrix();
                for (int k = 0; k < count; ++k)
                    for (int c = 0; c < 3; ++c)
                        dirs[k][c] = float(R[c][0] * tables.lx[at + k] + R[c][1] * tables.ly[at + k] + R[c][2] * tables.lz[at + k]);
                const std::span<const std::uint32_t> excluded = samples.excludedOf(s);

                const float* origin = samples.origins[s].data();
                if (wantBounces) {
                    tracer.intersect(origin, dirs, excluded, hits.data());
                    for (int k = 0; k < count; ++k)
                        if ((blocked[k] = hits[k].hit)) shading->prefetch(hits[k]);
                } else {
                    tracer.occluded(origin, dirs, excluded, blocked.get());
                }
                // The open rays' sums in locals (no aliasing with `out`), in
                // the order j.
                double direct[shCount(kMaxTransferLmax)], direct2 = 0;
                std::copy(out.direct.begin(), out.direct.end(), direct);
                for (int k = 0; k < count; ++k) {
                    const double* yk = &tables.table[(at + k) * n];
                    if (!blocked[k]) {
                        for (int i = 0; i < n; ++i) direct[i] += yk[i];
                        direct2 += yk[0] * yk[0];
                        continue;
                    }
                    ++out.hits;
                    if (!wantBounces) continue;
                    const std::array<double, 3> x = walker->walk(hits[k], dirs[k].data(), std::uint32_t(j0 + k), out);
                    for (int c = 0; c < 3; ++c) out.total2[c] += x[c] * x[c];
                }
                if (wantBounces) walker->flush(out);
                std::copy(direct, direct + n, out.direct.begin());
                // Each open ray's y00² goes to the direct sum of squares and
                // to every channel's.
                out.direct2 += direct2;
                for (double& x : out.total2) x += direct2;
                if (lastChunk) {
                    // Visibility's effect in the local frame (rotations keep
                    // each band's length), then T to the world frame.
                    for (int i = 0; i < n; ++i) {
                        const double d = direct[i] - tables.openLocal[set * n + i];
                        out.diff2 += d * d;
                    }
                    out.open2 = tables.openNorm2[set];
                    rotation.apply(frame, direct, world.data());
                    std::copy(world.begin(), world.end(), out.direct.begin());
                }
                progress.add(std::uint64_t(count));
            }
        });
    }
}

// The shadowed transfer (mono) from the direct sums.
void shadowedValues(const std::vector<Traced>& traced, int N, TransferResult& r) {
    const int n = shCount(r.lmax);
    const std::size_t S = traced.size();
    r.mode = TransferMode::Shadowed;
    r.channels = 1;
    r.values.resize(S * n);
    r.standardError00.resize(S);
    for (std::size_t s = 0; s < S; ++s) {
        for (int i = 0; i < n; ++i) r.values[s * n + i] = float(traced[s].direct[i] / N);
        r.standardError00[s] = float(standardError(traced[s].direct[0], traced[s].direct2, N));
    }
    r.bounceEnergy.clear();
    r.bounceLimit = 0;
    r.bounceBound = 0;
}

// The interreflected transfer (RGB): direct plus bounced sums.
void interreflectedValues(const std::vector<Traced>& traced, int N, TransferResult& r) {
    const int n = shCount(r.lmax);
    const std::size_t S = traced.size();
    r.mode = TransferMode::Interreflected;
    r.channels = 3;
    r.values.resize(S * 3 * n);
    r.standardError00.resize(S * 3);
    for (std::size_t s = 0; s < S; ++s)
        for (int c = 0; c < 3; ++c) {
            const Traced& t = traced[s];
            for (int i = 0; i < n; ++i) r.values[(s * 3 + c) * n + i] = float((t.direct[i] + t.bounced[c * n + i]) / N);
            r.standardError00[s * 3 + c] = float(standardError(t.direct[0] + t.bounced[c * n], t.total2[c], N));
        }
}

// Energies per bounce relative to the direct light's, summed over samples in
// their order, and the stop rule's bound.
void bounceEnergies(const std::vector<Traced>& traced, int N, int K, double rhoMax, TransferResult& r) {
    double directEnergy = 0;
    r.bounceEnergy.assign(K, 0.0);
    for (const Traced& t : traced) {
        directEnergy += 3 * t.direct[0] / N;
        for (std::size_t b = 0; b < t.energy.size(); ++b) r.bounceEnergy[b] += t.energy[b] / N;
    }
    for (double& e : r.bounceEnergy) e = directEnergy > 0 ? e / directEnergy : 0.0;
    r.bounceLimit = K;
    r.bounceBound = rhoMax <= 0 ? 0.0 : rhoMax >= 1 ? INFINITY : std::pow(rhoMax, K + 1) / (1 - rhoMax);
}

// --transfer auto: the cheapest mode whose result differs by more than the
// tolerance from the next cheaper one, with the reason in r.reason.
enum class AutoChoice { Unshadowed, Shadowed, Interreflected };
AutoChoice autoChoice(TransferResult& r, std::uint64_t reflections, double tolerance) {
    char buf[200];
    if (r.visibilityChange <= tolerance) {
        std::snprintf(buf, sizeof buf, "unshadowed: visibility changes the transfer by %.3g <= tolerance %.3g",
                      r.visibilityChange, tolerance);
        r.reason = buf;
        return AutoChoice::Unshadowed;
    }
    const double first = r.bounceEnergy.empty() ? 0.0 : r.bounceEnergy[0];
    if (reflections == 0) {
        std::snprintf(buf, sizeof buf,
                      "shadowed: visibility changes the transfer by %.3g, and no ray hits a surface that reflects light",
                      r.visibilityChange);
    } else if (first <= tolerance) {
        std::snprintf(buf, sizeof buf, "shadowed: the first bounce adds %.3g <= tolerance %.3g of the direct light", first,
                      tolerance);
    } else {
        std::snprintf(buf, sizeof buf, "interreflected: the first bounce adds %.3g > tolerance %.3g of the direct light",
                      first, tolerance);
    }
    r.reason = buf;
    return reflections == 0 || first <= tolerance ? AutoChoice::Shadowed : AutoChoice::Interreflected;
}

}  // namespace

TransferResult computeTransfer(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
                               const TransferSettings& settings) {
    checkSettings(settings, shading);
    const int lmax = settings.lmax;
    if (settings.mode == TransferMode::Unshadowed) return unshadowedTransfer(samples, lmax);
    const bool wantBounces = settings.mode == TransferMode::Interreflected || settings.mode == TransferMode::Auto;
    const std::size_t S = samples.size();
    const int N = settings.rays;
    const double rhoMax = wantBounces ? shading->maxAlbedo() : 0.0;
    const int K = wantBounces ? bounceLimit(settings.bounces, settings.tolerance, rhoMax) : 0;

    std::vector<Traced> traced(S);
    const auto traceStart = std::chrono::steady_clock::now();
    tracePass(tracer, samples, shading, settings, wantBounces, K, traced);

    TransferResult r;
    r.traceSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - traceStart).count();
    r.lmax = lmax;
    r.rays = std::uint64_t(S) * N;
    r.maxAlbedo = rhoMax;
    double diff2 = 0, open2 = 0;
    std::uint64_t reflections = 0;
    for (const Traced& t : traced)
        r.hits += t.hits, r.bounceRays += t.bounceRays, reflections += t.reflections, diff2 += t.diff2, open2 += t.open2;
    r.visibilityChange = open2 > 0 ? std::sqrt(diff2 / open2) : 0.0;
    if (!wantBounces) {
        shadowedValues(traced, N, r);
        return r;
    }
    bounceEnergies(traced, N, K, rhoMax, r);
    if (settings.mode == TransferMode::Auto) {
        switch (autoChoice(r, reflections, settings.tolerance)) {
            case AutoChoice::Unshadowed: {
                TransferResult u = unshadowedTransfer(samples, lmax);
                u.rays = r.rays, u.hits = r.hits, u.bounceRays = r.bounceRays, u.visibilityChange = r.visibilityChange;
                u.reason = r.reason;
                return u;
            }
            case AutoChoice::Shadowed: shadowedValues(traced, N, r); return r;
            case AutoChoice::Interreflected: break;
        }
    }
    interreflectedValues(traced, N, r);
    return r;
}

int interreflectionBounceLimit(const TransferSettings& settings, double maxAlbedo) {
    return bounceLimit(settings.bounces, settings.tolerance, maxAlbedo);
}

struct BounceWalker::Impl {
    Impl(const RayTracer& tracer, const HitShading& shading, const TransferSettings& settings, int K)
        : walker(tracer, shading, settings, K), n(shCount(settings.lmax)) {}
    PathWalker walker;
    Traced traced;  // its bounced sums are one path's, reset per walk
    int n;
    std::optional<std::uint64_t> sample;  // the seed the walker's sequences are for
};

BounceWalker::BounceWalker(const RayTracer& tracer, const HitShading& shading, const TransferSettings& settings, int K)
    : impl_(std::make_unique<Impl>(tracer, shading, settings, K)) {}
BounceWalker::~BounceWalker() = default;

void BounceWalker::walk(const RayHit& hit, const float dir[3], std::uint32_t j, std::uint64_t seed, std::span<double> out) {
    impl_->traced.bounced.assign(3 * std::size_t(impl_->n), 0.0);
    if (impl_->sample != seed) impl_->walker.startSample(seed), impl_->sample = seed;
    impl_->walker.walk(hit, dir, j, impl_->traced);
    impl_->walker.flush(impl_->traced);  // this ray's escape into its bounced sums
    std::copy(impl_->traced.bounced.begin(), impl_->traced.bounced.end(), out.begin());
}

std::uint64_t BounceWalker::bounceRays() const { return impl_->traced.bounceRays; }
std::uint64_t BounceWalker::reflections() const { return impl_->traced.reflections; }

std::vector<AddedAttribute> transferAttributes(const TransferResult& t, std::size_t first, std::size_t count) {
    return encodeTransferAttributes({t.lmax, t.channels}, t.values, first, count);
}

nlohmann::json transferConventions(const TransferResult& t, const TransferSettings& settings) {
    nlohmann::json j = transferFormatMetadata({t.lmax, t.channels});
    j["generator"] = std::string("shbake ") + version();
    j["shbakeVersion"] = version();
    j["mode"] = transferModeName(t.mode);
    j["requestedMode"] = transferModeName(settings.mode);
    if (!t.reason.empty()) j["autoReason"] = t.reason;
    const bool rays = t.mode != TransferMode::Unshadowed || settings.mode == TransferMode::Auto;
    j["rays"] = rays ? settings.rays : 0;
    j["sequence"] = settings.sequence == Sequence::Sobol ? "sobol" : "random";
    j["sampling"] = "cosine-weighted hemisphere, concentric map; one of min(64, samples) direction sets shared by the "
                    "samples, in the sample's normal frame turned about the normal by its own random angle";
    j["seed"] = settings.seed;
    j["bounces"] = t.bounceEnergy.size();
    j["maxBounces"] = settings.bounces;
    j["tolerance"] = settings.tolerance;
    if (!t.bounceEnergy.empty()) j["bounceEnergy"] = t.bounceEnergy;
    j["rayOrigins"] = "vertex moved by 1e-3 of its mean edge length toward its triangles and along its normal; no triangle "
                      "ignored";
    if (t.mode == TransferMode::Interreflected) {
        j["interreflection"] = "random walk from each hit: cosine-weighted directions about the hit triangle's geometric "
                               "normal, throughput times the hit's diffuse albedo, Russian roulette with survival "
                               "max(throughput), escaping directions projected on the basis; at most bounceLimit bounces";
        j["bounceLimit"] = t.bounceLimit;
        j["maxAlbedo"] = t.maxAlbedo;
        // The most the bounce limit drops, as a fraction of an unoccluded sample's T_00 (null when unbounded).
        j["bounceBound"] = std::isfinite(t.bounceBound) ? nlohmann::json(t.bounceBound) : nlohmann::json(nullptr);
        j["hitFacing"] = "front face by the triangle's winding (counter-clockwise in the node frame, reversed under a "
                         "negative-determinant transform); back faces of doubleSided materials reflect with the flipped "
                         "normal, other back faces block and reflect nothing";
        j["albedo"] = "diffuse: baseColorFactor x baseColorTexture (sRGB decoded, bilinear) x (1 - metallicFactor); "
                      "metallicRoughnessTexture, the specular lobe and alpha are ignored";
        j["defaultMaterial"] = "glTF's default material (baseColor 1, metallic 1): diffuse albedo 0, blocks light, reflects "
                               "none";
    }
    return j;
}

}  // namespace shbake
