// Speed against error (SPEC §3 `report`, issue 6): how well SH irradiance of
// each lmax and window reproduces a probe's exact irradiance, and what it
// costs; the smallest setting that meets a tolerance (--lmax auto) and the
// check behind --max-error.
//
// The measure (Ramamoorthi & Hanrahan 2001, §3's "average error"):
//  - the reference is the exact irradiance E(n) = ∫ L max(n·ω, 0) dω of the
//    probe (irradiance.h: every texel against every normal) on a dense,
//    near-uniform set of normals, a Fibonacci sphere of 2048 by default;
//  - the approximation is E from the (windowed) radiance coefficients,
//    E = Σ Â_l w_l L_lm Y_lm(n), at the same normals;
//  - errors are relative and weighted by the exact value (irradiance.h's
//    relativeError): mean Σ|ΔY| / ΣY, rms √(ΣΔY² / ΣY²), max the largest
//    |ΔY| / Y, on Rec.709 luminance Y and on each channel alone. 0.01 is 1%.
//    A reference that is 0 everywhere (an all-black probe, a closed room)
//    gives 0 against an approximation that is 0 too, and +∞ otherwise.
// The 2001 paper reports about 25%, 8% and 1% mean error at lmax 0, 1, 2 on
// its probes; probes with a sun are much harder.
//
// Large probes are integrated after merging N×N texels (gatherTexels'
// downsample, chosen to keep at most kDefaultReferenceTexels); the
// reference's own error is estimated by comparing it with the reference at
// 2N, and stated in every report.
//
// Everything here is a function of its arguments; nothing prints. Times
// (seconds, steady clock) are measurements, never compared by tests.
#pragma once
#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/coefficients.h"
#include "shbake/irradiance.h"
#include "shbake/probe.h"
#include "shbake/rotation.h"
#include "shbake/scene.h"
#include "shbake/transfer.h"
#include "shbake/window.h"

