// BRDFs against closed forms (GGX normalisation, Phong's normalisation at
// normal incidence, Lambert's SH matrix), reciprocity, white-furnace bounds,
// the lobe quadrature against an independent brute-force integration, and
// the least-squares view fit against the exit integrals it fits.
#include "shbake/transfer/brdf.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"
#include "test_util.h"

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
                if (metallic == 1 || theta == 0) {
                    EXPECT_LE(albedo, 1.0 + 1e-4) << "roughness " << roughness << " theta " << theta << " metallic " << metallic;
                }
                if (metallic == 0 && theta == 1.4) std::printf("white dielectric, roughness %.2f, 80 deg view: albedo %.4f\n", roughness, albedo);
                EXPECT_GT(albedo, 0.3);
                if (metallic == 1 && roughness == 0.25 && theta == 0.0) {
                    EXPECT_GT(albedo, 0.98);
                }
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

// ---------------------------------------------------------------------------
// Measured BRDFs in the MERL format (issue 15, measured=FILE).

namespace {

// Writes `fn` (RGB in 1/sr at local (wi, wo)) into a MERL file, each cell at
// its centre in (√(θ_h/(π/2)), θ_d, φ_d), φ_h = 0, from the format's own
// definition (half vector and wi turned into the half vector's frame),
// independently of merl.cpp. Directions below the surface get the format's
// marker −1. `linearThetaH`: cells linear in θ_h (the wrong indexing).
template <class Fn>
std::string writeMerl(const std::string& path, Fn&& fn, bool linearThetaH = false) {
    std::vector<double> v(3 * kMerlCells);
    for (int ih = 0; ih < 90; ++ih) {
        const double uh = (ih + 0.5) / 90, th = linearThetaH ? uh * kPi / 2 : uh * uh * kPi / 2;
        for (int id = 0; id < 90; ++id) {
            const double td = (id + 0.5) / 90 * kPi / 2;
            for (int ip = 0; ip < 180; ++ip) {
                const double pd = (ip + 0.5) / 180 * kPi;
                // wi and wo in the half vector's frame, then that frame turned by θ_h about y.
                const double d[3] = {std::sin(td) * std::cos(pd), std::sin(td) * std::sin(pd), std::cos(td)};
                const double e[3] = {-d[0], -d[1], d[2]};
                const double c = std::cos(th), s = std::sin(th);
                const Vec3 wi{c * d[0] + s * d[2], d[1], -s * d[0] + c * d[2]}, wo{c * e[0] + s * e[2], e[1], -s * e[0] + c * e[2]};
                const std::size_t cell = (std::size_t(ih) * 90 + id) * 180 + ip;
                const bool above = wi[2] > 0 && wo[2] > 0;
                const RGB f = above ? fn(wi, wo) : RGB{0, 0, 0};
                for (int ch = 0; ch < 3; ++ch) v[ch * kMerlCells + cell] = above ? f[ch] / kMerlScale[ch] : -1.0;
            }
        }
    }
    std::ofstream out(path, std::ios::binary);
    const std::int32_t dims[3] = {90, 90, 180};
    out.write(reinterpret_cast<const char*>(dims), sizeof dims);
    out.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(double)));
    return path;
}

// S_c = Σ_k w_k[c] B_k, the BRDF's per-channel SH matrix.
std::vector<std::vector<double>> channelMatrices(const BrdfSpec& spec, const RGB& base, double metallic, double roughness,
                                                 int lmax) {
    const std::vector<BrdfLobe> lobes = brdfLobes(spec, roughness);
    const std::vector<RGB> w = brdfLobeWeights(spec, base, metallic);
    std::vector<std::vector<double>> S(3, std::vector<double>(std::size_t(shCount(lmax)) * shCount(lmax), 0.0));
    for (std::size_t k = 0; k < lobes.size(); ++k) {
        const std::vector<double> B = brdfMatrix(lobes[k], lmax);
        for (int c = 0; c < 3; ++c)
            for (std::size_t e = 0; e < B.size(); ++e) S[c][e] += w[k][c] * B[e];
    }
    return S;
}

