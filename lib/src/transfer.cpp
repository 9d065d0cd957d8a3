#include "shbake/transfer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <numbers>
#include <unordered_map>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "shbake/error.h"
#include "shbake/sh.h"
#include "shbake/transfer_format.h"

namespace shbake {

namespace {

using Vec3 = std::array<double, 3>;
Vec3 toVec3(const Float3& f) { return {f[0], f[1], f[2]}; }
Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 normalized(const Vec3& v) {
    const double l = std::sqrt(dot(v, v));
    return l > 0 ? Vec3{v[0] / l, v[1] / l, v[2] / l} : Vec3{0, 0, 0};
}

// Exact positions as hash keys (bit patterns; -0 and +0 differ, which only
// makes a few exclusions fall back on the origin offset).
struct PositionKey {
    std::uint32_t x, y, z;
    bool operator==(const PositionKey&) const = default;
};
struct PositionHash {
    std::size_t operator()(const PositionKey& k) const {
        std::uint64_t h = k.x * 0x9E3779B97F4A7C15ull;
        h ^= (h >> 29) + k.y * 0xBF58476D1CE4E5B9ull;
        h ^= (h >> 31) + k.z * 0x94D049BB133111EBull;
        return std::size_t(h ^ (h >> 32));
    }
};
PositionKey keyOf(const Float3& p) {
    PositionKey k;
    std::memcpy(&k.x, &p[0], 4);
    std::memcpy(&k.y, &p[1], 4);
    std::memcpy(&k.z, &p[2], 4);
    return k;
}

double determinantSign(const std::array<double, 16>& m) {
    const double det = m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) +
                       m[8] * (m[1] * m[6] - m[5] * m[2]);
    return det < 0 ? -1.0 : 1.0;
}

constexpr double kSameSurfaceCos = 0.70710678118654752;  // 45°
constexpr double kOriginShift = 1e-3;                    // δ relative to the mean edge length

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

SampleSet vertexSamples(const Scene& scene, const std::vector<char>& withSamples, const std::vector<char>& blockers,
                        const RayTracer& tracer, std::vector<std::int64_t>& offset) {
    const std::size_t P = scene.primitives.size();
    offset.assign(P, -1);
    std::size_t total = 0;
    for (std::size_t p = 0; p < P; ++p)
        if (withSamples[p]) offset[p] = std::int64_t(total), total += scene.primitives[p].positions.size();

    // Blocker triangles by corner position, with their front-face normals.
    struct Corner {
        std::uint32_t id;
        Float3 normal;
    };
    std::unordered_map<PositionKey, std::vector<Corner>, PositionHash> corners;
    float maxCoord = 0;
    for (std::size_t p = 0; p < P; ++p) {
        const ScenePrimitive& prim = scene.primitives[p];
        for (const Float3& v : prim.positions)
            for (float c : v) maxCoord = std::max(maxCoord, std::abs(c));
        if (!blockers[p]) continue;
        const double sign = determinantSign(prim.world);
        for (std::size_t t = 0; t < prim.triangles.size() / 3; ++t) {
            const std::uint32_t* i = &prim.triangles[3 * t];
            const Vec3 a = toVec3(prim.positions[i[0]]), b = toVec3(prim.positions[i[1]]), c = toVec3(prim.positions[i[2]]);
            Vec3 n = normalized(cross(sub(b, a), sub(c, a)));
            const Float3 nf{float(sign * n[0]), float(sign * n[1]), float(sign * n[2])};
            const std::uint32_t id = tracer.triangleOffset(std::uint32_t(p)) + std::uint32_t(t);
            for (int k = 0; k < 3; ++k) corners[keyOf(prim.positions[i[k]])].push_back({id, nf});
        }
    }
    // The smallest shift that moves a float at the scene's largest coordinate.
    const double ulpFloor = 4.0 * (double(std::nextafter(maxCoord, INFINITY)) - double(maxCoord));

    SampleSet s;
    s.positions.reserve(total);
    s.normals.reserve(total);
    s.origins.reserve(total);
    s.excludedStart.reserve(total + 1);
    for (std::size_t p = 0; p < P; ++p) {
        if (!withSamples[p]) continue;
        const ScenePrimitive& prim = scene.primitives[p];
        const std::size_t V = prim.positions.size();
        // Per vertex: the triangles using it, the sum of (centroid - vertex),
        // and the sum and number of its edge lengths.
        std::vector<std::uint32_t> start(V + 1, 0);
        for (std::uint32_t i : prim.triangles) ++start[i + 1];
        for (std::size_t v = 0; v < V; ++v) start[v + 1] += start[v];
        std::vector<std::uint32_t> fill(start.begin(), start.end() - 1), incident(prim.triangles.size());
        std::vector<Vec3> toCentroid(V, Vec3{0, 0, 0});
        std::vector<double> edgeSum(V, 0.0);
        for (std::size_t t = 0; t < prim.triangles.size() / 3; ++t) {
            const std::uint32_t* i = &prim.triangles[3 * t];
            const Vec3 q[3] = {toVec3(prim.positions[i[0]]), toVec3(prim.positions[i[1]]), toVec3(prim.positions[i[2]])};
            const Vec3 centroid{(q[0][0] + q[1][0] + q[2][0]) / 3, (q[0][1] + q[1][1] + q[2][1]) / 3,
                                (q[0][2] + q[1][2] + q[2][2]) / 3};
            for (int k = 0; k < 3; ++k) {
                incident[fill[i[k]]++] = std::uint32_t(t);
                const Vec3 d = normalized(sub(centroid, q[k]));
                for (int c = 0; c < 3; ++c) toCentroid[i[k]][c] += d[c];
                const Vec3 e1 = sub(q[(k + 1) % 3], q[k]), e2 = sub(q[(k + 2) % 3], q[k]);
                edgeSum[i[k]] += 0.5 * (std::sqrt(dot(e1, e1)) + std::sqrt(dot(e2, e2)));
            }
        }
        std::vector<std::uint32_t> ex;
        for (std::size_t v = 0; v < V; ++v) {
            const Float3& pos = prim.positions[v];
            const Vec3 n = normalized(toVec3(prim.normals[v]));
            ex.clear();
            if (blockers[p])
                for (std::uint32_t k = start[v]; k < start[v + 1]; ++k)
                    ex.push_back(tracer.triangleOffset(std::uint32_t(p)) + incident[k]);
            if (auto it = corners.find(keyOf(pos)); it != corners.end())
                for (const Corner& c : it->second)
                    if (dot(toVec3(c.normal), n) > kSameSurfaceCos) ex.push_back(c.id);
            std::sort(ex.begin(), ex.end());
            ex.erase(std::unique(ex.begin(), ex.end()), ex.end());
            s.excluded.insert(s.excluded.end(), ex.begin(), ex.end());
            s.excludedStart.push_back(s.excluded.size());

            const std::uint32_t degree = start[v + 1] - start[v];
            const double delta = degree ? std::max(kOriginShift * edgeSum[v] / degree, ulpFloor) : ulpFloor;
            const Vec3 c = normalized(toCentroid[v]);
            Float3 origin;
            for (int k = 0; k < 3; ++k) origin[k] = float(pos[k] + delta * (c[k] + n[k]));
            s.positions.push_back(pos);
            s.normals.push_back({float(n[0]), float(n[1]), float(n[2])});
            s.origins.push_back(origin);
        }
    }
    return s;
}

bool VertexHitShading::shade(const RayHit& hit, const float dir[3], HitTerm terms[4], int& count) const {
    count = 0;
    if (hit.geometry >= scene_.primitives.size() || offset_[hit.geometry] < 0) return false;
    const ScenePrimitive& prim = scene_.primitives[hit.geometry];
    const std::uint32_t* i = &prim.triangles[3 * std::size_t(hit.triangle)];
    const float w[3] = {1 - hit.u - hit.v, hit.u, hit.v};
    // Front or back: the interpolated vertex normal against the ray.
    double facing = 0;
    for (int k = 0; k < 3; ++k)
        for (int c = 0; c < 3; ++c) facing += w[k] * prim.normals[i[k]][c] * dir[c];
    if (!(facing < 0)) return false;
    const std::array<float, 3> rho = albedoAt(scene_, prim, hit.triangle, hit.u, hit.v);
    if (rho[0] <= 0 && rho[1] <= 0 && rho[2] <= 0) return false;
    for (int k = 0; k < 3; ++k)
        terms[count++] = {std::uint32_t(offset_[hit.geometry] + i[k]),
                          {std::max(rho[0], 0.0f) * w[k], std::max(rho[1], 0.0f) * w[k], std::max(rho[2], 0.0f) * w[k]}};
    return true;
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
    std::vector<double> direct;  // Σ_j Y(s_j) V(s_j)
    double diff2 = 0, open2 = 0; // Σ_i (Σ Y V − Σ Y)², Σ_i (Σ Y)²: visibility's effect
    std::uint32_t hits = 0;
};

// One row of the transport operator: (sample, RGB weight) pairs sorted by
// sample. Light bounced into this sample = Σ weight ⊙ T(sample).
struct Row {
    std::vector<std::uint32_t> col;
    std::vector<std::array<float, 3>> w;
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

}  // namespace

TransferResult computeTransfer(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
                               const TransferSettings& settings) {
    const int lmax = settings.lmax;
    if (lmax < 0 || lmax > kMaxTransferLmax) throw Error("", "lmax " + std::to_string(lmax) + " is outside 0..8");
    if (settings.rays < 1) throw Error("", "the number of rays must be at least 1");
    if (settings.bounces < 0) throw Error("", "the number of bounces must not be negative");
    if (!(settings.tolerance >= 0)) throw Error("", "the tolerance must not be negative");
    if (settings.mode == TransferMode::Unshadowed) return unshadowedTransfer(samples, lmax);
    const bool wantBounces = settings.mode == TransferMode::Interreflected || settings.mode == TransferMode::Auto;
    if (wantBounces && !shading) throw Error("", "interreflection needs a hit shading");

    const int n = shCount(lmax);
    const std::size_t S = samples.size();
    const int N = settings.rays;
    std::vector<Traced> traced(S);
    std::vector<Row> rows(wantBounces ? S : 0);
    Progress progress(settings.progress, std::uint64_t(S) * N);
    const auto traceStart = std::chrono::steady_clock::now();

    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S, 8), [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<double> y(n), open(n);
        std::vector<HitTerm> terms;
        double dirs[RayPacket::kSize][3];
        for (std::size_t s = range.begin(); s < range.end(); ++s) {
            Traced& out = traced[s];
            out.direct.assign(n, 0.0);
            std::fill(open.begin(), open.end(), 0.0);
            terms.clear();
            const std::uint64_t seed = hashSeed(settings.seed, s);
            const std::array<double, 3> nrm{samples.normals[s][0], samples.normals[s][1], samples.normals[s][2]};
            std::array<double, 3> t, b;
            orthonormalBasis(nrm, t, b);
            const std::span<const std::uint32_t> excluded = samples.excludedOf(s);
            RayPacket packet;
            for (int c = 0; c < 3; ++c) packet.origin[c] = samples.origins[s][c];
            for (int j0 = 0; j0 < N; j0 += RayPacket::kSize) {
                packet.count = std::min(RayPacket::kSize, N - j0);
                for (int k = 0; k < packet.count; ++k) {
                    const auto u = samplePoint2D(settings.sequence, seed, std::uint32_t(j0 + k));
                    const auto l = squareToCosineHemisphere(u[0], u[1]);
                    double d[3], len2 = 0;
                    for (int c = 0; c < 3; ++c) d[c] = t[c] * l[0] + b[c] * l[1] + nrm[c] * l[2], len2 += d[c] * d[c];
                    const double inv = 1 / std::sqrt(len2);
                    for (int c = 0; c < 3; ++c) dirs[k][c] = d[c] * inv, packet.dir[k][c] = float(dirs[k][c]);
                }
                bool blocked[RayPacket::kSize];
                RayHit hits[RayPacket::kSize];
                if (wantBounces) {
                    tracer.intersect(packet, excluded, hits);
                    for (int k = 0; k < packet.count; ++k) blocked[k] = hits[k].hit;
                } else {
                    tracer.occluded(packet, excluded, blocked);
                }
                for (int k = 0; k < packet.count; ++k) {
                    evalSH(lmax, dirs[k][0], dirs[k][1], dirs[k][2], y);
                    for (int i = 0; i < n; ++i) open[i] += y[i];
                    if (!blocked[k]) {
                        for (int i = 0; i < n; ++i) out.direct[i] += y[i];
                        continue;
                    }
                    ++out.hits;
                    if (!wantBounces) continue;
                    HitTerm h[4];
                    int count = 0;
                    if (shading->shade(hits[k], packet.dir[k], h, count)) terms.insert(terms.end(), h, h + count);
                }
            }
            for (int i = 0; i < n; ++i) {
                const double d = out.direct[i] - open[i];
                out.diff2 += d * d;
                out.open2 += open[i] * open[i];
            }
            if (wantBounces) {
                // Merge terms per sample in a fixed order: the row is the same
                // for any thread count.
                std::stable_sort(terms.begin(), terms.end(),
                                 [](const HitTerm& a, const HitTerm& b) { return a.sample < b.sample; });
                Row& row = rows[s];
                for (std::size_t a = 0; a < terms.size();) {
                    std::array<double, 3> w{0, 0, 0};
                    std::size_t e = a;
                    for (; e < terms.size() && terms[e].sample == terms[a].sample; ++e)
                        for (int c = 0; c < 3; ++c) w[c] += terms[e].weight[c];
                    row.col.push_back(terms[a].sample);
                    row.w.push_back({float(w[0] / N), float(w[1] / N), float(w[2] / N)});
                    a = e;
                }
            }
            progress.add(std::uint64_t(N));
        }
    });

    TransferResult r;
    r.traceSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - traceStart).count();
    r.lmax = lmax;
    r.rays = std::uint64_t(S) * N;
    double diff2 = 0, open2 = 0;
    for (const Traced& t : traced) r.hits += t.hits, diff2 += t.diff2, open2 += t.open2;
    r.visibilityChange = open2 > 0 ? std::sqrt(diff2 / open2) : 0.0;

    auto shadowedValues = [&] {
        r.channels = 1;
        r.values.resize(S * n);
        for (std::size_t s = 0; s < S; ++s)
            for (int i = 0; i < n; ++i) r.values[s * n + i] = float(traced[s].direct[i] / N);
    };

    if (settings.mode == TransferMode::Auto) {
        char buf[200];
        if (r.visibilityChange <= settings.tolerance) {
            std::snprintf(buf, sizeof buf, "unshadowed: visibility changes the transfer by %.3g <= tolerance %.3g",
                          r.visibilityChange, settings.tolerance);
            TransferResult u = unshadowedTransfer(samples, lmax);
            u.rays = r.rays, u.hits = r.hits, u.visibilityChange = r.visibilityChange, u.reason = buf;
            return u;
        }
        bool anyLight = false;
        for (const Row& row : rows) anyLight = anyLight || !row.col.empty();
        if (!anyLight) {
            std::snprintf(buf, sizeof buf,
                          "shadowed: visibility changes the transfer by %.3g, and no ray hits a surface that reflects light",
                          r.visibilityChange);
            r.reason = buf;
            r.mode = TransferMode::Shadowed;
            shadowedValues();
            return r;
        }
    }
    if (!wantBounces) {
        r.mode = TransferMode::Shadowed;
        shadowedValues();
        return r;
    }

    // Interreflection: T^b = W T^(b-1), T = Σ_b T^b, in double.
    const std::size_t stride = 3 * std::size_t(n);
    std::vector<double> prev(S * stride), next(S * stride), total(S * stride);
    double directEnergy = 0;
    for (std::size_t s = 0; s < S; ++s) {
        for (int c = 0; c < 3; ++c)
            for (int i = 0; i < n; ++i) prev[s * stride + c * n + i] = traced[s].direct[i] / N;
        directEnergy += 3 * traced[s].direct[0] / N;
    }
    total = prev;
    std::vector<double> energy(S);
    const auto bounceStart = std::chrono::steady_clock::now();
    for (int bounce = 1; bounce <= settings.bounces; ++bounce) {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, S, 64), [&](const tbb::blocked_range<std::size_t>& range) {
            for (std::size_t s = range.begin(); s < range.end(); ++s) {
                double* out = &next[s * stride];
                std::fill(out, out + stride, 0.0);
                const Row& row = rows[s];
                for (std::size_t k = 0; k < row.col.size(); ++k) {
                    const double* in = &prev[row.col[k] * stride];
                    for (int c = 0; c < 3; ++c) {
                        const double w = row.w[k][c];
                        for (int i = 0; i < n; ++i) out[c * n + i] += w * in[c * n + i];
                    }
                }
                energy[s] = out[0] + out[n] + out[2 * n];
            }
        });
        double added = 0;
        for (double e : energy) added += e;
        const double fraction = directEnergy > 0 ? added / directEnergy : 0.0;
        r.bounceEnergy.push_back(fraction);
        for (std::size_t k = 0; k < total.size(); ++k) total[k] += next[k];
        std::swap(prev, next);
        if (fraction < settings.tolerance) break;
    }
    r.bounceSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - bounceStart).count();
    if (settings.mode == TransferMode::Auto && !r.bounceEnergy.empty() && r.bounceEnergy[0] <= settings.tolerance) {
        char buf[200];
        std::snprintf(buf, sizeof buf, "shadowed: the first bounce adds %.3g <= tolerance %.3g of the direct light",
                      r.bounceEnergy[0], settings.tolerance);
        r.reason = buf;
        r.mode = TransferMode::Shadowed;
        r.bounceEnergy.clear();
        shadowedValues();
        return r;
    }
    if (settings.mode == TransferMode::Auto) {
        char buf[200];
        std::snprintf(buf, sizeof buf, "interreflected: the first bounce adds %.3g > tolerance %.3g of the direct light",
                      r.bounceEnergy.empty() ? 0.0 : r.bounceEnergy[0], settings.tolerance);
        r.reason = buf;
    }
    r.mode = TransferMode::Interreflected;
    r.channels = 3;
    r.values.resize(total.size());
    for (std::size_t k = 0; k < total.size(); ++k) r.values[k] = float(total[k]);
    return r;
}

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
    j["sampling"] = "cosine-weighted hemisphere, concentric map";
    j["seed"] = settings.seed;
    j["bounces"] = t.bounceEnergy.size();
    j["maxBounces"] = settings.bounces;
    j["tolerance"] = settings.tolerance;
    if (!t.bounceEnergy.empty()) j["bounceEnergy"] = t.bounceEnergy;
    return j;
}

}  // namespace shbake
