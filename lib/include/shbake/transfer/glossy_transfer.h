// Glossy radiance transfer (Sloan, Kautz & Snyder 2002, §6): a transfer
// matrix M_p per sample that maps the source lighting's SH coefficients L
// (radiance L_lm of `shbake project`, world frame, sh.h basis) to the SH
// coefficients of the transferred incident radiance at p, also in the world
// frame: L'_p = M_p L, L'_p(ω) ≈ L(ω) V_p(ω). The BRDF is not in M_p: the
// renderer applies it (brdf.h) as an SH matrix in the local frame, so the
// exit radiance toward v is
//     B(v) = ∫ L(ω) V_p(ω) f(ω, v) max(0, n·ω) dω
//          ≈ Σ_k w_k · y(v_local)ᵀ B_kᵀ R_p M_p L,
// R_p the SH rotation from the world frame to the sample's local frame
// (+z the normal), B_k the lobe matrices of brdfMatrix() and w_k the lobe
// weights (brdfLobeWeights(): the base colour, metallic, Fresnel's f0).
//
// (M_p)_ij = ∫ Y_i(ω) Y_j(ω) V_p(ω) dω over the sphere, with V_p = 1 below
// the horizon (n·ω ≤ 0): those directions are removed by the cosine of the
// exit integral whatever V is, and with V = 1 there an unoccluded sample has
// M_p = I exactly, so band-limiting M adds no error on a convex mesh
// (shadowed = unshadowed) and ringing from the horizon's step is avoided.
//  - Unshadowed: M_p = I for every sample (no rays, nothing stored).
//  - Shadowed: M_p = I − (2π/N) Σ_{j blocked} Y(ω_j) Y(ω_j)ᵀ, ω_j the N
//    ray directions, uniform over the hemisphere about n (pdf 1/(2π)), from
//    the diffuse bake's origins and excluded triangles (SampleSet). Ray j of
//    sample s leaves along ω_j = R_s l_j (traced rounded to float): l_j is
//    point j of direction set p_s, the concentric map lifted to the +z
//    hemisphere (area-preserving) of the 2-D sequence seeded by
//    directionSetSeed(seed, p_s); R_s and p_s are rayFrame(seed, P, s, n_s)'s
//    (transfer.h: normalFrame(n_s) turned about n_s by an angle hashed from
//    (seed, s), the set hashed likewise), so neighbouring samples' errors
//    decorrelate. P = min(64, samples, 64 MiB / (8 N n)) sets are shared by
//    all samples. Since Y(R l) = D(R) Y(l) (SHEulerRotation, D block
//    diagonal by band), M_p = I − (2π/N) D A_s Dᵀ with
//    A_s = Σ_{j blocked} Y(l_j) Y(l_j)ᵀ in the local frame, over basis values
//    tabulated once per set (evalSH's values); when more than half of the
//    rays are blocked, A_s is the set's sum over all N minus the open rays'.
//    A_s is summed by a tiled kernel (4 × 8 entries held in AVX registers
//    over all rows, SSE2 where the processor lacks AVX; no FMA), each entry
//    the sequential sum in the order j of the same double products on either
//    path; D A Dᵀ's upper triangle is computed and mirrored, so M_p is
//    symmetric to the bit; a sample with no ray blocked has M_p = I exactly.
//    Results do not depend on the thread count.
//  - Interreflected (RGB, one matrix per channel c): a blocked ray ω_j
//    brings back the light of the diffuse interreflection's random walk
//    from its hit (transfer.h, BounceWalker: the hit's diffuse albedo,
//    cosine-weighted bounces, Russian roulette, the stop rule K), escaping
//    in direction d_j with throughput β_j:
//        M_p,c = I − (2π/N) Σ_{j blocked} Y(ω_j) (Y(ω_j) − β_j,c Y(d_j))ᵀ,
//    an unbiased estimate of (M_p,c)_ik = ∫ Y_i(ω) R_k,c(ω) dω, R_k,c(ω)
//    the radiance toward p along −ω when the scene is lit by Y_k (= Y_k(ω)
//    where V_p(ω) = 1). The surfaces the paths hit reflect diffusely with
//    their albedo (base colour × (1 − metallic), albedoAt()): a glossy
//    receiver's specular lobe does not reflect light onto other receivers.
//    Not symmetric. The same rays as shadowed: the Y(ω_j) Y(ω_j)ᵀ sums as
//    there, and Σ Y(ω_j) β_j,c Y(d_j)ᵀ = D Σ Y(l_j) β_j,c Y(d_j)ᵀ (the
//    escapes' Y(d_j) in the world frame) by the same kernel.
#pragma once
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/transfer/brdf.h"
#include "shbake/transfer/raytrace.h"
#include "shbake/transfer/transfer.h"

namespace shbake {

constexpr int kMaxGlossyLmax = kMaxTransferLmax;

struct GlossyTransferResult {
    TransferMode mode = TransferMode::Unshadowed;
    int lmax = 0;
    // matrices[(s n + i) n + j] = (M_s)_ij, n = shCount(lmax); empty when
    // every M_s is the identity (unshadowed).
    // Interreflected: three per sample, matrices[((s 3 + c) n + i) n + j].
    std::vector<float> matrices;
    int channels = 1;  // 1, or 3 (interreflected)
    std::uint64_t bounceRays = 0;
    int bounceLimit = 0;      // K of the stop rule (interreflected)
    double maxAlbedo = 0;     // ρmax of the stop rule
    std::uint64_t rays = 0, hits = 0;
    double traceSeconds = 0;
    std::size_t coefficients() const { return std::size_t((lmax + 1) * (lmax + 1)); }
};

// Bytes of `samples` n × n matrices of `bytesPerValue` each.
std::uint64_t glossyMatrixBytes(std::uint64_t samples, int lmax, int bytesPerValue);
// Throws Error(path, …) with the bytes needed when they exceed `available`
// (physicalMemoryBytes() by default): called before anything is allocated.
void checkGlossyMemory(const std::string& path, std::uint64_t samples, int lmax, int bytesPerValue,
                       std::uint64_t available);
std::uint64_t physicalMemoryBytes();

// Unshadowed, shadowed or interreflected glossy transfer (settings.mode;
// lmax, rays, sequence, seed, bounces, tolerance as for diffuse transfer;
// `shading` needed for interreflected only). Throws Error("", …) on a bad
// setting or when the matrices would not fit in physical memory.
GlossyTransferResult computeGlossyTransfer(const RayTracer& tracer, const SampleSet& samples,
                                           const TransferSettings& settings, const HitShading* shading = nullptr);

// The world directions of sample s's settings.rays rays (of a bake of
// sampleCount samples), in double (computeGlossyTransfer traces them rounded
// to float): R_s l_j, l_j point j of the sample's direction set (header
// comment, Shadowed) and R_s its frame. x, y, z hold settings.rays.
void glossyRayDirections(const TransferSettings& settings, std::size_t sampleCount, std::size_t s, const Float3& normal,
                         double* x, double* y, double* z);

// The world → local SH rotation R_p of a sample with unit normal n: the
// local frame is (t, b, n) of orthonormalBasis(n) (sampling.h), and the
// matrix is row-major n × n, block diagonal by band.
std::vector<double> localFrameRotation(const Vec3& normal, int lmax);
// The same for any local frame: toLocal's rows are the frame's unit axes
// (x, y, z) in the world (a rotation: right-handed), e.g. an anisotropic
// lobe's (t', n × t', n) (brdf.h).
std::vector<double> frameRotation(const Mat3& toLocal, int lmax);

}  // namespace shbake
