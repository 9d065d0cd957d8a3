#include "shbake/report.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "shbake/error.h"
#include "shbake/projection.h"
#include "shbake/raytrace.h"
#include "shbake/sampling.h"
#include "shbake/sh.h"

namespace shbake {

namespace {

double secondsSince(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string format(const char* f, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
}

// 0.01234 -> "1.234%" (fixed, for the aligned table).
std::string percent(double fraction, int width = 7) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%*.3f%%", width, 100 * fraction);
    return buf;
}

// 0.01 -> "1%", 0.00125 -> "0.125%" (short, for prose).
std::string shortPercent(double fraction) { return format("%.4g%%", 100 * fraction); }

std::string milliseconds(double s) { return format("%9.2f ms", 1e3 * s); }

const char* channelLetter(int c) { return c == 0 ? "R" : c == 1 ? "G" : "B"; }

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

// ---------------------------------------------------------------------------
// The reference

std::vector<Vec3> fibonacciSphere(int count) {
    std::vector<Vec3> n(std::max(0, count));
    const double golden = std::numbers::pi * (3 - std::sqrt(5.0));
    for (int i = 0; i < count; ++i) {
        const double z = 1 - (2.0 * i + 1) / count, r = std::sqrt(std::max(0.0, 1 - z * z)), phi = golden * i;
        n[i] = {r * std::cos(phi), r * std::sin(phi), z};
    }
    return n;
}

int referenceDownsample(int width, int height, std::size_t maxTexels) {
    maxTexels = std::max<std::size_t>(1, maxTexels);
    auto texels = [&](int n) { return std::size_t((width + n - 1) / n) * std::size_t((height + n - 1) / n); };
    // Start from the square-root estimate and step up: ⌈·⌉ makes it a floor.
    int n = std::max(1, int(std::sqrt(double(width) * height / double(maxTexels))));
    while (n > 1 && texels(n - 1) <= maxTexels) --n;
    while (texels(n) > maxTexels) ++n;
    return n;
}

ProbeOpener probeOpener(const std::string& path, const ProbeOptions& options) {
    return [path, options] { return std::make_unique<ProbeReader>(path, options); };
}

IrradianceReference exactReference(const ProbeOpener& open, const ReferenceOptions& o) {
    if (o.normals < 1) throw Error("", "the irradiance reference needs at least one normal");
    if (o.downsample < 0) throw Error("", "the reference's downsample must be ≥ 1 (or 0 for automatic)");
    const auto t0 = std::chrono::steady_clock::now();
    IrradianceReference ref;
    ref.normals = fibonacciSphere(o.normals);
    ref.rotation = o.rotation;
    // The lighting turned by R has E'(n) = E(R⁻¹ n) = E(Rᵀ n).
    std::vector<Vec3> turned(ref.normals.size());
    const Mat3& r = o.rotation;
    for (std::size_t i = 0; i < turned.size(); ++i)
        for (int k = 0; k < 3; ++k)
            turned[i][k] = r[0][k] * ref.normals[i][0] + r[1][k] * ref.normals[i][1] + r[2][k] * ref.normals[i][2];
    {
        std::unique_ptr<ProbeReader> probe = open();
        ref.header = probe->header();
        ref.downsample = o.downsample > 0 ? o.downsample : referenceDownsample(ref.header.width, ref.header.height, o.maxTexels);
        const ProbeTexels texels = gatherTexels(*probe, ref.downsample);
        ref.stats = probe->stats();
        ref.texels = texels.size();
        ref.exact = exactIrradiance(texels, turned);
    }
    if (o.estimateError) {
        std::unique_ptr<ProbeReader> probe = open();
        const std::vector<RGB> coarse = exactIrradiance(gatherTexels(*probe, 2 * ref.downsample), turned);
        ref.selfError = relativeError(coarse, ref.exact);
        ref.errorEstimated = true;
    }
    ref.seconds = secondsSince(t0);
    return ref;
}

// ---------------------------------------------------------------------------
// Errors

namespace {

double luminance(const RGB& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

// relativeError(), except that an approximation of a reference that is zero
// everywhere is infinitely wrong unless it is zero too (relativeError says 0:
// light in a closed room must not look exact).
IrradianceError relativeErrorOf(const std::vector<RGB>& approx, const std::vector<RGB>& exact) {
    double ref = 0, diff = 0;
    for (std::size_t i = 0; i < exact.size(); ++i) ref += std::abs(luminance(exact[i])), diff += std::abs(luminance(approx[i]) - luminance(exact[i]));
    if (ref == 0 && diff > 0) return {INFINITY, INFINITY, INFINITY};
    return relativeError(approx, exact);
}

}  // namespace

IrradianceError channelError(const std::vector<RGB>& approx, const std::vector<RGB>& exact, int c) {
    IrradianceError e;
    double sum = 0, sumSq = 0, diff = 0, diffSq = 0;
    for (std::size_t i = 0; i < exact.size(); ++i) {
        const double ref = exact[i][c], d = std::abs(approx[i][c] - ref);
        sum += std::abs(ref), sumSq += ref * ref, diff += d, diffSq += d * d;
        if (ref > 0) e.max = std::max(e.max, d / ref);
    }
    if (sum > 0) e.mean = diff / sum, e.rms = std::sqrt(diffSq / sumSq);
    else if (diff > 0) e.mean = e.rms = e.max = INFINITY;  // as relativeErrorOf()
    return e;
}

ShError shError(const SHCoefficients& sh, const IrradianceReference& reference) {
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            if (std::abs(sh.rotation[i][j] - reference.rotation[i][j]) > 1e-9)
                throw Error("", "the coefficients and the irradiance reference are turned by different rotations");
    const std::vector<RGB> approx = shIrradiance(sh, reference.normals);
    ShError e;
    e.luminance = relativeErrorOf(approx, reference.exact);
    for (int c = 0; c < 3; ++c) e.channel[c] = channelError(approx, reference.exact, c);
    return e;
}

const char* errorMetricName(ErrorMetric m) {
    switch (m) {
    case ErrorMetric::Mean: return "mean";
    case ErrorMetric::Rms: return "rms";
    case ErrorMetric::Max: return "max";
    }
    return "mean";
}

ErrorMetric errorMetricFromName(const std::string& name) {
    if (name == "mean") return ErrorMetric::Mean;
    if (name == "rms") return ErrorMetric::Rms;
    if (name == "max") return ErrorMetric::Max;
    throw Error("", "unknown error metric '" + name + "' (" + kErrorMetricList + ")");
}

double metricValue(const IrradianceError& e, ErrorMetric m) {
    return m == ErrorMetric::Mean ? e.mean : m == ErrorMetric::Rms ? e.rms : e.max;
}

double parseFraction(const std::string& text) {
    std::string s = text;
    const bool pct = !s.empty() && s.back() == '%';
    if (pct) s.pop_back();
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0' || !std::isfinite(v) || v < 0)
        throw Error("", "a relative error is a number ≥ 0 such as 0.01 or 1%, not '" + text + "'");
    return pct ? v / 100 : v;
}

// ---------------------------------------------------------------------------
// The probe table

const ProbeErrorRow* ProbeErrorTable::find(int lmax, const std::string& window) const {
    for (const ProbeErrorRow& r : rows)
        if (r.lmax == lmax && r.window == window) return &r;
    return nullptr;
}

ProbeErrorTable measureProbe(const ProbeOpener& open, const ProbeReportOptions& o) {
    if (o.lmaxMax < 0 || o.lmaxMax > kMaxLmax)
        throw Error("", "lmax must be from 0 to " + std::to_string(kMaxLmax) + ", not " + std::to_string(o.lmaxMax));
    if (o.windows.empty()) throw Error("", "no window to measure");
    std::vector<WindowSpec> specs;
    for (const std::string& w : o.windows) specs.push_back(parseWindow(w));
    const int repeats = std::max(1, o.repeats);

    ProbeErrorTable table;
    ReferenceOptions ro = o.reference;
    ro.rotation = o.rotation.matrix();
    table.reference = exactReference(open, ro);
    table.probe = table.reference.header.path;
    table.lmaxMax = o.lmaxMax;
    table.repeats = repeats;
    table.rotation = o.rotation;
    table.windows = o.windows;
    for (int l = 0; l <= o.lmaxMax; ++l) {
        std::vector<double> times;
        SHCoefficients raw;
        for (int k = 0; k < repeats; ++k) {
            std::unique_ptr<ProbeReader> probe = open();
            const auto t0 = std::chrono::steady_clock::now();
            raw = projectProbe(*probe, {l, o.rotation});
            times.push_back(secondsSince(t0));
        }
        const double projectSeconds = median(times);
        for (std::size_t w = 0; w < specs.size(); ++w) {
            const auto t0 = std::chrono::steady_clock::now();
            const Windowed windowed = applyWindow(raw, specs[w]);
            ProbeErrorRow row;
            row.windowSeconds = secondsSince(t0);
            row.lmax = l;
            row.window = o.windows[w];
            row.applied = windowed.sh.window;
            row.projectSeconds = projectSeconds;
            row.error = shError(windowed.sh, table.reference);
            row.minE = windowed.minE;
            row.nonNegative = windowed.nonNegative;
            table.rows.push_back(row);
        }
    }
    return table;
}

int smallestLmaxMeeting(const ProbeErrorTable& table, const std::string& window, double tolerance, ErrorMetric metric) {
    int best = -1;
    for (const ProbeErrorRow& r : table.rows)
        if (r.window == window && metricValue(r.error.luminance, metric) <= tolerance && (best < 0 || r.lmax < best))
            best = r.lmax;
    return best;
}

const ProbeErrorRow* cheapestMeeting(const ProbeErrorTable& table, double tolerance, ErrorMetric metric) {
    const ProbeErrorRow* best = nullptr;
    auto better = [&](const ProbeErrorRow& a, const ProbeErrorRow& b) {  // a cheaper or better than b
        if (a.lmax != b.lmax) return a.lmax < b.lmax;
        const bool an = a.minE.value >= 0, bn = b.minE.value >= 0;
        if (an != bn) return an;
        // A tie (sloan's λ → 0 is window none) keeps the window asked first.
        const double ea = metricValue(a.error.luminance, metric), eb = metricValue(b.error.luminance, metric);
        return ea < eb && eb - ea > 1e-6 * eb;
    };
    for (const ProbeErrorRow& r : table.rows)
        if (metricValue(r.error.luminance, metric) <= tolerance && (!best || better(r, *best))) best = &r;
    return best;
}

// ---------------------------------------------------------------------------
// --lmax auto and --max-error

SHCoefficients truncateCoefficients(const SHCoefficients& sh, int lmax) {
    if (lmax < 0 || lmax > sh.lmax)
        throw Error("", "cannot truncate lmax " + std::to_string(sh.lmax) + " coefficients to lmax " + std::to_string(lmax));
    if (sh.window != "none") throw Error("", "truncate coefficients before windowing them (they have window " + sh.window + ")");
    SHCoefficients out = sh;
    out.lmax = lmax;
    out.rgb.resize(shCount(lmax));
    return out;
}

LmaxChoice chooseLmax(const SHCoefficients& radiance, const WindowSpec& window, const IrradianceReference& reference,
                      double tolerance, ErrorMetric metric, int lmaxMin) {
    if (radiance.quantity != Quantity::Radiance) throw Error("", "--lmax auto needs radiance coefficients L_lm");
    if (lmaxMin < 0 || lmaxMin > radiance.lmax)
        throw Error("", "--lmax auto: no lmax from " + std::to_string(lmaxMin) + " to " + std::to_string(radiance.lmax));
    LmaxChoice choice;
    for (int l = lmaxMin; l <= radiance.lmax; ++l) {
        choice.windowed = applyWindow(truncateCoefficients(radiance, l), window);
        choice.error = shError(choice.windowed.sh, reference);
        choice.lmax = l;
        choice.tried.push_back(metricValue(choice.error.luminance, metric));
        if (choice.tried.back() <= tolerance) {
            choice.met = true;
            break;
        }
    }
    return choice;
}

GateResult checkMaxError(const SHCoefficients& sh, const IrradianceReference& reference, double maxError, ErrorMetric metric) {
    GateResult g;
    g.error = shError(sh, reference);
    g.value = metricValue(g.error.luminance, metric);
    g.maxError = maxError;
    g.metric = metric;
    g.passed = g.value <= maxError;
    return g;
}

std::string gateLine(const GateResult& g, const IrradianceReference& reference) {
    return std::string("max-error: ") + errorMetricName(g.metric) + " " + shortPercent(g.value) + (g.passed ? " <= " : " > ") +
           shortPercent(g.maxError) + " (luminance, exact irradiance at " + std::to_string(reference.normals.size()) +
           " normals, downsample " + std::to_string(reference.downsample) + "): " + (g.passed ? "PASS" : "FAILURE");
}

// ---------------------------------------------------------------------------
// The mesh table

const MeshErrorRow* MeshErrorTable::find(const std::string& mode, int rays) const {
    for (const MeshErrorRow& r : rows)
        if (r.mode == mode && r.rays == rays) return &r;
    return nullptr;
}

namespace {

// B_s = Σ_i L_i T_si per channel (mono transfer serves every channel).
std::vector<RGB> litResult(const TransferResult& t, const SHCoefficients& lighting) {
    const int n = shCount(t.lmax);
    const std::size_t samples = t.sampleCount();
    std::vector<RGB> out(samples, RGB{0, 0, 0});
    for (std::size_t s = 0; s < samples; ++s)
        for (int c = 0; c < 3; ++c) {
            const float* T = &t.values[(s * t.channels + (t.channels == 3 ? c : 0)) * n];
            double b = 0;
            for (int i = 0; i < n; ++i) b += lighting.rgb[i][c] * T[i];
            out[s][c] = b;
        }
    return out;
}

// RMS over samples of the luminance of (a − b) · scale, relative to the RMS
// luminance of `ref`.
double relativeRms(const std::vector<RGB>& a, const std::vector<RGB>& b, double scale, const std::vector<RGB>& ref) {
    double d2 = 0, r2 = 0;
    for (std::size_t s = 0; s < ref.size(); ++s) {
        const double d = (luminance(a[s]) - luminance(b[s])) * scale, r = luminance(ref[s]);
        d2 += d * d, r2 += r * r;
    }
    return r2 > 0 ? std::sqrt(d2 / r2) : 0;
}

int modeCost(const std::string& mode) { return mode == "unshadowed" ? 0 : mode == "shadowed" ? 1 : 2; }

}  // namespace

MeshErrorTable measureMesh(const Scene& scene, const SHCoefficients& lighting, const MeshReportOptions& o) {
    if (lighting.quantity != Quantity::Radiance) throw Error("", "the mesh report needs radiance coefficients L_lm");
    if (o.lmax < 0 || o.lmax > kMaxTransferLmax)
        throw Error("", "transfer lmax must be from 0 to " + std::to_string(kMaxTransferLmax));
    if (lighting.lmax < o.lmax)
        throw Error("", "lighting of lmax " + std::to_string(lighting.lmax) + " cannot light transfer of lmax " + std::to_string(o.lmax));
    if (o.modes.empty()) throw Error("", "no transfer mode to measure");
    for (TransferMode m : o.modes)
        if (m == TransferMode::Auto) throw Error("", "the mesh report measures unshadowed, shadowed and interreflected transfer, not auto");
    for (int r : o.rays)
        if (r < 1) throw Error("", "ray counts must be ≥ 1, not " + std::to_string(r));
    if (o.referenceRays < 1) throw Error("", "the reference needs at least one ray");
    const std::size_t P = scene.primitives.size();
    std::vector<TriangleMeshView> views(P), none(P);
    std::size_t vertices = 0;
    for (std::size_t p = 0; p < P; ++p) {
        views[p] = {scene.primitives[p].positions, scene.primitives[p].triangles};
        vertices += scene.primitives[p].positions.size();
    }
    if (vertices == 0) throw Error(scene.path, "no vertices to bake transfer at");
    const RayTracer tracer(views);
    const RayTracer open(none);  // no blockers: V ≡ 1, the unshadowed integral by Monte Carlo
    std::vector<std::int64_t> offset;
    const SampleSet samples = vertexSamples(scene, std::vector<char>(P, 1), offset);
    const SceneHitShading shading(scene);

    SHCoefficients light = lighting;
    light.rgb.resize(shCount(o.lmax));
    struct Bake {
        std::vector<RGB> lit;
        double seconds = 0;
    };
    auto bake = [&](TransferMode mode, int rays, std::uint64_t seed) {
        TransferSettings t;
        t.mode = mode == TransferMode::Unshadowed ? TransferMode::Shadowed : mode;
        t.lmax = o.lmax;
        t.rays = rays;
        t.sequence = o.sequence;
        t.seed = seed;
        t.bounces = o.bounces;
        t.tolerance = o.bounceTolerance;
        const auto t0 = std::chrono::steady_clock::now();
        const TransferResult r = computeTransfer(mode == TransferMode::Unshadowed ? open : tracer, samples,
                                                 mode == TransferMode::Interreflected ? &shading : nullptr, t);
        Bake b;
        b.seconds = secondsSince(t0);
        b.lit = litResult(r, light);
        return b;
    };
    // Independent scrambles: the rows, their replicates, the two reference bakes.
    const std::uint64_t rowSeed = o.seed, replicaSeed = hashSeed(o.seed, 1), refSeeds[2] = {hashSeed(o.seed, 2), hashSeed(o.seed, 3)};

    MeshErrorTable table;
    table.mesh = scene.path;
    table.vertices = samples.size();
    table.lmax = o.lmax;
    table.referenceRays = o.referenceRays;
    std::vector<std::vector<RGB>> references(o.modes.size()), rowLit;  // rowLit[i]: table.rows[i]'s B
    std::size_t complete = 0;
    for (std::size_t k = 0; k < o.modes.size(); ++k) {
        const TransferMode mode = o.modes[k];
        const std::string name = transferModeName(mode);
        if (modeCost(name) > modeCost(transferModeName(o.modes[complete]))) complete = k;
        std::vector<RGB>& ref = references[k];
        double refStandardError = 0;
        std::string refName;
        if (mode == TransferMode::Unshadowed) {
            const auto t0 = std::chrono::steady_clock::now();
            ref = litResult(unshadowedTransfer(samples, o.lmax), light);
            MeshErrorRow closed{name, 0, secondsSince(t0), {}, 0, 0, "closed form", {}};
            table.rows.push_back(closed);
            rowLit.push_back(ref);
            refName = "closed form";
        } else {
            const Bake a = bake(mode, o.referenceRays, refSeeds[0]), b = bake(mode, o.referenceRays, refSeeds[1]);
            ref.resize(a.lit.size());
            for (std::size_t s = 0; s < ref.size(); ++s)
                for (int c = 0; c < 3; ++c) ref[s][c] = 0.5 * (a.lit[s][c] + b.lit[s][c]);
            // The mean of two replicates: each has error (a − b)/√2, their mean (a − b)/2.
            refStandardError = relativeRms(a.lit, b.lit, 0.5, ref);
            refName = "2 x " + std::to_string(o.referenceRays) + "-ray bakes";
        }
        std::vector<int> rays = o.rays;
        std::sort(rays.begin(), rays.end());
        rays.erase(std::unique(rays.begin(), rays.end()), rays.end());
        for (int n : rays) {
            const Bake a = bake(mode, n, rowSeed), b = bake(mode, n, replicaSeed);
            MeshErrorRow row;
            row.mode = name;
            row.rays = n;
            row.seconds = a.seconds;
            row.error = relativeErrorOf(a.lit, ref);
            row.standardError = relativeRms(a.lit, b.lit, 1 / std::sqrt(2.0), ref);
            row.referenceStandardError = refStandardError;
            row.reference = refName;
            table.rows.push_back(row);
            rowLit.push_back(a.lit);
        }
    }
    // `total`: every row (the closed form included) against the most complete reference.
    table.completeMode = transferModeName(o.modes[complete]);
    for (std::size_t i = 0; i < table.rows.size(); ++i) table.rows[i].total = relativeErrorOf(rowLit[i], references[complete]);
    return table;
}

int smallestRaysMeeting(const MeshErrorTable& table, const std::string& mode, double tolerance, ErrorMetric metric) {
    int best = -1;
    for (const MeshErrorRow& r : table.rows)
        if (r.mode == mode && r.rays > 0 && metricValue(r.error, metric) <= tolerance && (best < 0 || r.rays < best)) best = r.rays;
    return best;
}

const MeshErrorRow* cheapestMeshMeeting(const MeshErrorTable& table, double tolerance, ErrorMetric metric) {
    const MeshErrorRow* best = nullptr;
    for (const MeshErrorRow& r : table.rows) {
        if (metricValue(r.total, metric) > tolerance) continue;
        if (!best || modeCost(r.mode) < modeCost(best->mode) || (modeCost(r.mode) == modeCost(best->mode) && r.rays < best->rays))
            best = &r;
    }
    return best;
}

// ---------------------------------------------------------------------------
// --rays auto, prt --max-error

double transferStandardError(const TransferResult& a, const TransferResult& b) {
    if (a.values.size() != b.values.size()) throw Error("", "replicate bakes of different sizes");
    double d2 = 0, a2 = 0;
    for (std::size_t i = 0; i < a.values.size(); ++i) {
        const double d = (double(a.values[i]) - b.values[i]) / std::sqrt(2.0);
        d2 += d * d, a2 += double(a.values[i]) * a.values[i];
    }
    if (a2 == 0) return d2 == 0 ? 0 : INFINITY;
    return std::sqrt(d2 / a2);
}

TransferResult replicateBake(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
                             const TransferSettings& settings, const TransferResult& baked) {
    if (baked.mode == TransferMode::Unshadowed) return {};
    TransferSettings replica = settings;
    replica.mode = baked.mode;  // auto resolved
    replica.seed = hashSeed(settings.seed, 1);
    replica.progress = nullptr;
    return computeTransfer(tracer, samples, shading, replica);
}

double bakeStandardError(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
                         const TransferSettings& settings, const TransferResult& baked) {
    if (baked.mode == TransferMode::Unshadowed) return 0;
    return transferStandardError(baked, replicateBake(tracer, samples, shading, settings, baked));
}

RaysChoice chooseRays(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
                      const TransferSettings& settings, double tolerance, int maxRays) {
    RaysChoice c;
    if (settings.mode == TransferMode::Unshadowed) {
        c.met = true;
        c.result = unshadowedTransfer(samples, settings.lmax);
        c.tried.push_back({0, 0.0});
        return c;
    }
    for (int rays = 16; rays <= std::max(16, maxRays); rays *= 2) {
        TransferSettings t = settings;
        t.rays = rays;
        c.result = computeTransfer(tracer, samples, shading, t);
        c.rays = rays;
        c.replicate = replicateBake(tracer, samples, shading, t, c.result);
        c.standardError = c.result.mode == TransferMode::Unshadowed ? 0 : transferStandardError(c.result, c.replicate);
        c.tried.push_back({rays, c.standardError});
        if (c.standardError <= tolerance) {
            c.met = true;
            break;
        }
    }
    return c;
}

// ---------------------------------------------------------------------------
// prt --lmax auto

namespace {

void checkTruncation(const TransferResult& t, int lmax) {
    if (lmax < 0 || lmax > t.lmax)
        throw Error("", "cannot truncate lmax " + std::to_string(t.lmax) + " transfer to lmax " + std::to_string(lmax));
}

}  // namespace

double transferTruncationError(const TransferResult& t, int lmax) {
    checkTruncation(t, lmax);
    const std::size_t n = std::size_t(shCount(t.lmax)), kept = std::size_t(shCount(lmax));
    double dropped = 0, all = 0;
    for (std::size_t v = 0; v < t.values.size(); v += n)  // one (sample, channel) vector at a time
        for (std::size_t i = 0; i < n; ++i) {
            const double x2 = double(t.values[v + i]) * t.values[v + i];
            all += x2;
            if (i >= kept) dropped += x2;
        }
    return all > 0 ? std::sqrt(dropped / all) : 0;
}

TransferResult truncateTransfer(const TransferResult& t, int lmax) {
    checkTruncation(t, lmax);
    const std::size_t n = std::size_t(shCount(t.lmax)), kept = std::size_t(shCount(lmax));
    TransferResult out = t;
    out.lmax = lmax;
    out.values.clear();
    out.values.reserve(t.values.size() / n * kept);
    for (std::size_t v = 0; v < t.values.size(); v += n) out.values.insert(out.values.end(), t.values.begin() + v, t.values.begin() + v + kept);
    return out;
}

TransferLmaxChoice chooseTransferLmax(const TransferResult& t, double tolerance) {
    TransferLmaxChoice c;
    for (int l = 0; l <= t.lmax; ++l) {
        c.lmax = l;
        c.error = transferTruncationError(t, l);
        c.tried.push_back(c.error);
        if (c.error <= tolerance) break;
    }
    return c;
}

// ---------------------------------------------------------------------------
// Text

namespace {

std::string referenceText(const IrradianceReference& ref) {
    std::string s = "reference: exact irradiance at " + std::to_string(ref.normals.size()) +
                    " normals (Fibonacci sphere), downsample " + std::to_string(ref.downsample) + " (" +
                    std::to_string(ref.texels) + " texels), " + format("%.3g s", ref.seconds);
    if (ref.errorEstimated)
        s += "; its own error about " + shortPercent(ref.selfError.mean) + " mean, " + shortPercent(ref.selfError.max) +
             " max (against downsample " + std::to_string(2 * ref.downsample) + ")";
    return s + "\n";
}

std::string probeHeaderText(const ProbeErrorTable& t) {
    const ProbeHeader& h = t.reference.header;
    std::string s = "probe: " + t.probe + ", " + std::to_string(h.width) + "x" + std::to_string(h.height) + " " +
                    layoutName(h.layout) + ", colour space " + h.colorspace;
    if (t.reference.stats.negativePixels > 0) s += ", " + std::to_string(t.reference.stats.negativePixels) + " pixels with negative values (kept)";
    if (t.reference.stats.nonfiniteReplaced > 0)
        s += ", " + std::to_string(t.reference.stats.nonfiniteReplaced) + " non-finite values replaced by 0";
    if (!t.rotation.isIdentity())
        s += format(", turned by yaw %g", t.rotation.yaw) + format(" pitch %g", t.rotation.pitch) + format(" roll %g", t.rotation.roll);
    s += "\n" + referenceText(t.reference);
    s += "error: SH irradiance against the reference, relative, weighted by the exact value; mean, rms, max of "
         "luminance (Rec.709 Y); R G B: mean of each channel\n";
    s += "time: projection (median of " + std::to_string(t.repeats) +
         ", reading included) + window; min E: lowest reconstructed irradiance (16384 normals)\n";
    return s;
}

std::string padded(std::string s, std::size_t width) {
    if (s.size() < width) s.append(width - s.size(), ' ');
    return s;
}

std::string probeRowText(const ProbeErrorRow& r, std::size_t keyWidth) {
    std::string s = padded("lmax " + std::to_string(r.lmax) + " window " + r.window + ":", keyWidth);
    s += " mean " + percent(r.error.luminance.mean) + "  rms " + percent(r.error.luminance.rms) + "  max " +
         percent(r.error.luminance.max, 8);
    for (int c = 0; c < 3; ++c) s += std::string("  ") + channelLetter(c) + " " + percent(r.error.channel[c].mean);
    s += "  min E " + format("%11.4g", r.minE.value) + "  time " + milliseconds(r.seconds());
    if (r.applied != r.window) s += "  (" + r.applied + ")";
    if (r.minE.value < 0) s += "  ringing: E < 0";
    return s + "\n";
}

std::string meshRowText(const MeshErrorRow& r, std::size_t keyWidth) {
    std::string s = padded("mode " + r.mode + " rays " + std::to_string(r.rays) + ":", keyWidth);
    s += " mean " + percent(r.error.mean) + "  rms " + percent(r.error.rms) + "  max " + percent(r.error.max, 8) +
         "  stderr " + percent(r.standardError) + "  total mean " + percent(r.total.mean) + "  time " + milliseconds(r.seconds);
    return s + "\n";
}

}  // namespace

std::string reportText(const ProbeErrorTable* probe, const MeshErrorTable* mesh, const std::optional<ReportTolerance>& tol) {
    std::string s;
    if (probe) {
        s += probeHeaderText(*probe);
        std::size_t key = 0;
        for (const ProbeErrorRow& r : probe->rows)
            key = std::max(key, ("lmax " + std::to_string(r.lmax) + " window " + r.window + ":").size());
        for (const ProbeErrorRow& r : probe->rows) s += probeRowText(r, key);
    }
    if (mesh) {
        s += "mesh: " + mesh->mesh + ", " + std::to_string(mesh->vertices) + " vertices, transfer lmax " +
             std::to_string(mesh->lmax) + ", lit by the probe's radiance coefficients (white receiver: B = sum_i L_i T_i)\n";
        s += "error: per-vertex B against the mode's reference, relative, luminance; stderr: from a replicate bake "
             "(independent seed), relative rms; total: against the " + mesh->completeMode + " reference\n";
        std::vector<std::string> seen;
        for (const MeshErrorRow& r : mesh->rows)
            if (std::find(seen.begin(), seen.end(), r.mode) == seen.end()) {
                seen.push_back(r.mode);
                s += "reference " + r.mode + ": " + r.reference;
                if (r.referenceStandardError > 0) s += ", its stderr " + shortPercent(r.referenceStandardError) + " rms";
                s += "\n";
            }
        std::size_t key = 0;
        for (const MeshErrorRow& r : mesh->rows) key = std::max(key, ("mode " + r.mode + " rays " + std::to_string(r.rays) + ":").size());
        for (const MeshErrorRow& r : mesh->rows) s += meshRowText(r, key);
    }
    if (tol && probe) {
        const char* m = errorMetricName(tol->metric);
        if (const ProbeErrorRow* c = cheapestMeeting(*probe, tol->value, tol->metric))
            s += "cheapest: lmax " + std::to_string(c->lmax) + " window " + c->window + " (" + m + " " +
                 shortPercent(metricValue(c->error.luminance, tol->metric)) + " <= " + shortPercent(tol->value) + ")\n";
        else {
            const ProbeErrorRow* best = nullptr;
            for (const ProbeErrorRow& r : probe->rows)
                if (!best || metricValue(r.error.luminance, tol->metric) < metricValue(best->error.luminance, tol->metric)) best = &r;
            s += std::string("cheapest: none meets ") + m + " " + shortPercent(tol->value);
            if (best)
                s += " (best: lmax " + std::to_string(best->lmax) + " window " + best->window + ", " + m + " " +
                     shortPercent(metricValue(best->error.luminance, tol->metric)) + ")";
            s += "\n";
        }
    }
    if (tol && mesh) {
        const char* m = errorMetricName(tol->metric);
        if (const MeshErrorRow* c = cheapestMeshMeeting(*mesh, tol->value, tol->metric))
            s += "cheapest mesh: mode " + c->mode + " rays " + std::to_string(c->rays) + " (total " + m + " " +
                 shortPercent(metricValue(c->total, tol->metric)) + " <= " + shortPercent(tol->value) + ")\n";
        else
            s += std::string("cheapest mesh: none meets total ") + m + " " + shortPercent(tol->value) + "\n";
    }
    return s;
}

// ---------------------------------------------------------------------------
// CSV

namespace {

std::string g17(double v) { return format("%.17g", v); }

std::string csvField(const std::string& s) {
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    return q + "\"";
}

}  // namespace

std::string reportCsv(const ProbeErrorTable* probe, const MeshErrorTable* mesh) {
    std::string s =
        "table,lmax,window,applied_window,mode,rays,seconds,project_seconds,window_seconds,mean,rms,max,"
        "mean_r,rms_r,max_r,mean_g,rms_g,max_g,mean_b,rms_b,max_b,min_e,min_e_channel,non_negative,standard_error,"
        "reference_standard_error,total_mean,total_rms,total_max\n";
    if (probe)
        for (const ProbeErrorRow& r : probe->rows) {
            s += "probe," + std::to_string(r.lmax) + "," + csvField(r.window) + "," + csvField(r.applied) + ",,," +
                 g17(r.seconds()) + "," + g17(r.projectSeconds) + "," + g17(r.windowSeconds) + "," +
                 g17(r.error.luminance.mean) + "," + g17(r.error.luminance.rms) + "," + g17(r.error.luminance.max);
            for (int c = 0; c < 3; ++c)
                s += "," + g17(r.error.channel[c].mean) + "," + g17(r.error.channel[c].rms) + "," + g17(r.error.channel[c].max);
            s += "," + g17(r.minE.value) + "," + channelLetter(r.minE.channel) + "," + (r.nonNegative ? "true" : "false") + ",,,,,\n";
        }
    if (mesh)
        for (const MeshErrorRow& r : mesh->rows)
            s += "mesh," + std::to_string(mesh->lmax) + ",,," + csvField(r.mode) + "," + std::to_string(r.rays) + "," +
                 g17(r.seconds) + ",,," + g17(r.error.mean) + "," + g17(r.error.rms) + "," + g17(r.error.max) +
                 ",,,,,,,,,,,,," + g17(r.standardError) + "," + g17(r.referenceStandardError) + "," + g17(r.total.mean) + "," +
                 g17(r.total.rms) + "," + g17(r.total.max) + "\n";
    return s;
}

// ---------------------------------------------------------------------------
// JSON

namespace {

nlohmann::ordered_json errorJson(const IrradianceError& e) { return {{"mean", e.mean}, {"rms", e.rms}, {"max", e.max}}; }

nlohmann::ordered_json referenceJson(const IrradianceReference& ref) {
    nlohmann::ordered_json j;
    j["method"] = "exact irradiance, every texel against every normal (shbake irradiance --method exact)";
    j["normals"] = ref.normals.size();
    j["sphere"] = "fibonacci";
    j["downsample"] = ref.downsample;
    j["texels"] = ref.texels;
    j["seconds"] = ref.seconds;
    if (ref.errorEstimated) {
        j["self_error"] = errorJson(ref.selfError);
        j["self_error_against_downsample"] = 2 * ref.downsample;
    }
    return j;
}

}  // namespace

nlohmann::ordered_json reportJson(const ProbeErrorTable* probe, const MeshErrorTable* mesh,
                                  const std::optional<ReportTolerance>& tol) {
    nlohmann::ordered_json j;
    j["schema"] = "shbake-report/1";
    j["generator"] = std::string("shbake ") + version();
    j["error"] = "relative, weighted by the exact value: mean sum|d|/sum(ref), rms sqrt(sum d^2/sum ref^2), max of |d|/ref; "
                 "luminance is Rec.709 Y; 0.01 = 1%";
    if (probe) {
        const ProbeHeader& h = probe->reference.header;
        nlohmann::ordered_json p;
        p["path"] = probe->probe;
        p["width"] = h.width;
        p["height"] = h.height;
        p["layout"] = layoutName(h.layout);
        p["colorspace"] = h.colorspace;
        p["negative_pixels"] = probe->reference.stats.negativePixels;
        p["nonfinite_replaced"] = probe->reference.stats.nonfiniteReplaced;
        p["rotation"] = rotationJson(probe->rotation.matrix());
        p["reference"] = referenceJson(probe->reference);
        p["lmax_max"] = probe->lmaxMax;
        p["windows"] = probe->windows;
        p["repeats"] = probe->repeats;
        p["quantity"] = "irradiance E(n) from radiance coefficients L_lm, E = sum A_l w_l L_lm Y_lm(n)";
        nlohmann::ordered_json rows = nlohmann::ordered_json::array();
        for (const ProbeErrorRow& r : probe->rows) {
            nlohmann::ordered_json row;
            row["lmax"] = r.lmax;
            row["coefficients"] = shCount(r.lmax);
            row["window"] = r.window;
            row["applied_window"] = r.applied;
            row["seconds"] = r.seconds();
            row["project_seconds"] = r.projectSeconds;
            row["window_seconds"] = r.windowSeconds;
            row["luminance"] = errorJson(r.error.luminance);
            row["channels"] = {{"R", errorJson(r.error.channel[0])},
                               {"G", errorJson(r.error.channel[1])},
                               {"B", errorJson(r.error.channel[2])}};
            row["min_irradiance"] = {{"value", r.minE.value},
                                     {"channel", channelLetter(r.minE.channel)},
                                     {"normal", {r.minE.normal[0], r.minE.normal[1], r.minE.normal[2]}}};
            row["non_negative"] = r.nonNegative;
            rows.push_back(row);
        }
        p["rows"] = rows;
        j["probe"] = p;
    }
    if (mesh) {
        nlohmann::ordered_json m;
        m["path"] = mesh->mesh;
        m["vertices"] = mesh->vertices;
        m["lmax"] = mesh->lmax;
        m["lit_result"] = "B = sum_i L_i T_i per channel: exit radiance of a white receiver, L_i the probe's radiance coefficients";
        m["reference_rays"] = mesh->referenceRays;
        m["complete_mode"] = mesh->completeMode;
        nlohmann::ordered_json rows = nlohmann::ordered_json::array();
        for (const MeshErrorRow& r : mesh->rows)
            rows.push_back({{"mode", r.mode},
                            {"rays", r.rays},
                            {"seconds", r.seconds},
                            {"luminance", errorJson(r.error)},
                            {"standard_error", r.standardError},
                            {"reference", r.reference},
                            {"reference_standard_error", r.referenceStandardError},
                            {"total", errorJson(r.total)}});
        m["rows"] = rows;
        j["mesh"] = m;
    }
    if (tol) {
        nlohmann::ordered_json t;
        t["value"] = tol->value;
        t["metric"] = errorMetricName(tol->metric);
        if (probe) {
            const ProbeErrorRow* c = cheapestMeeting(*probe, tol->value, tol->metric);
            if (c) t["cheapest"] = {{"lmax", c->lmax}, {"window", c->window}, {"error", metricValue(c->error.luminance, tol->metric)}};
            else t["cheapest"] = nullptr;
        }
        if (mesh) {
            const MeshErrorRow* c = cheapestMeshMeeting(*mesh, tol->value, tol->metric);
            if (c) t["cheapest_mesh"] = {{"mode", c->mode}, {"rays", c->rays}, {"total", metricValue(c->total, tol->metric)}};
            else t["cheapest_mesh"] = nullptr;
        }
        j["tolerance"] = t;
    }
    return j;
}

// ---------------------------------------------------------------------------
// SVG

namespace {

std::string xmlEscape(const std::string& s) {
    std::string out;
    for (char c : s) {
        switch (c) {
        case '&': out += "&amp;"; break;
        case '<': out += "&lt;"; break;
        case '>': out += "&gt;"; break;
        case '"': out += "&quot;"; break;
        default: out += c;
        }
    }
    return out;
}

// Decades [lo, hi] (powers of ten) covering the values, at least one apart.
std::pair<int, int> decades(double lo, double hi) {
    int a = int(std::floor(std::log10(lo) + 1e-9)), b = int(std::ceil(std::log10(hi) - 1e-9));
    if (b <= a) b = a + 1;
    return {a, b};
}

std::string tickLabel(int decade, double mantissa, bool asPercent) {
    const double v = mantissa * std::pow(10.0, decade) * (asPercent ? 100 : 1);
    return format("%.6g", v) + (asPercent ? "%" : "");
}

const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};

}  // namespace

namespace {

constexpr double kPanelW = 800, kPanelH = 500;

// One plot: the elements of a kPanelW × kPanelH panel.
std::string svgPanel(const Plot& plot) {
    constexpr double W = kPanelW, H = kPanelH, left = 90, right = 210, top = 50, bottom = 70;
    const double pw = W - left - right, ph = H - top - bottom;
    double xlo = INFINITY, xhi = -INFINITY, ylo = INFINITY, yhi = -INFINITY;
    int hidden = 0;
    for (const PlotSeries& s : plot.series)
        for (const PlotPoint& p : s.points) {
            if (!(p.seconds > 0) || !(p.error > 0) || !std::isfinite(p.seconds) || !std::isfinite(p.error)) {
                ++hidden;
                continue;
            }
            xlo = std::min(xlo, p.seconds), xhi = std::max(xhi, p.seconds);
            ylo = std::min(ylo, p.error), yhi = std::max(yhi, p.error);
        }
    if (plot.tolerance && *plot.tolerance > 0) ylo = std::min(ylo, *plot.tolerance), yhi = std::max(yhi, *plot.tolerance);
    if (!(xlo <= xhi)) xlo = 1e-3, xhi = 1;
    if (!(ylo <= yhi)) ylo = 1e-3, yhi = 1;
    // A margin of 25% on each side, so no point or tolerance sits on the frame.
    // (Not structured bindings: clang 14, which builds the fuzzers, cannot
    // capture those in the lambdas below.)
    const std::pair<int, int> xd = decades(xlo / 1.25, xhi * 1.25), yd = decades(ylo / 1.25, yhi * 1.25);
    const int xa = xd.first, xb = xd.second, ya = yd.first, yb = yd.second;
    auto X = [&](double v) { return left + pw * (std::log10(v) - xa) / (xb - xa); };
    auto Y = [&](double v) { return top + ph * (1 - (std::log10(v) - ya) / (yb - ya)); };
    auto num = [](double v) { return format("%.2f", v); };

    std::string s = "<rect width=\"" + num(W) + "\" height=\"" + num(H) + "\" fill=\"white\"/>\n";
    s += "<text x=\"" + num(left + pw / 2) + "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">" + xmlEscape(plot.title) + "</text>\n";
    // Grid and ticks: a labelled line per decade, unlabelled ones at 2..9
    // (labelled at 2 and 5 when the axis spans a single decade).
    s += "<g class=\"grid\" stroke=\"#e0e0e0\" stroke-width=\"1\">\n";
    std::string labels;
    for (int axis = 0; axis < 2; ++axis) {
        const int a = axis == 0 ? xa : ya, b = axis == 0 ? xb : yb;
        for (int d = a; d <= b; ++d)
            for (int m = 1; m <= 9; ++m) {
                if (d == b && m > 1) break;
                const double v = m * std::pow(10.0, d);
                const bool labelled = m == 1 || (b - a == 1 && (m == 2 || m == 5));
                const std::string stroke = m == 1 ? " stroke=\"#b0b0b0\"" : "";
                if (axis == 0) {
                    const double x = X(v);
                    s += "<line x1=\"" + num(x) + "\" y1=\"" + num(top) + "\" x2=\"" + num(x) + "\" y2=\"" + num(top + ph) + "\"" + stroke + "/>\n";
                    if (labelled)
                        labels += "<text class=\"tick\" x=\"" + num(x) + "\" y=\"" + num(top + ph + 18) + "\" text-anchor=\"middle\">" +
                                  tickLabel(d, m, false) + "</text>\n";
                } else {
                    const double y = Y(v);
                    s += "<line x1=\"" + num(left) + "\" y1=\"" + num(y) + "\" x2=\"" + num(left + pw) + "\" y2=\"" + num(y) + "\"" + stroke + "/>\n";
                    if (labelled)
                        labels += "<text class=\"tick\" x=\"" + num(left - 8) + "\" y=\"" + num(y + 4) + "\" text-anchor=\"end\">" +
                                  tickLabel(d, m, true) + "</text>\n";
                }
            }
    }
    s += "</g>\n" + labels;
    s += "<rect x=\"" + num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(pw) + "\" height=\"" + num(ph) +
         "\" fill=\"none\" stroke=\"black\"/>\n";
    s += "<text class=\"xlabel\" x=\"" + num(left + pw / 2) + "\" y=\"" + num(H - 22) + "\" text-anchor=\"middle\">" +
         xmlEscape(plot.xLabel) + " (log)</text>\n";
    s += "<text class=\"ylabel\" transform=\"translate(22 " + num(top + ph / 2) + ") rotate(-90)\" text-anchor=\"middle\">" +
         xmlEscape(plot.yLabel) + " (log)</text>\n";
    if (plot.tolerance && *plot.tolerance > 0) {
        const double y = Y(*plot.tolerance);
        s += "<line class=\"tolerance\" x1=\"" + num(left) + "\" y1=\"" + num(y) + "\" x2=\"" + num(left + pw) + "\" y2=\"" + num(y) +
             "\" stroke=\"#d62728\" stroke-width=\"1.5\" stroke-dasharray=\"6 4\"/>\n";
        s += "<text x=\"" + num(left + pw - 4) + "\" y=\"" + num(y - 5) + "\" text-anchor=\"end\" fill=\"#d62728\">tolerance " +
             xmlEscape(shortPercent(*plot.tolerance)) + "</text>\n";
    }
    for (std::size_t i = 0; i < plot.series.size(); ++i) {
        const PlotSeries& ser = plot.series[i];
        const std::string colour = kPalette[i % (sizeof kPalette / sizeof *kPalette)];
        std::string points, marks;
        for (const PlotPoint& p : ser.points) {
            if (!(p.seconds > 0) || !(p.error > 0) || !std::isfinite(p.seconds) || !std::isfinite(p.error)) continue;
            points += num(X(p.seconds)) + "," + num(Y(p.error)) + " ";
            marks += "<circle cx=\"" + num(X(p.seconds)) + "\" cy=\"" + num(Y(p.error)) + "\" r=\"3\"/>\n";
            if (!p.label.empty())
                marks += "<text x=\"" + num(X(p.seconds) + 5) + "\" y=\"" + num(Y(p.error) - 4) + "\" font-size=\"10\">" +
                         xmlEscape(p.label) + "</text>\n";
        }
        s += "<g class=\"series\" data-name=\"" + xmlEscape(ser.name) + "\" fill=\"" + colour + "\">\n";
        if (!points.empty()) {
            points.pop_back();
            s += "<polyline points=\"" + points + "\" fill=\"none\" stroke=\"" + colour + "\" stroke-width=\"1.5\"/>\n";
        }
        s += marks + "</g>\n";
        const double ly = top + 10 + 20 * double(i);
        s += "<line x1=\"" + num(left + pw + 14) + "\" y1=\"" + num(ly) + "\" x2=\"" + num(left + pw + 40) + "\" y2=\"" + num(ly) +
             "\" stroke=\"" + colour + "\" stroke-width=\"2\"/>\n";
        s += "<text class=\"legend\" x=\"" + num(left + pw + 46) + "\" y=\"" + num(ly + 4) + "\">" + xmlEscape(ser.name) + "</text>\n";
    }
    if (hidden > 0)
        s += "<text x=\"" + num(left) + "\" y=\"" + num(H - 6) + "\" font-size=\"10\">" + std::to_string(hidden) +
             " point(s) with zero time or error are not drawn on log axes</text>\n";
    return s;
}

}  // namespace

std::string svgPlots(const std::vector<Plot>& plots) {
    const double h = kPanelH * std::max<std::size_t>(1, plots.size());
    auto num = [](double v) { return format("%.2f", v); };
    std::string s = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    s += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(kPanelW) + "\" height=\"" + num(h) + "\" viewBox=\"0 0 " +
         num(kPanelW) + " " + num(h) + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
    for (std::size_t i = 0; i < plots.size(); ++i)
        s += "<g class=\"panel\" transform=\"translate(0 " + num(kPanelH * double(i)) + ")\">\n" + svgPanel(plots[i]) + "</g>\n";
    return s + "</svg>\n";
}

std::string svgPlot(const Plot& plot) { return svgPlots({plot}); }

std::vector<Plot> reportPlots(const ProbeErrorTable* probe, const MeshErrorTable* mesh, ErrorMetric metric,
                              const std::optional<double>& tolerance) {
    std::vector<Plot> plots;
    if (probe) {
        Plot plot;
        plot.tolerance = tolerance;
        plot.yLabel = std::string(errorMetricName(metric)) + " relative error of irradiance (luminance)";
        plot.title = probe->probe + ": SH irradiance error against time (labels: lmax)";
        for (const std::string& w : probe->windows) {
            PlotSeries s{"window " + w, {}};
            for (const ProbeErrorRow& r : probe->rows)
                if (r.window == w) s.points.push_back({r.seconds(), metricValue(r.error.luminance, metric), std::to_string(r.lmax)});
            plot.series.push_back(s);
        }
        plots.push_back(plot);
    }
    if (mesh) {
        Plot plot;
        plot.tolerance = tolerance;
        plot.xLabel = "bake time (s)";
        plot.yLabel = std::string(errorMetricName(metric)) + " relative error of the lit result (luminance)";
        plot.title = mesh->mesh + ": transfer error against bake time (labels: rays)";
        std::vector<std::string> modes;
        for (const MeshErrorRow& r : mesh->rows)
            if (std::find(modes.begin(), modes.end(), r.mode) == modes.end()) modes.push_back(r.mode);
        for (const std::string& m : modes) {
            PlotSeries s{"transfer " + m, {}};
            for (const MeshErrorRow& r : mesh->rows)
                if (r.mode == m) s.points.push_back({r.seconds, metricValue(r.error, metric), std::to_string(r.rays)});
            plot.series.push_back(s);
        }
        plots.push_back(plot);
    }
    return plots;
}

}  // namespace shbake
