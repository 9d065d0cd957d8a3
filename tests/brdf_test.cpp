// BRDFs against closed forms (GGX normalisation, Phong's normalisation at
// normal incidence, Lambert's SH matrix), reciprocity, white-furnace bounds,
// the lobe quadrature against an independent brute-force integration, and
// the least-squares view fit against the exit integrals it fits.
#include "shbake/transfer/brdf.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kY00 = 0.282094791773878;  // REFERENCE-VALUES.md

Vec3 unitAbove(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0, 1);
    const double z = u(rng), phi = 2 * kPi * u(rng), s = std::sqrt(1 - z * z);
    return {s * std::cos(phi), s * std::sin(phi), z};
}

// g_i = ∫ Y_i(ω) f(ω, wo) max(0, ω_z) dω, i < shCount(lmax), by the
// midpoint rule in (cos θ, φ): an estimator independent of the library's
// lobe-following quadrature. `nz` × 4 nz cells.
std::vector<double> bruteForce(const BrdfLobe& lobe, const Vec3& wo, int lmax, int nz) {
    const int nphi = 4 * nz, n = shCount(lmax);
    std::vector<double> g(n, 0.0), y(n);
    for (int a = 0; a < nz; ++a) {
        const double z = (a + 0.5) / nz, s = std::sqrt(1 - z * z);
        for (int b = 0; b < nphi; ++b) {
            const double p = 2 * kPi * (b + 0.5) / nphi;
            const Vec3 wi{s * std::cos(p), s * std::sin(p), z};
            const double f = lobe.eval(wi, wo) * z;
            if (f == 0) continue;
            evalSH(lmax, wi[0], wi[1], wi[2], y);
            for (int i = 0; i < n; ++i) g[i] += f * y[i];
        }
    }
    for (double& x : g) x *= (1.0 / nz) * (2 * kPi / nphi);
    return g;
}

}  // namespace

// ∫ D(h) (n·h) dh = 2π ∫₀¹ D(μ) μ dμ = 1 for every α. Midpoint rule in μ
// with 10⁶ cells; D's width in μ is about α²/2 ≥ 2e-3 here, so the rule's
// error is below 1e-6.
TEST(Brdf, GgxDistributionIsNormalised) {
    for (double alpha : {0.0625, 0.25, 0.64, 1.0}) {
        const int N = 1000000;
        double sum = 0;
        for (int k = 0; k < N; ++k) {
            const double mu = (k + 0.5) / N;
            sum += ggxD(alpha, mu) * mu;
        }
        EXPECT_NEAR(2 * kPi * sum / N, 1.0, 1e-6) << "alpha " << alpha;
    }
    EXPECT_EQ(ggxD(0.5, -0.1), 0.0);
    EXPECT_DOUBLE_EQ(ggxD(0.5, 1.0), 1 / (kPi * 0.25));  // α² / (π α⁴) at h = n
}

// glTF Appendix B: V = 0.5 / (cosI √(cosO²(1−α²)+α²) + cosO √(cosI²(1−α²)+α²));
// α = 1 gives 0.5 / (cosI + cosO). Round-off only.
TEST(Brdf, SmithVisibilityClosedForms) {
    EXPECT_NEAR(smithVisibility(1.0, 0.3, 0.7), 0.5 / (0.3 + 0.7), 1e-15);
    EXPECT_NEAR(smithVisibility(0.5, 1.0, 1.0), 0.25, 1e-15);  // both normal: 0.5 / (2 · 1)
    EXPECT_EQ(smithVisibility(0.5, -0.2, 0.7), 0.0);
    EXPECT_NEAR(schlickWeight(1.0), 0.0, 0.0);
    EXPECT_NEAR(schlickWeight(0.0), 1.0, 0.0);
    EXPECT_NEAR(schlickWeight(0.5), 1.0 / 32, 1e-16);
}