namespace shbake {

// ---------------------------------------------------------------------------
// The reference

constexpr int kDefaultReferenceNormals = 2048;
// Exact integration costs texels × normals; 2^18 texels (a 724×362 lat-long)
// against 2048 normals is about 0.1 s on two cores.
constexpr std::size_t kDefaultReferenceTexels = std::size_t(1) << 18;


// The smallest N ≥ 1 with ⌈W/N⌉·⌈H/N⌉ ≤ maxTexels.
int referenceDownsample(int width, int height, std::size_t maxTexels = kDefaultReferenceTexels);

// Opens the probe afresh each time it is called (a report reads it several
// times, always front to back, never holding the image).
using ProbeOpener = std::function<std::unique_ptr<ProbeReader>()>;
ProbeOpener probeOpener(const std::string& path, const ProbeOptions& options);

struct ReferenceOptions {
    int normals = kDefaultReferenceNormals;
    int downsample = 0;  // 0 = referenceDownsample(W, H, maxTexels)
    std::size_t maxTexels = kDefaultReferenceTexels;
    // The rotation the coefficients were turned by (SHCoefficients::rotation):
    // the reference at normal n is the probe's E(Rᵀ n).
    Mat3 rotation = identityMat3();
    bool estimateError = true;  // also integrate at 2N (a quarter of the work)
};

struct IrradianceReference {
    std::vector<Vec3> normals;  // unit, world frame
    std::vector<RGB> exact;     // E(n), irradiance (not E/π)
    Mat3 rotation = identityMat3();
    int downsample = 1;
    std::size_t texels = 0;     // texels integrated
    // The reference at 2N against this one (luminance): an estimate of this
    // reference's own error (merging texels and clamping the texels that
    // straddle a horizon are its only approximations). All 0 when not estimated.
    bool errorEstimated = false;
    IrradianceError selfError;
    double seconds = 0;         // gathering and integrating, both resolutions
    // What the probe reader found (negative pixels, replaced NaN/Inf).
    ProbeHeader header;
    ProbeStats stats;
};

// Reads the probe once (twice with estimateError). Throws Error(path, ...)
// as ProbeReader does, and Error("", ...) for normals < 1.
IrradianceReference exactReference(const ProbeOpener& open, const ReferenceOptions& options = {});

// ---------------------------------------------------------------------------
// Error of SH irradiance against the reference

struct ShError {
    IrradianceError luminance;               // Rec.709 Y, as relativeError()
    std::array<IrradianceError, 3> channel;  // R, G, B, each alone
};

// relativeError()'s measure on channel c alone.
IrradianceError channelError(const std::vector<RGB>& approx, const std::vector<RGB>& exact, int c);

// E from `sh` (radiance or irradiance coefficients, any window) against the
// reference at its normals. Throws Error("", ...) when `sh` was turned by a
// different rotation than the reference (the two would not describe the
// same lighting).
ShError shError(const SHCoefficients& sh, const IrradianceReference& reference);

enum class ErrorMetric { Mean, Rms, Max };
constexpr const char* kErrorMetricList = "mean, rms, max";
const char* errorMetricName(ErrorMetric);
ErrorMetric errorMetricFromName(const std::string& name);  // throws Error("", ...)
double metricValue(const IrradianceError& e, ErrorMetric metric);

// A relative error or tolerance as written on a command line: "0.01" or
// "1%" (both 0.01). Throws Error("", ...) unless finite and ≥ 0.
double parseFraction(const std::string& text);

// ---------------------------------------------------------------------------
// The probe table: every lmax 0..lmaxMax × every window

constexpr int kDefaultReportLmaxMax = 8;
constexpr int kDefaultReportRepeats = 3;
constexpr const char* kDefaultReportWindows = "none,hann,lanczos,sloan,auto";

struct ProbeReportOptions {
    int lmaxMax = kDefaultReportLmaxMax;
    std::vector<std::string> windows{"none", "hann", "lanczos", "sloan", "auto"};  // parseWindow() names
    int repeats = kDefaultReportRepeats;  // projection timed this many times; the median is kept
    Rotation rotation;
    ReferenceOptions reference;           // its rotation is set from `rotation`
};

struct ProbeErrorRow {
    int lmax = 0;
    std::string window;            // as asked ("auto")
    std::string applied;           // as applied ("sloan=0.0123", "none")
    double projectSeconds = 0;     // projectProbe at this lmax (median), reading included
    double windowSeconds = 0;      // applyWindow (the λ search of sloan/auto)
    ShError error;
    MinIrradiance minE;            // of the windowed coefficients (16384 normals)
    bool nonNegative = true;       // applyWindow()'s: false when no window of the family reaches E ≥ 0
    double seconds() const { return projectSeconds + windowSeconds; }
};

struct ProbeErrorTable {
    std::string probe;             // the path, for messages
    IrradianceReference reference; // normals and values too
    int lmaxMax = 0;
    int repeats = 0;
    Rotation rotation;
    std::vector<std::string> windows;
    std::vector<ProbeErrorRow> rows;  // lmax-major, windows in the order asked
    const ProbeErrorRow* find(int lmax, const std::string& window) const;
};

// Throws Error(path, ...) for an unreadable probe, Error("", ...) for a bad
// window name or lmaxMax outside 0..kMaxLmax.
ProbeErrorTable measureProbe(const ProbeOpener& open, const ProbeReportOptions& options = {});

// The smallest lmax whose row for `window` has metric ≤ tolerance; −1 when
// no lmax of the table meets it. (lmax 2k+1 never beats lmax 2k unwindowed:
// Â_l = 0 for odd l > 1.)
int smallestLmaxMeeting(const ProbeErrorTable& table, const std::string& window, double tolerance,
                        ErrorMetric metric = ErrorMetric::Mean);

// The cheapest row meeting the tolerance: the smallest lmax (the fewest
// coefficients to store and evaluate); at that lmax, windows keeping E ≥ 0
// before those that ring, then the smallest error (within 1e-6 of itself a
// tie, won by the window asked first). nullptr when none meets it.
const ProbeErrorRow* cheapestMeeting(const ProbeErrorTable& table, double tolerance,
                                     ErrorMetric metric = ErrorMetric::Mean);

// ---------------------------------------------------------------------------
// --lmax auto and --max-error for project, irradiance and matrix

// The first (L+1)² coefficients: exactly the projection at lmax L (each
// coefficient is its own integral; rotations act band by band). The window
// is reset to "none": windows depend on lmax, apply them after truncating.
SHCoefficients truncateCoefficients(const SHCoefficients& sh, int lmax);

struct LmaxChoice {
    int lmax = 0;                // the smallest meeting the tolerance, else lmaxMax
    bool met = false;            // false: even lmaxMax does not meet it
    Windowed windowed;           // the coefficients at `lmax`, windowed
    ShError error;               // theirs
    std::vector<double> tried;   // the metric at lmaxMin..lmax, in order
};

// Defaults for the CLI: --tolerance of --lmax auto (the 2001 paper's 1%),
// and the largest lmax it tries (matrix: 2, its 4×4 form holds bands 0–2).
constexpr double kDefaultLmaxAutoTolerance = 0.01;
constexpr int kDefaultLmaxAutoMax = 8;

// --lmax auto: `radiance` holds radiance coefficients projected (and turned)
// at the largest lmax allowed, unwindowed; each smaller lmax is a prefix.
// Tries lmax = lmaxMin, lmaxMin+1, … ≤ radiance.lmax: truncate, window with
// `window`, measure against `reference`, stop at the first metric ≤ tolerance.
LmaxChoice chooseLmax(const SHCoefficients& radiance, const WindowSpec& window, const IrradianceReference& reference,
                      double tolerance, ErrorMetric metric = ErrorMetric::Mean, int lmaxMin = 0);

// --max-error: the error of the coefficients a command is about to write.
struct GateResult {
    ShError error;
    double value = 0;     // metricValue(error.luminance, metric)
    double maxError = 0;
    ErrorMetric metric = ErrorMetric::Mean;
    bool passed = true;   // value ≤ maxError
};
GateResult checkMaxError(const SHCoefficients& sh, const IrradianceReference& reference, double maxError,
                         ErrorMetric metric = ErrorMetric::Mean);

// The closing line of a gate, idiff-style and greppable:
// "max-error: mean 1.23% <= 2% (luminance, 2048 normals): PASS" or "... > ...: FAILURE".
std::string gateLine(const GateResult& gate, const IrradianceReference& reference);

// ---------------------------------------------------------------------------
// The mesh table: transfer modes × ray counts (transfer.h)
//
// The lit result at vertex p is B_p = Σ_i L_i T_pi per channel, the exit
// radiance of a white receiver (transfer excludes the receiver's albedo):
// L_i the probe's radiance coefficients at the transfer lmax, unwindowed.
// Each row is one bake, compared per vertex (luminance, relativeError()'s
// measure over vertices) with its mode's reference:
//  - unshadowed: the closed form (1/π) Â_l Y_lm(n) (rays 0 is the closed
//    form itself; rays N > 0 is the Monte Carlo estimator of the same
//    integral, V ≡ 1: it measures the estimator, as the other modes' rows do);
//  - shadowed and interreflected: the mean of two bakes of referenceRays
//    with independent seeds, whose standard error is stated.
// The standard error of a row is estimated from a second bake of the same
// ray count with an independent seed (Owen-scrambled Sobol is randomised
// QMC, so independent scrambles are independent replicates): the RMS of
// (B_a − B_b)/√2 over vertices, relative to the RMS of the reference.
// `total` compares the row with the reference of the most complete mode
// measured (interreflected ⊃ shadowed ⊃ unshadowed): what choosing that
// setting costs against the best model of the scene.

struct MeshReportOptions {
    std::vector<TransferMode> modes{TransferMode::Unshadowed, TransferMode::Shadowed, TransferMode::Interreflected};
    std::vector<int> rays{16, 64, 256, 1024};
    int referenceRays = 4096;
    int lmax = kDefaultLmax;
    std::uint64_t seed = 0;
    Sequence sequence = Sequence::Sobol;
    int bounces = kDefaultBounces;
    double bounceTolerance = kDefaultTolerance;
};

struct MeshErrorRow {
    std::string mode;              // transferModeName()
    int rays = 0;                  // per vertex; 0 for the closed form
    double seconds = 0;            // bake time (one bake, rays and bounces)
    IrradianceError error;         // per-vertex lit result against the mode's reference (luminance)
    double standardError = 0;      // relative RMS, from a replicate bake (0 for the closed form)
    double referenceStandardError = 0;  // of the mode's reference (0 for a closed form)
    std::string reference;         // "closed form", "2 x 4096-ray bakes"
    IrradianceError total;         // against the most complete mode's reference
};

struct MeshErrorTable {
    std::string mesh;
    std::size_t vertices = 0;
    int lmax = 0;
    int referenceRays = 0;
    std::string completeMode;      // the mode whose reference `total` uses
    std::vector<MeshErrorRow> rows;  // modes in the order asked, rays ascending
    const MeshErrorRow* find(const std::string& mode, int rays) const;
};

// Every primitive of `scene` receives transfer and blocks. `lighting` holds
// radiance coefficients with lmax ≥ options.lmax (the first (lmax+1)² are
// used). Throws Error("", ...) on a bad setting or an empty scene.
MeshErrorTable measureMesh(const Scene& scene, const SHCoefficients& lighting, const MeshReportOptions& options = {});

// --rays auto: the fewest rays of the table whose row for `mode` has its
// own-reference metric ≤ tolerance; −1 when none.
int smallestRaysMeeting(const MeshErrorTable& table, const std::string& mode, double tolerance,
                        ErrorMetric metric = ErrorMetric::Mean);
// The cheapest row whose `total` error meets the tolerance: the cheapest
// mode (unshadowed, shadowed, interreflected), then the fewest rays.
const MeshErrorRow* cheapestMeshMeeting(const MeshErrorTable& table, double tolerance,
                                        ErrorMetric metric = ErrorMetric::Mean);

// ---------------------------------------------------------------------------
// --rays auto and --max-error for prt: the Monte Carlo error of a bake,
// estimated without a reference from a replicate with an independent seed.

// Relative RMS standard error of `a`: RMS over every value of (a − b)/√2,
// divided by the RMS of a's values (b a replicate of a: same settings, an
// independent seed). 0 when both are 0 everywhere.
double transferStandardError(const TransferResult& a, const TransferResult& b);

constexpr int kDefaultRaysAutoMax = 4096;

struct RaysChoice {
    int rays = 0;                 // the fewest candidate meeting the tolerance, else the last tried
    bool met = false;
    double standardError = 0;     // of the bake at `rays`
    std::vector<std::pair<int, double>> tried;  // (rays, standard error), ascending
    TransferResult result;        // the bake at `rays` (settings.seed)
    TransferResult replicate;     // its replicate (seed hashSeed(settings.seed, 1)); empty for unshadowed
};

// Bakes at 16, 32, 64, … ≤ maxRays rays (doubling: the error of scrambled
// Sobol falls at least as N^-1/2, so no smaller count between two tried
// ones is skipped by more than a factor 2), each with a replicate seed
// hashSeed(seed, 1), and stops at the first whose standard error is ≤
// tolerance. Unshadowed transfer needs no rays: rays 0, error 0.
RaysChoice chooseRays(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
                      const TransferSettings& settings, double tolerance, int maxRays = kDefaultRaysAutoMax);

// The standard error of a bake with `settings` (for prt --max-error): one
// replicate bake. 0 for unshadowed transfer (the closed form).
double bakeStandardError(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
                         const TransferSettings& settings, const TransferResult& baked);

// The replicate bakeStandardError() compares `baked` with: `settings` with
// the mode `baked` resolved to and seed hashSeed(settings.seed, 1). Empty
// (no values) for unshadowed transfer.
TransferResult replicateBake(const RayTracer& tracer, const SampleSet& samples, const HitShading* shading,
                             const TransferSettings& settings, const TransferResult& baked);

// ---------------------------------------------------------------------------
// --lmax auto for prt: the smallest lmax whose truncation of a bake keeps
// the transfer within a tolerance.
//
// The truncation error of transfer `t` at lmax L: the energy of the dropped
// coefficients (bands L+1 .. t.lmax) relative to the whole,
//   e(L) = RMS_{p,c} ‖T_pc, i ≥ (L+1)²‖ / RMS_{p,c} ‖T_pc‖
//        = √(Σ_{p,c} Σ_{i≥(L+1)²} T_pci² / Σ_{p,c} Σ_i T_pci²)
// over samples p and channels c. Why it is the right measure: the lit result
// B_pc = Σ_i L_ic T_pci drops D_pc = Σ_{i≥(L+1)²} L_ic T_pci, and by
// Cauchy–Schwarz |D_pc| ≤ ‖L_c‖ ‖T_pc, dropped‖, so for any lighting with
// ‖L_c‖ ≤ 1 the RMS of D over samples is at most e(L) · RMS ‖T_pc‖, and
// RMS ‖T_pc‖ is, by the same inequality, the bound on the RMS of B itself
// for such lighting: e(L) bounds the error relative to the brightest result
// unit-norm lighting can give (a dim lighting's own result can be smaller).
// Monte Carlo noise puts energy into every band, so a noisy bake keeps more
// bands (the choice errs on the safe side). 0 when t is 0 everywhere.
// Throws Error("", ...) unless 0 ≤ lmax ≤ t.lmax.
double transferTruncationError(const TransferResult& t, int lmax);

// The first (lmax+1)² coefficients of each sample and channel: the bake at
// lmax (each coefficient is its own integral over the same directions).
// bounceEnergy and the counters are kept. Throws as above.
TransferResult truncateTransfer(const TransferResult& t, int lmax);

struct TransferLmaxChoice {
    int lmax = 0;               // the smallest meeting the tolerance (t.lmax always does: e = 0)
    double error = 0;           // e(lmax)
    std::vector<double> tried;  // e(0) .. e(lmax), in order
};
TransferLmaxChoice chooseTransferLmax(const TransferResult& t, double tolerance);

// ---------------------------------------------------------------------------
// Formats: an aligned, greppable table; CSV; JSON ("shbake-report/1"); SVG.

struct ReportTolerance {
    double value = 0;
    ErrorMetric metric = ErrorMetric::Mean;
};

// One line per row, "lmax 2 window none: mean 1.234% rms …" and
// "mode shadowed rays 64: mean …", with a header saying what the numbers
// are, and with a tolerance closing lines "cheapest: lmax N window W (mean
// X% <= Y%)" and "cheapest mesh: mode M rays N (…)", or "… none meets …".
std::string reportText(const ProbeErrorTable* probe, const MeshErrorTable* mesh,
                       const std::optional<ReportTolerance>& tolerance);
// Header line, then one line per row; probe and mesh rows share the columns
// (a row leaves the other kind's columns empty).
std::string reportCsv(const ProbeErrorTable* probe, const MeshErrorTable* mesh);
nlohmann::ordered_json reportJson(const ProbeErrorTable* probe, const MeshErrorTable* mesh,
                                  const std::optional<ReportTolerance>& tolerance);

// A log-log plot of error against time: one polyline per series, each
// point labelled, decade ticks with labels on both axes, and the tolerance
// as a dashed horizontal line. Points with a time or error ≤ 0 cannot be
// drawn on log axes and are left out (the caption counts them).
struct PlotPoint {
    double seconds = 0, error = 0;  // error as a fraction
    std::string label;              // drawn beside the point ("2" for lmax 2)
};
struct PlotSeries {
    std::string name;
    std::vector<PlotPoint> points;
};
struct Plot {
    std::string title;
    std::string xLabel = "time (s)";
    std::string yLabel = "mean relative error";
    std::vector<PlotSeries> series;
    std::optional<double> tolerance;
};
std::string svgPlot(const Plot& plot);
// Several plots stacked in one SVG, one panel each.
std::string svgPlots(const std::vector<Plot>& plots);
// A panel per table: series per window of the probe table (points labelled
// by lmax), and per transfer mode of the mesh table (labelled by ray count,
// errors against each mode's reference).
std::vector<Plot> reportPlots(const ProbeErrorTable* probe, const MeshErrorTable* mesh, ErrorMetric metric,
                              const std::optional<double>& tolerance);

}  // namespace shbake