// The fitted exit integrals u(v) = S y(v) of two matrices compared over
// views v from 0° to 85° off the normal (the fit's own domain: the matrices
// themselves are ill-conditioned outside the hemisphere, so entries of S
// are no measure): relative L2 over the views and every u_i.
double relativeDifference(const std::vector<double>& a, const std::vector<double>& b, int lmax) {
    const int n = shCount(lmax);
    std::vector<double> y(n), ua(n), ub(n);
    double d2 = 0, b2 = 0;
    for (int k = 0; k < 18; ++k)
        for (int p = 0; p < 4; ++p) {
            const double t = k * 5 * kPi / 180, ph = p * kPi / 2;
            evalSH(lmax, std::sin(t) * std::cos(ph), std::sin(t) * std::sin(ph), std::cos(t), y);
            lobeViewIntegrals(a, y, ua);
            lobeViewIntegrals(b, y, ub);
            for (int i = 0; i < n; ++i) d2 += (ua[i] - ub[i]) * (ua[i] - ub[i]), b2 += ub[i] * ub[i];
        }
    return std::sqrt(d2 / b2);
}

}  // namespace

// Rusinkiewicz's angles: wi = wo = n is (0, 0, ·); a mirror pair has θ_h = 0,
// θ_d the incidence angle; the cell of the largest angles is the last.
TEST(Merl, HalfDifferenceAnglesAndCells) {
    const auto a = halfDifferenceAngles({0, 0, 1}, {0, 0, 1});
    EXPECT_NEAR(a[0], 0, 1e-12);
    EXPECT_NEAR(a[1], 0, 1e-12);
    const double t = 0.7;
    const auto m = halfDifferenceAngles({std::sin(t), 0, std::cos(t)}, {-std::sin(t), 0, std::cos(t)});
    EXPECT_NEAR(m[0], 0, 1e-12);
    EXPECT_NEAR(m[1], t, 1e-12);
    EXPECT_EQ(merlCell(0, 0, 0), 0u);
    EXPECT_EQ(merlCell(kPi / 2, kPi / 2, kPi), kMerlCells - 1);
    // The √ on θ_h: θ_h = (π/2)/4 is cell 45 of 90, not 22.
    EXPECT_EQ(merlCell(kPi / 8 + 1e-9, 0, 0), 45u * 90 * 180);
}

// The glTF material's BRDF (white-ish rough metal: base (1, 0.8, 0.6),
// metallic 1, roughness 0.5) written into the MERL format bakes as the
// material does: the fitted exit integrals u_c(v) = S_c y(v) of the
// per-channel SH matrices agree within 2% over views 0°-85° (relative L2;
// measured 0.7-0.8%, the table's nearest-cell steps of 1° in θ_d and φ_d
// and 1/90 in √θ_h), and the exit integral toward 50° within 2%.
// Negative control: the same BRDF written with cells linear in θ_h (the
// format's √ left out) differs by more than 10%.
TEST(Merl, AnalyticBrdfInTheFormatBakesAsItself) {
    const std::string dir = test::tempDir("merl");
    const RGB base{1, 0.8, 0.6};
    const double metallic = 1, roughness = 0.5;
    const BrdfSpec material = parseBrdf("material");
    const std::vector<BrdfLobe> lobes = brdfLobes(material, roughness);
    const std::vector<RGB> weights = brdfLobeWeights(material, base, metallic);
    auto fn = [&](const Vec3& wi, const Vec3& wo) {  // brdfValue() without its allocations
        RGB f{0, 0, 0};
        for (std::size_t k = 0; k < lobes.size(); ++k) {
            const double v = lobes[k].eval(wi, wo);
            for (int c = 0; c < 3; ++c) f[c] += weights[k][c] * v;
        }
        return f;
    };
    BrdfSpec measured = parseBrdf("measured=" + writeMerl(dir + "/ggx.binary", fn));
    loadMeasuredBrdf(measured);
    EXPECT_EQ(brdfName(measured), "measured=" + dir + "/ggx.binary");
    const int lmax = 4;
    const auto want = channelMatrices(material, base, metallic, roughness, lmax);
    const auto got = channelMatrices(measured, {0.1, 0.2, 0.3}, 0.3, 0.9, lmax);  // factors ignored
    const Vec3 view{std::sin(50 * kPi / 180), 0, std::cos(50 * kPi / 180)};
    for (int c = 0; c < 3; ++c) {
        const double e = relativeDifference(got[c], want[c], lmax);
        std::printf("MERL-tabulated GGX, channel %d: |u - u_material| / |u_material| %.4f\n", c, e);
        EXPECT_LT(e, 0.02) << c;
        const std::vector<double> gm = lobeExitIntegrals(brdfLobes(measured, 0)[c], lmax, view);
        double gw = 0;
        for (std::size_t k = 0; k < lobes.size(); ++k) gw += weights[k][c] * lobeExitIntegrals(lobes[k], lmax, view)[0];
        EXPECT_NEAR(gm[0] / gw, 1.0, 0.02) << c;
    }
    BrdfSpec wrong = parseBrdf("measured=" + writeMerl(dir + "/linear.binary", fn, true));
    loadMeasuredBrdf(wrong);
    const auto bad = channelMatrices(wrong, base, 0, 0, lmax);
    const double linear = relativeDifference(bad[0], want[0], lmax);
    std::printf("the same written linear in theta_h: %.3f\n", linear);
    EXPECT_GT(linear, 0.1);
}