// f(wi, wo) = f(wo, wi): Phong about the mirror direction (r·wi = r'·wo)
// and the glTF material (h, D, V and Schlick's |wo·h| = |wi·h| are all
// symmetric). Round-off only (1e-12 relative).
TEST(Brdf, Reciprocity) {
    std::mt19937_64 rng(1);
    const RGB base{0.8, 0.5, 0.2};
    for (const char* spec : {"phong=20", "material", "lambert"}) {
        const BrdfSpec s = parseBrdf(spec);
        for (int k = 0; k < 200; ++k) {
            const Vec3 a = unitAbove(rng), b = unitAbove(rng);
            const RGB f1 = brdfValue(s, base, 0.3, 0.5, a, b), f2 = brdfValue(s, base, 0.3, 0.5, b, a);
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(f1[c], f2[c], 1e-12 * std::max(1.0, std::abs(f1[c]))) << spec;
        }
    }
}

// The lobes and weights sum to glTF Appendix B's f = (1 − F) c_diff/π + F D V,
// written out here from the specification. Round-off only.
TEST(Brdf, MaterialIsAppendixB) {
    std::mt19937_64 rng(2);
    const RGB base{0.9, 0.6, 0.1};
    for (double metallic : {0.0, 0.4, 1.0})
        for (double roughness : {0.25, 0.5, 0.9})
            for (int k = 0; k < 50; ++k) {
                const Vec3 wi = unitAbove(rng), wo = unitAbove(rng), h = normalized(add(wi, wo));
                const double alpha = roughness * roughness;
                const double D = alpha * alpha / (kPi * std::pow(h[2] * h[2] * (alpha * alpha - 1) + 1, 2));
                const double a2 = alpha * alpha;
                const double V = 0.5 / (wi[2] * std::sqrt(wo[2] * wo[2] * (1 - a2) + a2) +
                                        wo[2] * std::sqrt(wi[2] * wi[2] * (1 - a2) + a2));
                const RGB f = brdfValue(parseBrdf("material"), base, metallic, roughness, wi, wo);
                for (int c = 0; c < 3; ++c) {
                    const double cdiff = base[c] * (1 - metallic), f0 = 0.04 * (1 - metallic) + base[c] * metallic;
                    const double F = f0 + (1 - f0) * std::pow(1 - std::abs(dot(wo, h)), 5);
                    const double expect = (1 - F) * cdiff / kPi + F * D * V;
                    EXPECT_NEAR(f[c], expect, 1e-12 * std::max(1.0, expect));
                }
            }
}

// Normalised Phong has directional albedo exactly 1 at normal incidence
// ((S+2)/(2π) ∫ cos^(S+1) = 1), less elsewhere (the lobe leaves the
// hemisphere); Lambert's is 1 everywhere. Tolerances: Phong's nodes are
// Gauss points in u = cos^(S+1) α, where the integrand u^(1/(S+1)) has a
// derivative singular at 0 (measured error ≤ 2.4e-5: 5e-5); Lambert's
// integrand is a polynomial in cos θ, integrated exactly (1e-12).
TEST(Brdf, WhiteFurnaceClosedForms) {
    for (double S : {0.0, 1.0, 10.0, 100.0}) {
        const BrdfLobe lobe = brdfLobes(parseBrdf("phong=" + std::to_string(int(S))), 0)[0];
        const double a0 = lobeExitIntegrals(lobe, 0, {0, 0, 1})[0] / kY00;
        EXPECT_NEAR(a0, 1.0, 5e-5) << "S " << S;
        for (double theta : {0.3, 0.8, 1.3}) {
            const double a = lobeExitIntegrals(lobe, 0, {std::sin(theta), 0, std::cos(theta)})[0] / kY00;
            EXPECT_LE(a, 1.0 + 5e-5) << "S " << S << " theta " << theta;
            EXPECT_GT(a, 0.0);
        }
    }
    const BrdfLobe lambert = brdfLobes(parseBrdf("lambert"), 0)[0];
    EXPECT_NEAR(lobeExitIntegrals(lambert, 0, {0.6, 0, 0.8})[0] / kY00, 1.0, 1e-12);
}

