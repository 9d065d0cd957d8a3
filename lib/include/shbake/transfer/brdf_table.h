// A BRDF's lobe matrices over roughness (brdf.h), for surfaces whose
// roughness varies (glTF's metallicRoughnessTexture, applied per vertex at
// render time: render_material.h).
//
// Roughness changes the shape of the material's GGX lobes, so a per-vertex
// roughness r needs B_k(r) = brdfMatrix(lobe k at r). The table holds
// B_k at kRoughnessNodes nodes uniform in roughness, r_i = i / (K − 1), and
// B_k(r) is the Catmull–Rom spline through them (uniform knots; at the two
// ends the missing neighbour is the linear extrapolation of the last two
// nodes, so the spline stays cubic-exact inside and linear-exact at the
// ends). The spline goes through every node (B_k(r_i) exact).
//
// Why these: measured at lmax 4 with the hemisphere-relative error below
// at the midpoints of every interval, the worst over r in [0, 1]
// (GGX lobes with Fresnel (1 − s) / s):
//   K = 17, uniform in roughness: Catmull–Rom 0.22% / 0.67%, linear 0.74% / 1.18%,
//           nearest node 10.8% / 13.9%;
//   K = 17, uniform in α = r²:    Catmull–Rom 1.8% / 3.7% (the band-limited
//           lobes change fastest at small α, where α-uniform nodes are sparse);
//   K = 9,  uniform in roughness: Catmull–Rom 0.90% / 2.8%.
// Lobes that do not depend on roughness (the diffuse ones, Phong) have one
// matrix, node 0's.
#pragma once
#include <array>
#include <map>
#include <mutex>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/transfer/brdf.h"

namespace shbake {

constexpr int kRoughnessNodes = 17;

// Node i's roughness, i / (nodes − 1).
double roughnessNode(int i, int nodes = kRoughnessNodes);

// The spline's weights at roughness r (clamped to [0, 1]): B(r) =
// Σ_q weight[q] B(r_{node[q]}) over `count` distinct nodes (at most 4, the
// weights summing to 1; a node's own roughness gives that node alone).
struct RoughnessWeights {
    int count = 0;
    std::array<int, 4> node{};
    std::array<double, 4> weight{};
};
RoughnessWeights roughnessWeights(double roughness, int nodes = kRoughnessNodes);
// The nearest node alone (the negative control the tests compare against).
RoughnessWeights nearestRoughnessNode(double roughness, int nodes = kRoughnessNodes);

// Whether lobe k's shape depends on roughness (GGX).
bool lobeDependsOnRoughness(const BrdfLobe& lobe);

// brdfMatrix() kept by lobe (shape, Fresnel, exponent, α) and lmax, so that
// a load that meets the same lobes on several primitives (or a table's node
// and a material's factor at that roughness) computes each once. Measured
// lobes are computed each time (their table is not part of the key).
// Thread-safe; the matrix is brdfMatrix()'s, bit for bit.
class BrdfMatrixCache {
public:
    std::vector<double> matrix(const BrdfLobe& lobe, int lmax);

private:
    using Key = std::tuple<int, int, int, double, double>;  // shape, Fresnel, lmax, exponent, α
    std::mutex mutex_;
    std::map<Key, std::vector<double>> kept_;
};

// The lobe matrices of `lobes` (brdfLobes() of one BRDF at any roughness)
// at the nodes `needed[i]` marks (every node when empty):
// matrix(k, i) = brdfMatrix(lobes[k] at r_i, lmax) for a roughness-dependent
// lobe, matrix(k, 0) its only one otherwise. Built in parallel, each matrix
// on its own (the same bits whatever the threads), through `cache` when given.
class BrdfRoughnessTable {
public:
    BrdfRoughnessTable(const std::vector<BrdfLobe>& lobes, int lmax, const std::vector<char>& needed = {},
                       int nodes = kRoughnessNodes, BrdfMatrixCache* cache = nullptr);
    int lmax() const { return lmax_; }
    int nodes() const { return nodes_; }
    std::size_t lobeCount() const { return lobes_.size(); }
    const BrdfLobe& lobe(std::size_t k) const { return lobes_[k]; }
    // Empty for a node that was not built.
    const std::vector<double>& matrix(std::size_t k, int node) const;
    // Σ_q w.weight[q] matrix(k, w.node[q]) (for a roughness-independent lobe
    // its one matrix). Throws Error when a node it needs was not built.
    std::vector<double> interpolate(std::size_t k, const RoughnessWeights& w) const;

private:
    int lmax_, nodes_;
    std::vector<BrdfLobe> lobes_;
    std::vector<std::vector<std::vector<double>>> matrices_;  // [k][node]
};

// The glossy "brdf" metadata member "textures": which of the material's
// textures the renderer applies and how (per vertex, render_material.h;
// the roughness table's nodes and interpolation); null for a measured BRDF
// (the table is the whole BRDF).
nlohmann::json brdfTextureMetadata(const BrdfSpec& spec);

// The relative error of lobe matrix A against B over the hemisphere of views
// brdfMatrix fits (what the renderer evaluates):
//   √( ∫_{z>0} ‖(A − B) y(v)‖² dv / ∫_{z>0} ‖B y(v)‖² dv ),
// the integrals exact for the band-limited integrand (Gauss–Legendre in
// cos θ_v, uniform in φ_v).
double lobeMatrixError(const std::vector<double>& A, const std::vector<double>& B, int lmax);

}  // namespace shbake