// Bad MERL files: one-line errors naming the file and the cause.
TEST(Merl, RefusesBadFiles) {
    const std::string dir = test::tempDir("merl-bad");
    auto expectError = [&](const std::string& path, const std::string& cause) {
        try {
            readMerl(path);
            FAIL() << path << ": no error";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(cause), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
            EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
        }
    };
    auto write = [&](const std::string& name, const std::vector<std::int32_t>& dims, std::size_t doubles, double fill) {
        std::ofstream out(dir + "/" + name, std::ios::binary);
        out.write(reinterpret_cast<const char*>(dims.data()), std::streamsize(dims.size() * 4));
        const std::vector<double> v(doubles, fill);
        out.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(double)));
        return dir + "/" + name;
    };
    expectError(dir + "/missing.binary", "cannot open");
    expectError(write("short.binary", {90, 90}, 0, 0), "shorter than its 12-byte header");
    expectError(write("dims.binary", {90, 90, 360}, 16, 1), "dimensions 90x90x360");
    expectError(write("cut.binary", {90, 90, 180}, 3 * kMerlCells - 1, 1), "truncated");
    expectError(write("long.binary", {90, 90, 180}, 3 * kMerlCells + 1, 1), "bytes after");
    expectError(write("nan.binary", {90, 90, 180}, 3 * kMerlCells, std::nan("")), "not finite");
    const MerlBrdf ok = readMerl(write("ones.binary", {90, 90, 180}, 3 * kMerlCells, 1500));
    EXPECT_DOUBLE_EQ(ok.eval(2, {0, 0, 1}, {0, 0, 1}), 1.66);  // the blue scale
    BrdfSpec spec = parseBrdf("measured=" + dir + "/nan.binary");
    EXPECT_THROW(loadMeasuredBrdf(spec), Error);
    EXPECT_THROW(parseBrdf("measured="), Error);
    EXPECT_THROW(brdfLobes(parseBrdf("measured=x.binary"), 0.5), Error);  // not read
}