// A white metal (F = 1) reflects at most all the light: its directional
// albedo ∫ D V cos ≤ 1 at every view and roughness (the height-correlated
// Smith term loses energy, never creates it); at roughness 0.25 and normal
// incidence it loses under 2% (single-scattering GGX albedo is above 0.98
// at α ≤ 0.1, Kulla & Conty 2017). Each lobe alone stays ≤ 1. glTF's
// dielectric (metallic 0) is not energy-conserving at grazing views (its
// (1 − F) diffuse term uses each direction's own F): printed, bounded only
// at normal incidence. 1e-4: the quadrature's error on these lobes.
TEST(Brdf, WhiteFurnaceBounds) {
    const BrdfSpec material = parseBrdf("material");
    for (double roughness : {0.25, 0.5, 0.8, 1.0})
        for (double theta : {0.0, 0.5, 1.0, 1.4}) {
            const Vec3 wo{std::sin(theta), 0, std::cos(theta)};
            const std::vector<BrdfLobe> lobes = brdfLobes(material, roughness);
            for (const BrdfLobe& lobe : lobes) EXPECT_LE(lobeExitIntegrals(lobe, 0, wo)[0] / kY00, 1.0 + 1e-4);
            for (double metallic : {0.0, 1.0}) {
                const std::vector<RGB> w = brdfLobeWeights(material, {1, 1, 1}, metallic);
                double albedo = 0;
                for (std::size_t k = 0; k < lobes.size(); ++k) albedo += w[k][0] * lobeExitIntegrals(lobes[k], 0, wo)[0] / kY00;
                if (metallic == 1 || theta == 0)
                    EXPECT_LE(albedo, 1.0 + 1e-4) << "roughness " << roughness << " theta " << theta << " metallic " << metallic;
                if (metallic == 0 && theta == 1.4) std::printf("white dielectric, roughness %.2f, 80 deg view: albedo %.4f\n", roughness, albedo);
                EXPECT_GT(albedo, 0.3);
                if (metallic == 1 && roughness == 0.25 && theta == 0.0) EXPECT_GT(albedo, 0.98);
            }
        }
}

// The lobe-following quadrature against the midpoint rule on a 800 × 3200
// grid, for the exit integrals of every SH function to lmax 4: the grid has
// ≥ 10 cells across a lobe of α = 0.0625 (≈ 0.1 rad wide) away from the
// pole; the horizon clips the lobe (a kink both rules resolve only to
// O(h²)). Measured worst: 2.0e-3 of the lobe's albedo (α = 0.0625, a view
// 63° off the normal, Y_4,1), so 3e-3 (the albedo floored at 0.01 for the
// nearly empty Schlick lobe at normal view).
TEST(Brdf, LobeQuadratureMatchesBruteForce) {
    const int lmax = 4;
    double worst = 0;
    for (const char* spec : {"material", "phong=30"})
        for (double roughness : {0.25, 0.6})
            for (double theta : {0.3, 1.1}) {
                const Vec3 wo{std::sin(theta), 0, std::cos(theta)};
                for (const BrdfLobe& lobe : brdfLobes(parseBrdf(spec), roughness)) {
                    const std::vector<double> g = lobeExitIntegrals(lobe, lmax, wo), ref = bruteForce(lobe, wo, lmax, 800);
                    const double scale = std::max(std::abs(ref[0]) / kY00, 0.01) * kY00;
                    for (std::size_t i = 0; i < g.size(); ++i) {
                        EXPECT_NEAR(g[i], ref[i], 3e-3 * scale) << spec << " " << lobe.describe() << " theta " << theta << " i " << i;
                        worst = std::max(worst, std::abs(g[i] - ref[i]) / scale);
                    }
                }
                if (std::string(spec) != "material") break;  // Phong has no roughness
            }
    std::printf("lobe quadrature vs 800 x 3200 midpoint grid: worst difference %.2e of the albedo\n", worst);
}