// KHR_materials_ior / KHR_materials_specular: f0_d from the ior's closed
// form ((ior − 1)/(ior + 1))², times specularColorFactor (clamped to 1),
// times specularFactor. Round-off only.
TEST(Brdf, DielectricF0IsTheExtensionsFormula) {
    EXPECT_NEAR(dielectricF0({})[0], 0.04, 1e-15);  // ior 1.5: (0.5/2.5)²
    EXPECT_NEAR(dielectricF0({2.0, 1, {1, 1, 1}})[1], 1.0 / 9, 1e-15);  // (1/3)²
    EXPECT_NEAR(dielectricF0({1.0, 1, {1, 1, 1}})[2], 0.0, 1e-15);  // ior 1: no reflection
    EXPECT_NEAR(dielectricF0({0.0, 1, {1, 1, 1}})[0], 1.0, 1e-15);  // ior 0: f0 1 (the extension's specular-glossiness conversion)
    const RGB f = dielectricF0({1.5, 0.5, {2, 0.5, 30}});
    EXPECT_NEAR(f[0], 0.04 * 2 * 0.5, 1e-15);
    EXPECT_NEAR(f[1], 0.04 * 0.5 * 0.5, 1e-15);
    EXPECT_NEAR(f[2], 1.0 * 0.5, 1e-15);  // 0.04 · 30 clamped to 1, then × specularFactor
    EXPECT_FALSE(needsGrazingDiffuseLobe({}, 0.3));
    EXPECT_TRUE(needsGrazingDiffuseLobe({1.5, 0.5, {1, 1, 1}}, 0.3));
    EXPECT_FALSE(needsGrazingDiffuseLobe({1.5, 0.5, {1, 1, 1}}, 1.0));  // a metal's F90 is 1 whatever specularFactor
}

// The material BRDF with the extensions against the extension's
// "Implementation" written out here: F0 = lerp(f0_d, base, m), F90 =
// lerp(specularFactor, 1, m), F = F0 + (F90 − F0)(1 − |v·h|)^5,
// f = (1 − F) c_diff/π + F D V. Round-off only. Negative control: the
// extension-less BRDF (the default DielectricSpecular) differs from it by
// more than 5% somewhere for every such material.
TEST(Brdf, MaterialWithSpecularAndIorIsTheExtensionsFresnel) {
    std::mt19937_64 rng(7);
    const RGB base{0.9, 0.6, 0.1};
    const BrdfSpec material = parseBrdf("material");
    const DielectricSpecular exts[] = {{1.8, 0.6, {1, 0.5, 2}}, {1.5, 0.0, {1, 1, 1}}, {0.0, 1, {0.2, 0.7, 1}}, {2.4, 1, {1, 1, 1}}};
    for (const DielectricSpecular& d : exts)
        for (double metallic : {0.0, 0.4, 1.0}) {
            double worstDefault = 0;
            for (int k = 0; k < 60; ++k) {
                const Vec3 wi = unitAbove(rng), wo = unitAbove(rng), h = normalized(add(wi, wo));
                const double roughness = 0.5, alpha = roughness * roughness, a2 = alpha * alpha;
                const double D = a2 / (kPi * std::pow(h[2] * h[2] * (a2 - 1) + 1, 2));
                const double V = 0.5 / (wi[2] * std::sqrt(wo[2] * wo[2] * (1 - a2) + a2) +
                                        wo[2] * std::sqrt(wi[2] * wi[2] * (1 - a2) + a2));
                const double r = d.ior == 0 ? 1.0 : std::pow((d.ior - 1) / (d.ior + 1), 2);
                const RGB f = brdfValue(material, base, metallic, roughness, wi, wo, d);
                const RGB plain = brdfValue(material, base, metallic, roughness, wi, wo);
                for (int c = 0; c < 3; ++c) {
                    const double f0d = std::min(r * d.specularColor[c], 1.0) * d.specular;
                    const double F0 = f0d * (1 - metallic) + base[c] * metallic, F90 = d.specular * (1 - metallic) + metallic;
                    const double F = F0 + (F90 - F0) * std::pow(1 - std::abs(dot(wo, h)), 5);
                    const double expect = (1 - F) * base[c] * (1 - metallic) / kPi + F * D * V;
                    EXPECT_NEAR(f[c], expect, 1e-12 * std::max(1.0, expect));
                    worstDefault = std::max(worstDefault, std::abs(plain[c] - expect) / expect);
                }
            }
            if (metallic < 1) {
                EXPECT_GT(worstDefault, 0.05) << "ior " << d.ior << ", specular " << d.specular;
            }
        }
}

// specularFactor 0 on a dielectric leaves Lambert, f = base/π exactly
// (F0 = F90 = 0), and its lobes' SH matrices sum to Lambert's: the two
// diffuse lobes (1 − s)/π and s/π together are view-independent, so the
// least-squares fit holds them exactly. Tolerance: the lobe quadrature of
// s/π (128 × 128 nodes on a smooth integrand), 1e-9 of Y_00's entry.
TEST(Brdf, SpecularFactorZeroIsLambert) {
    std::mt19937_64 rng(8);
    const BrdfSpec material = parseBrdf("material");
    const DielectricSpecular none{1.5, 0.0, {1, 1, 1}};
    const RGB base{0.8, 0.5, 0.3};
    for (int k = 0; k < 40; ++k) {
        const Vec3 wi = unitAbove(rng), wo = unitAbove(rng);
        const RGB f = brdfValue(material, base, 0.0, 0.4, wi, wo, none);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(f[c], base[c] / kPi, 1e-15);
    }
    const int lmax = 3, n = shCount(lmax);
    const std::vector<BrdfLobe> lobes = brdfLobes(material, 0.4, none, 0.0);
    const std::vector<RGB> w = brdfLobeWeights(material, base, 0.0, none);
    ASSERT_EQ(lobes.size(), 4u);
    ASSERT_EQ(w.size(), 4u);
    const std::vector<double> L = brdfMatrix(brdfLobes(parseBrdf("lambert"), 0)[0], lmax);
    std::vector<double> S(std::size_t(n) * n, 0.0);
    for (std::size_t k = 0; k < lobes.size(); ++k) {
        const std::vector<double> B = brdfMatrix(lobes[k], lmax);
        for (std::size_t e = 0; e < S.size(); ++e) S[e] += w[k][0] / base[0] * B[e];
    }
    for (std::size_t e = 0; e < S.size(); ++e) EXPECT_NEAR(S[e], L[e], 1e-9 * std::abs(L[0])) << "entry " << e;
}

// Glossy --lmax auto's measure on a Lambertian material (specularFactor 0,
// f = base/π): h(ω) = base max(0, ω_z)/π for every view, zonal, so band l
// holds c_l² with c_l = 2π ∫₀¹ √((2l+1)/(4π)) P_l(μ) μ/π dμ, and all bands
// ∫ h² = 2/(3π) (per unit base²). Written out here with Legendre's
// recurrence and 64 Gauss nodes (exact: polynomials of degree ≤ 9).
// Tolerance: the library's quadrature of the two Fresnel-split diffuse
// lobes, 1e-9 relative. Then the choice: the smallest L with e(L) ≤ 5%.
TEST(Brdf, GlossyLmaxAutoLambertClosedForm) {
    const BrdfSpec material = parseBrdf("material");
    const DielectricSpecular none{1.5, 0.0, {1, 1, 1}};
    const RGB base{0.8, 0.5, 0.3};
    const int lmax = 8;
    const BrdfBandEnergy e = brdfBandEnergy(brdfLobes(material, 0.5, none, 0.0), brdfLobeWeights(material, base, 0.0, none), lmax);
    const double b2 = base[0] * base[0] + base[1] * base[1] + base[2] * base[2];
    std::vector<double> x, w;
    gaussLegendre(64, x, w);  // on (−1, 1)
    std::vector<double> expect(lmax + 1, 0.0);
    for (std::size_t k = 0; k < x.size(); ++k) {
        const double mu = 0.5 * (x[k] + 1), wk = 0.5 * w[k];
        double p0 = 1, p1 = mu;
        for (int l = 0; l <= lmax; ++l) {
            const double pl = l == 0 ? p0 : p1;
            expect[l] += wk * 2 * kPi * std::sqrt((2 * l + 1) / (4 * kPi)) * pl * mu / kPi;
            if (l >= 1) {
                const double next = ((2 * l + 1) * mu * p1 - l * p0) / (l + 1);
                p0 = p1, p1 = next;
            }
        }
    }
    ASSERT_EQ(e.bands.size(), std::size_t(lmax + 1));
    EXPECT_NEAR(e.total, b2 * 2 / (3 * kPi), 1e-9 * e.total);
    double kept = 0, total = 2 / (3 * kPi);
    for (int l = 0; l <= lmax; ++l) {
        EXPECT_NEAR(e.bands[l], b2 * expect[l] * expect[l], 1e-9 * e.total) << "band " << l;
        kept += expect[l] * expect[l];
        std::printf("lambert e(%d) = %.4f\n", l, std::sqrt(std::max(0.0, 1 - kept / total)));
    }
    const GlossyLmaxChoice c = chooseGlossyLmax(e, 0.05);
    ASSERT_TRUE(c.met);
    ASSERT_EQ(c.tried.size(), std::size_t(c.lmax + 1));
    EXPECT_LE(c.error, 0.05);
    EXPECT_GT(c.tried[c.lmax - 1], 0.05);
    const GlossyLmaxChoice strict = chooseGlossyLmax(e, 1e-6);  // no lmax ≤ 8 holds a clamped cosine to 1e-6
    EXPECT_FALSE(strict.met);
    EXPECT_EQ(strict.lmax, lmax);
}