// Lambert's exit integrals do not depend on the view: g_i = (Â_l/π) Y_i(n),
// which the fit represents exactly with Y_00: B_i0 = g_i / Y_00, every other
// entry 0. 1e-8: the quadrature is exact (polynomials in cos θ) and the
// fit's normal equations (the hemisphere's Gram matrix) leave round-off
// (measured 1.1e-10).
TEST(Brdf, LambertMatrixIsTheClosedForm) {
    const int lmax = 4, n = shCount(lmax);
    const std::vector<double> B = brdfMatrix(brdfLobes(parseBrdf("lambert"), 0)[0], lmax);
    const std::vector<double> yn = evalSH(lmax, 0, 0, 1);
    for (int l = 0; l <= lmax; ++l)
        for (int m = -l; m <= l; ++m) {
            const int i = shIndex(l, m);
            for (int j = 0; j < n; ++j) {
                const double expect = j == 0 ? cosineLobe(l) / kPi * yn[i] / kY00 : 0.0;
                EXPECT_NEAR(B[i * n + j], expect, 1e-8) << "i " << i << " j " << j;
            }
        }
}

// The fit reproduces the exit integrals it fits: at views off its nodes the
// residual of the l ≤ 2 rows (where the lighting's energy is) is small for
// a rough lobe. The bound is what lmax 6 reaches for roughness 0.6 (measured
// below 1% of the albedo), with margin; a fit at lmax 0 (the view
// dependence dropped) must fail it (negative control).
TEST(Brdf, ViewFitReproducesTheExitIntegrals) {
    const BrdfLobe lobe = brdfLobes(parseBrdf("material"), 0.6)[1];
    auto worst = [&](int fitLmax) {
        const int lmax = 6, n = shCount(lmax), nf = shCount(fitLmax);
        const std::vector<double> B = brdfMatrix(lobe, fitLmax);
        std::vector<double> Bfull(std::size_t(n) * n, 0.0);
        for (int i = 0; i < nf; ++i)
            for (int j = 0; j < nf; ++j) Bfull[i * n + j] = B[i * nf + j];
        const std::vector<double> Bl = fitLmax == lmax ? B : Bfull;
        double err = 0;
        for (double theta : {0.13, 0.71, 1.17})
            for (double phi : {0.4, 2.9}) {
                const Vec3 v{std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
                const std::vector<double> g = lobeExitIntegrals(lobe, lmax, v), y = evalSH(lmax, v[0], v[1], v[2]);
                for (int i = 0; i < shCount(std::min(2, fitLmax)); ++i) {
                    double fit = 0;
                    for (int j = 0; j < n; ++j) fit += Bl[i * n + j] * y[j];
                    err = std::max(err, std::abs(fit - g[i]) / std::abs(g[0]));
                }
            }
        return err;
    };
    const double e6 = worst(6), e0 = worst(0);
    std::printf("view fit, roughness 0.6: worst |fit - g_i| / g_0 over l <= 2: lmax 6 %.2e, lmax 0 %.2e\n", e6, e0);
    EXPECT_LT(e6, 0.02);
    EXPECT_GT(e0, 0.02);
}

TEST(Brdf, ParseRefusesBadSpecs) {
    EXPECT_EQ(parseBrdf("phong=12.5").exponent, 12.5);
    EXPECT_EQ(brdfName(parseBrdf("phong=12.5")), "phong=12.5");
    EXPECT_EQ(brdfName(parseBrdf("material")), "material");
    for (const char* bad : {"phong=-1", "phong=", "phong=x", "phong=1e9", "glossy", "", "phong=nan"})
        EXPECT_THROW(parseBrdf(bad), Error) << bad;
}