// The measure on a rough GGX metal against an independent brute force:
// views by the midpoint rule in cos θ_v (24 cells), each view's exit
// integrals by bruteForce() (midpoint in (cos θ, φ), 160 × 640 cells) and
// its ∫ h² by the same cells. Tolerance 2e-3 on e(L): the two view rules
// and the midpoint rule's error on the lobe (roughness 0.8: α = 0.64, a
// smooth lobe). Sharper lobes keep more bands: e(4) grows as roughness falls.
TEST(Brdf, GlossyLmaxAutoGgxAgainstBruteForce) {
    const BrdfSpec material = parseBrdf("material");
    const int lmax = 4, n = shCount(lmax), nv = 24, nz = 160;
    const std::vector<BrdfLobe> lobes = brdfLobes(material, 0.8);
    const std::vector<RGB> weights = brdfLobeWeights(material, {1, 1, 1}, 1.0);
    const BrdfBandEnergy e = brdfBandEnergy(lobes, weights, lmax);
    std::vector<double> bands(lmax + 1, 0.0);
    double total = 0;
    for (int a = 0; a < nv; ++a) {
        const double mu = (a + 0.5) / nv;
        const Vec3 wo{std::sqrt(1 - mu * mu), 0, mu};
        std::vector<double> g(n, 0.0);
        for (std::size_t k = 0; k < lobes.size(); ++k) {
            const std::vector<double> gk = bruteForce(lobes[k], wo, lmax, nz);
            for (int i = 0; i < n; ++i) g[i] += weights[k][0] * gk[i];
        }
        for (int l = 0; l <= lmax; ++l)
            for (int i = l * l; i < (l + 1) * (l + 1); ++i) bands[l] += 3 * g[i] * g[i] / nv;  // three equal channels
        double h2 = 0;
        for (int zc = 0; zc < nz; ++zc) {
            const double z = (zc + 0.5) / nz, s = std::sqrt(1 - z * z);
            for (int b = 0; b < 4 * nz; ++b) {
                const double p = 2 * kPi * (b + 0.5) / (4 * nz);
                const Vec3 wi{s * std::cos(p), s * std::sin(p), z};
                double h = 0;
                for (std::size_t k = 0; k < lobes.size(); ++k) h += weights[k][0] * lobes[k].eval(wi, wo) * z;
                h2 += h * h;
            }
        }
        total += 3 * h2 * (1.0 / nz) * (2 * kPi / (4 * nz)) / nv;
    }
    const GlossyLmaxChoice lib = chooseGlossyLmax(e, 0), ref = chooseGlossyLmax({bands, total}, 0);
    ASSERT_EQ(lib.tried.size(), ref.tried.size());
    for (int l = 0; l <= lmax; ++l) {
        std::printf("roughness 0.8 metal: e(%d) = %.4f (brute force %.4f)\n", l, lib.tried[l], ref.tried[l]);
        EXPECT_NEAR(lib.tried[l], ref.tried[l], 2e-3) << "lmax " << l;
    }
    double previous = 0;
    for (double roughness : {0.9, 0.6, 0.4, 0.25}) {
        const double e4 = chooseGlossyLmax(brdfBandEnergy(brdfLobes(material, roughness), weights, lmax), 0).tried[lmax];
        std::printf("metal, roughness %.2f: e(4) = %.4f\n", roughness, e4);
        EXPECT_GT(e4, previous);
        previous = e4;
    }
}

// ---------------------------------------------------------------------------
// KHR_materials_anisotropy (brdf.h): the anisotropic GGX lobe.

namespace {

// The material's (1 − s) D V lobe with anisotropy `strength` (the first GGX lobe).
BrdfLobe anisotropicGgx(double roughness, double strength) {
    for (const BrdfLobe& lobe : anisotropicLobes(brdfLobes(parseBrdf("material"), roughness), {strength, 0}))
        if (lobe.shape == LobeShape::Ggx) return lobe;
    return {};
}

Vec3 viewAt(double theta, double phi) {
    return {std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
}

}  // namespace

// α_t = mix(α, 1, strength²), α_b = α; strength 0 (or roughness 1, α_t = α)
// is the isotropic lobe. D integrates to 1 against (n·h) (midpoint rule in
// (cos θ_h, φ_h), 2000 × 2000 cells: D's narrowest width in cos θ_h is
// α_b²/2 ≈ 0.03, 60 cells, so 1e-4); at α_t = α_b the extension's D and V
// are ggxD and smithVisibility (1e-12: the same value by other round-off;
// V below its clamp at these angles).
TEST(Anisotropy, LobeIsTheExtensionsFormula) {
    const BrdfLobe a = anisotropicGgx(0.5, 0.5);
    EXPECT_TRUE(a.anisotropic());
    EXPECT_DOUBLE_EQ(a.alpha, 0.25);
    EXPECT_DOUBLE_EQ(a.alphaT, 0.25 * 0.75 + 0.25);
    EXPECT_FALSE(anisotropicGgx(0.25, 0).anisotropic());
    EXPECT_FALSE(anisotropicGgx(1.0, 0.7).anisotropic());
    const int N = 2000;
    double sum = 0;
    for (int i = 0; i < N; ++i)
        for (int j = 0; j < N; ++j) {
            const double z = (i + 0.5) / N, s = std::sqrt(1 - z * z), p = 2 * kPi * (j + 0.5) / N;
            sum += ggxAnisotropicD(a.alphaT, a.alpha, {s * std::cos(p), s * std::sin(p), z}) * z;
        }
    EXPECT_NEAR(sum * (1.0 / N) * (2 * kPi / N), 1.0, 1e-4);
    for (double th : {0.2, 0.9}) {
        const Vec3 h = viewAt(th, 0.7), wi = viewAt(th * 0.8, 2.0), wo = viewAt(0.5, -1.0);
        EXPECT_NEAR(ggxAnisotropicD(0.3, 0.3, h), ggxD(0.3, h[2]), 1e-12 * ggxD(0.3, h[2]));
        EXPECT_NEAR(smithVisibilityAnisotropic(0.3, 0.3, wi, wo), smithVisibility(0.3, wi[2], wo[2]), 1e-12);
    }
    // Elongated along x: the same tilt of h costs less along x than along y.
    const Vec3 hx = viewAt(0.3, 0), hy = viewAt(0.3, kPi / 2);
    EXPECT_GT(ggxAnisotropicD(a.alphaT, a.alpha, hx), 2 * ggxAnisotropicD(a.alphaT, a.alpha, hy));  // 2.85 here
}

// The lobe quadrature (stretched cosine half vectors) against the
// independent midpoint rule (bruteForce, 300 × 1200 cells: α_b = 0.25 is
// ~10 cells wide in cos θ) at views off the lobe's axes, roughness 0.5 and
// strength 0.5; bound 3e-3 of the albedo as for the isotropic lobes. Negative control: the isotropic
// lobe of the same α in place of the anisotropic one is off by more than
// 10× that bound.
TEST(Anisotropy, ExitIntegralsMatchBruteForce) {
    const int lmax = 4;
    double worst = 0, control = 0;
    for (double roughness : {0.5})
        for (const auto& [theta, phi] : {std::pair{0.3, 0.7}, {1.1, 2.3}, {0.8, -1.9}}) {
            const Vec3 wo = viewAt(theta, phi);
            const BrdfLobe lobe = anisotropicGgx(roughness, 0.5);
            BrdfLobe iso = lobe;
            iso.alphaT = 0;
            const std::vector<double> g = lobeExitIntegrals(lobe, lmax, wo), gi = lobeExitIntegrals(iso, lmax, wo);
            const std::vector<double> ref = bruteForce(lobe, wo, lmax, 300);
            const double scale = std::max(std::abs(ref[0]) / kY00, 0.01) * kY00;
            double c = 0;
            for (std::size_t i = 0; i < g.size(); ++i) {
                EXPECT_NEAR(g[i], ref[i], 3e-3 * scale) << "roughness " << roughness << " theta " << theta << " i " << i;
                worst = std::max(worst, std::abs(g[i] - ref[i]) / scale);
                c = std::max(c, std::abs(gi[i] - ref[i]) / scale);
            }
            EXPECT_GT(c, 3e-2) << "isotropic lobe passes for the anisotropic one: roughness " << roughness << " theta " << theta;
            control = std::max(control, c);
        }
    std::printf("anisotropic lobe quadrature vs the midpoint grid: worst %.2e of the albedo "
                "(isotropic lobe in its place: %.2e)\n", worst, control);
}

// The full-azimuth fit reproduces the exit integrals at views off its nodes
// (every azimuth quadrant): the l ≤ 2 rows, lmax 4, roughness 0.5 and
// strength 0.5, bound 2% of g_0 (measured below; the isotropic fit at
// lmax 6 reaches 1% at roughness 0.6). Negative control: the isotropic
// lobe's matrix (brdfMatrix's azimuth shortcut, same α) in its place fails.
TEST(Anisotropy, FullAzimuthFitReproducesTheExitIntegrals) {
    const int lmax = 4, n = shCount(lmax);
    const BrdfLobe lobe = anisotropicGgx(0.5, 0.5);
    BrdfLobe iso = lobe;
    iso.alphaT = 0;
    const std::vector<double> B = brdfMatrix(lobe, lmax), Bi = brdfMatrix(iso, lmax);
    auto worst = [&](const std::vector<double>& M) {
        double err = 0;
        for (double theta : {0.13, 0.71, 1.17})
            for (double phi : {0.4, 1.9, 2.9, 4.4}) {
                const Vec3 v = viewAt(theta, phi);
                const std::vector<double> g = lobeExitIntegrals(lobe, lmax, v), y = evalSH(lmax, v[0], v[1], v[2]);
                for (int i = 0; i < shCount(2); ++i) {
                    double fit = 0;
                    for (int j = 0; j < n; ++j) fit += M[i * n + j] * y[j];
                    err = std::max(err, std::abs(fit - g[i]) / std::abs(g[0]));
                }
            }
        return err;
    };
    const double e = worst(B), ei = worst(Bi);
    int nonzero = 0;
    for (double x : B) nonzero += std::abs(x) > 1e-12 * std::abs(B[0]);
    std::printf("anisotropic view fit (roughness 0.5, strength 0.5, lmax 4): worst |fit - g_i| / g_0 over l <= 2: %.2e "
                "(isotropic matrix: %.2e); %d of %d entries nonzero\n", e, ei, nonzero, n * n);
    EXPECT_LT(e, 0.02);
    EXPECT_GT(ei, 0.02);
}
