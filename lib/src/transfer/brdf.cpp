#include "shbake/transfer/brdf.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/format.h"
#include "shbake/core/error.h"
#include "shbake/core/sampling.h"
#include "shbake/core/sh.h"
#include "shbake/mesh/tangent_frame.h"

namespace shbake {

namespace {

constexpr double kPi = std::numbers::pi;

// Composite Gauss–Legendre on (0, 1): `panels` equal panels of 8 nodes, so
// a lobe's sharp but smooth integrand (in the lobe's own variables) is
// resolved without a node count tied to its width.
void compositeGauss(int panels, std::vector<double>& x, std::vector<double>& w) {
    std::vector<double> gx, gw;
    gaussLegendre(8, gx, gw);
    x.clear(), w.clear();
    for (int p = 0; p < panels; ++p)
        for (std::size_t k = 0; k < gx.size(); ++k) {
            x.push_back((p + 0.5 + 0.5 * gx[k]) / panels);
            w.push_back(0.5 * gw[k] / panels);
        }
}

constexpr int kLobePanels = 16;    // × 8 nodes in the lobe's polar variable
constexpr int kLobeAzimuths = 128;  // midpoint nodes in its azimuth
constexpr int kViewPanels = 6;     // × 8 nodes in cos θ_v for the fit
constexpr int kAnisotropicViewPanels = 3;       // × 8 nodes in cos θ_v, anisotropic fit
constexpr int kAnisotropicAzimuthsPerBand = 2;  // × lmax + 2 nodes in φ_v, anisotropic fit

Vec3 reflectZ(const Vec3& v) { return {-v[0], -v[1], v[2]}; }

double fresnelFactor(LobeFresnel fresnel, const Vec3& wi, const Vec3& wo) {
    if (fresnel == LobeFresnel::None) return 1.0;
    const Vec3 h = normalized(add(wi, wo));
    const double s = schlickWeight(dot(wo, h));
    return fresnel == LobeFresnel::Schlick ? s : 1.0 - s;
}

// The quadrature of ∫ φ(ω) f(ω, wo) max(0, ω_z) dω: calls fn(ω, weight) per
// node with weight = (rule weight) · f · ω_z / pdf(ω), pdf the density the
// nodes follow.
template <class Fn>
void lobeQuadrature(const BrdfLobe& lobe, const Vec3& wo, Fn&& fn) {
    if (!(wo[2] > 0)) return;
    std::vector<double> xs, ws;
    compositeGauss(kLobePanels, xs, ws);
    const int M = kLobeAzimuths;
    // The frame of the lobe's axis: n (diffuse, GGX half vectors) or r (Phong).
    const Vec3 axis = lobe.shape == LobeShape::Phong ? reflectZ(wo) : Vec3{0, 0, 1};
    std::array<double, 3> t, b;
    orthonormalBasis(axis, t, b);
    for (std::size_t a = 0; a < xs.size(); ++a) {
        const double u = xs[a];
        for (int j = 0; j < M; ++j) {
            const double phi = 2 * kPi * (j + 0.5) / M, w = ws[a] / M;
            const double c = std::cos(phi), s = std::sin(phi);
            if (lobe.shape == LobeShape::Diffuse) {
                // Uniform in cos θ = u (pdf 1/(2π)): the basis is a
                // polynomial in u there, so Lambert's integrals are exact.
                const double ct = u, st = std::sqrt(std::max(0.0, 1 - u * u));
                const Vec3 wi{st * c, st * s, ct};
                fn(wi, w * lobe.eval(wi, wo) * ct * 2 * kPi);
            } else if (lobe.shape == LobeShape::Phong) {
                // About r with pdf (S+1)/(2π) cos^S α: cos α = u^(1/(S+1)).
                const double S = lobe.exponent, ca = std::pow(u, 1 / (S + 1)), sa = std::sqrt(std::max(0.0, 1 - ca * ca));
                Vec3 wi;
                for (int k = 0; k < 3; ++k) wi[k] = sa * c * t[k] + sa * s * b[k] + ca * axis[k];
                if (!(wi[2] > 0)) continue;
                const double pdf = (S + 1) / (2 * kPi) * std::pow(ca, S);
                if (!(pdf > 0)) continue;
                fn(wi, w * lobe.eval(wi, wo) * wi[2] / pdf);
            } else if (lobe.shape == LobeShape::Measured) {
                // Half vectors with θ_h = (π/2) u² and φ_h = φ (the table's
                // cells are equal steps of u): pdf_h = 1 / (2π · π u · sin θ_h),
                // and ω = 2 (wo·h) h − wo has pdf pdf_h / (4 wo·h).
                const double th = kPi / 2 * u * u, sh = std::sin(th), ch = std::cos(th);
                const Vec3 h{sh * c, sh * s, ch};
                const double vh = dot(wo, h);
                if (!(vh > 0) || !(sh > 0)) continue;
                const Vec3 wi = sub(scale(h, 2 * vh), wo);
                if (!(wi[2] > 0)) continue;
                const double pdf = 1 / (2 * kPi * kPi * u * sh) / (4 * vh);
                fn(wi, w * lobe.eval(wi, wo) * wi[2] / pdf);
            } else if (lobe.anisotropic()) {
                // Cosine-distributed h' (cos²θ' = 1 − u) stretched to
                // h ∝ (α_t h'_x, α_b h'_y, h'_z): pdf D(h) (n·h) (GGX is the
                // stretched α = 1 lobe); ω as below.
                const double ct = std::sqrt(1 - u), st = std::sqrt(u);
                const Vec3 h = normalized(Vec3{lobe.alphaT * st * c, lobe.alpha * st * s, ct});
                const double vh = dot(wo, h);
                if (!(vh > 0) || !(h[2] > 0)) continue;
                const Vec3 wi = sub(scale(h, 2 * vh), wo);
                if (!(wi[2] > 0)) continue;
                const double pdf = ggxAnisotropicD(lobe.alphaT, lobe.alpha, h) * h[2] / (4 * vh);
                if (!(pdf > 0)) continue;
                fn(wi, w * lobe.eval(wi, wo) * wi[2] / pdf);
            } else {
                // GGX half vectors with pdf D(h) (n·h): cos²θ_h = (1 − u) / (1 + (α² − 1) u);
                // ω = 2 (wo·h) h − wo has pdf D (n·h) / (4 wo·h).
                const double a2 = lobe.alpha * lobe.alpha;
                const double c2 = (1 - u) / (1 + (a2 - 1) * u), ch = std::sqrt(c2), sh = std::sqrt(std::max(0.0, 1 - c2));
                const Vec3 h{sh * c, sh * s, ch};
                const double vh = dot(wo, h);
                if (!(vh > 0) || !(ch > 0)) continue;
                const Vec3 wi = sub(scale(h, 2 * vh), wo);
                if (!(wi[2] > 0)) continue;
                const double pdf = ggxD(lobe.alpha, ch) * ch / (4 * vh);
                if (!(pdf > 0)) continue;
                fn(wi, w * lobe.eval(wi, wo) * wi[2] / pdf);
            }
        }
    }
}

// Solves A X = B for SPD A (n × n, row-major) and `cols` right-hand sides
// (B row-major n × cols), by Cholesky, in place in B.
void choleskySolve(std::vector<double> A, int n, std::vector<double>& B, int cols) {
    for (int j = 0; j < n; ++j) {
        double d = A[j * n + j];
        for (int k = 0; k < j; ++k) d -= A[j * n + k] * A[j * n + k];
        if (!(d > 0)) throw Error("", "the least-squares fit of the BRDF is singular");
        d = std::sqrt(d);
        A[j * n + j] = d;
        for (int i = j + 1; i < n; ++i) {
            double s = A[i * n + j];
            for (int k = 0; k < j; ++k) s -= A[i * n + k] * A[j * n + k];
            A[i * n + j] = s / d;
        }
    }
    for (int c = 0; c < cols; ++c) {
        for (int i = 0; i < n; ++i) {
            double s = B[i * cols + c];
            for (int k = 0; k < i; ++k) s -= A[i * n + k] * B[k * cols + c];
            B[i * cols + c] = s / A[i * n + i];
        }
        for (int i = n - 1; i >= 0; --i) {
            double s = B[i * cols + c];
            for (int k = i + 1; k < n; ++k) s -= A[k * n + i] * B[k * cols + c];
            B[i * cols + c] = s / A[i * n + i];
        }
    }
}

}  // namespace

double ggxD(double alpha, double cosH) {
    if (!(cosH > 0)) return 0;
    const double a2 = alpha * alpha, d = cosH * cosH * (a2 - 1) + 1;
    return a2 / (kPi * d * d);
}

double smithVisibility(double alpha, double cosI, double cosO) {
    if (!(cosI > 0) || !(cosO > 0)) return 0;
    const double a2 = alpha * alpha;
    const double gv = cosI * std::sqrt(cosO * cosO * (1 - a2) + a2), gl = cosO * std::sqrt(cosI * cosI * (1 - a2) + a2);
    return 0.5 / (gv + gl);
}

double schlickWeight(double cosVH) {
    const double x = 1 - std::min(1.0, std::abs(cosVH));
    const double x2 = x * x;
    return x2 * x2 * x;
}

BrdfSpec parseBrdf(std::string_view text) {
    if (text == "lambert") return {BrdfModel::Lambert, 0};
    if (text == "material") return {BrdfModel::Material, 0};
    if (text.starts_with("phong=")) {
        const std::string_view num = text.substr(6);
        double s = 0;
        const auto [end, ec] = std::from_chars(num.data(), num.data() + num.size(), s);
        if (ec != std::errc() || end != num.data() + num.size() || num.empty())
            throw Error("", "--brdf phong=S: '" + std::string(num) + "' is not a number");
        if (!(s >= 0 && s <= kMaxPhongExponent))
            throw Error("", "--brdf phong=S: the exponent " + std::string(num) + " is outside 0..10000");
        return {BrdfModel::Phong, s};
    }
    if (text.starts_with("measured=")) {
        if (text.size() == 9) throw Error("", "--brdf measured=FILE: no file");
        BrdfSpec spec{BrdfModel::Measured, 0};
        spec.file = std::string(text.substr(9));
        return spec;
    }
    throw Error("", "--brdf: '" + std::string(text) + "' is not lambert, phong=S, material or measured=FILE");
}

void loadMeasuredBrdf(BrdfSpec& spec) {
    if (spec.model == BrdfModel::Measured && !spec.measured) spec.measured = std::make_shared<const MerlBrdf>(readMerl(spec.file));
}

std::string brdfName(const BrdfSpec& spec) {
    switch (spec.model) {
        case BrdfModel::Lambert: return "lambert";
        case BrdfModel::Material: return "material";
        case BrdfModel::Phong: return formatNumber("phong=%.17g", spec.exponent);
        case BrdfModel::Measured: return "measured=" + spec.file;
    }
    return "?";
}

double BrdfLobe::eval(const Vec3& wi, const Vec3& wo) const {
    if (!(wi[2] > 0) || !(wo[2] > 0)) return 0;
    double f = 0;
    switch (shape) {
        case LobeShape::Diffuse: f = 1 / kPi; break;
        case LobeShape::Phong: {
            const double c = dot(reflectZ(wo), wi);
            f = c > 0 ? (exponent + 2) / (2 * kPi) * std::pow(c, exponent) : 0.0;
            break;
        }
        case LobeShape::Ggx: {
            const Vec3 h = normalized(add(wi, wo));
            f = anisotropic() ? ggxAnisotropicD(alphaT, alpha, h) * smithVisibilityAnisotropic(alphaT, alpha, wi, wo)
                              : ggxD(alpha, h[2]) * smithVisibility(alpha, wi[2], wo[2]);
            break;
        }
        case LobeShape::Measured: f = measured->eval(channel, wi, wo); break;
    }
    return f * fresnelFactor(fresnel, wi, wo);
}

std::string BrdfLobe::describe() const {
    const std::string fres = fresnel == LobeFresnel::None ? "" : fresnel == LobeFresnel::Schlick ? " * s" : " * (1 - s)";
    switch (shape) {
        case LobeShape::Diffuse: return "1/pi" + fres;
        case LobeShape::Phong: return "(S+2)/(2 pi) max(0, r.wi)^S" + fres + formatNumber(", S = %.17g", exponent);
        case LobeShape::Ggx:
            if (anisotropic())
                return "D_GGX_anisotropic(h) V_GGX_anisotropic(wi, wo)" + fres +
                       formatNumber(", alpha_t = %.9g", alphaT) + formatNumber(", alpha_b = %.9g", alpha);
            return "D_GGX(h) V_Smith(wi, wo)" + fres + formatNumber(", alpha = %.9g", alpha);
        case LobeShape::Measured:
            return std::string("MERL table, channel ") + "RGB"[channel] + " (nearest cell of (theta_h, theta_d, phi_d))";
    }
    return "?";
}

DielectricSpecular dielectricSpecular(const ScenePrimitive& prim) {
    return {prim.ior, prim.specularFactor, {prim.specularColorFactor[0], prim.specularColorFactor[1], prim.specularColorFactor[2]}};
}

void writeDielectricSpecular(nlohmann::json& brdf, const DielectricSpecular& d) {
    brdf["ior"] = d.ior;
    brdf["specularFactor"] = d.specular;
    brdf["specularColorFactor"] = {d.specularColor[0], d.specularColor[1], d.specularColor[2]};
}

DielectricSpecular dielectricSpecularOf(const nlohmann::json& brdf, const DielectricSpecular& fallback) {
    DielectricSpecular d = fallback;
    if (const auto i = brdf.find("ior"); i != brdf.end() && i->is_number()) d.ior = i->get<double>();
    if (const auto f = brdf.find("specularFactor"); f != brdf.end() && f->is_number()) d.specular = f->get<double>();
    if (const auto c = brdf.find("specularColorFactor"); c != brdf.end() && c->is_array() && c->size() == 3 &&
                                                        (*c)[0].is_number() && (*c)[1].is_number() && (*c)[2].is_number())
        for (int k = 0; k < 3; ++k) d.specularColor[k] = (*c)[k].get<double>();
    return d;
}

RGB dielectricF0(const DielectricSpecular& d) {
    const double r = (d.ior - 1) / (d.ior + 1), f = r * r;  // ior 0: f = 1
    RGB f0;
    for (int c = 0; c < 3; ++c) f0[c] = std::min(f * d.specularColor[c], 1.0) * std::clamp(d.specular, 0.0, 1.0);
    return f0;
}

bool needsGrazingDiffuseLobe(const DielectricSpecular& d, double metallic) {
    return std::clamp(metallic, 0.0, 1.0) < 1 && std::clamp(d.specular, 0.0, 1.0) < 1;
}

std::vector<BrdfLobe> brdfLobes(const BrdfSpec& spec, double roughness, const DielectricSpecular& d, double metallic) {
    switch (spec.model) {
        case BrdfModel::Lambert: return {BrdfLobe{LobeShape::Diffuse, LobeFresnel::None, 0, 0}};
        case BrdfModel::Phong: return {BrdfLobe{LobeShape::Phong, LobeFresnel::None, spec.exponent, 0}};
        case BrdfModel::Material: {
            const double r = std::clamp(roughness, 0.0, 1.0), alpha = std::max(kMinAlpha, r * r);
            std::vector<BrdfLobe> lobes{BrdfLobe{LobeShape::Diffuse, LobeFresnel::OneMinusSchlick, 0, 0},
                                        BrdfLobe{LobeShape::Ggx, LobeFresnel::OneMinusSchlick, 0, alpha},
                                        BrdfLobe{LobeShape::Ggx, LobeFresnel::Schlick, 0, alpha}};
            if (needsGrazingDiffuseLobe(d, metallic)) lobes.push_back({LobeShape::Diffuse, LobeFresnel::Schlick, 0, 0});
            return lobes;
        }
        case BrdfModel::Measured: {
            if (!spec.measured) throw Error(spec.file, "the measured BRDF has not been read");
            std::vector<BrdfLobe> lobes;
            for (int c = 0; c < 3; ++c) lobes.push_back({LobeShape::Measured, LobeFresnel::None, 0, 0, c, spec.measured});
            return lobes;
        }
    }
    return {};
}

std::vector<RGB> brdfLobeWeights(const BrdfSpec& spec, const RGB& base, double metallic, const DielectricSpecular& d) {
    const double m = std::clamp(metallic, 0.0, 1.0);
    switch (spec.model) {
        case BrdfModel::Lambert: return {RGB{base[0] * (1 - m), base[1] * (1 - m), base[2] * (1 - m)}};
        case BrdfModel::Phong: return {base};
        case BrdfModel::Material: {
            // F0 = lerp(f0_d, base, m), F90 = lerp(f90_d, 1, m) (header comment).
            const RGB f0d = dielectricF0(d);
            const double f90 = std::clamp(d.specular, 0.0, 1.0) * (1 - m) + m;
            RGB diffuse, f0, grazing;
            for (int c = 0; c < 3; ++c) {
                f0[c] = f0d[c] * (1 - m) + base[c] * m;
                diffuse[c] = base[c] * (1 - m) * (1 - f0[c]);
                grazing[c] = base[c] * (1 - m) * (1 - f90);
            }
            std::vector<RGB> w{diffuse, f0, RGB{f90, f90, f90}};
            if (needsGrazingDiffuseLobe(d, m)) w.push_back(grazing);
            return w;
        }
        case BrdfModel::Measured: return {RGB{1, 0, 0}, RGB{0, 1, 0}, RGB{0, 0, 1}};
    }
    return {};
}

RGB brdfValue(const BrdfSpec& spec, const RGB& baseColor, double metallic, double roughness, const Vec3& wi,
              const Vec3& wo, const DielectricSpecular& d) {
    const std::vector<BrdfLobe> lobes = brdfLobes(spec, roughness, d, metallic);
    const std::vector<RGB> weights = brdfLobeWeights(spec, baseColor, metallic, d);
    RGB f{0, 0, 0};
    for (std::size_t k = 0; k < lobes.size(); ++k) {
        const double v = lobes[k].eval(wi, wo);
        for (int c = 0; c < 3; ++c) f[c] += weights[k][c] * v;
    }
    return f;
}

std::vector<double> lobeExitIntegrals(const BrdfLobe& lobe, int lmax, const Vec3& wo) {
    const int n = shCount(lmax);
    std::vector<double> g(n, 0.0), y(n);
    lobeQuadrature(lobe, wo, [&](const Vec3& wi, double weight) {
        if (weight == 0) return;
        evalSH(lmax, wi[0], wi[1], wi[2], y);
        for (int i = 0; i < n; ++i) g[i] += weight * y[i];
    });
    return g;
}

BrdfBandEnergy brdfBandEnergy(const std::vector<BrdfLobe>& lobes, const std::vector<RGB>& weights, int lmax) {
    if (lmax < 0 || lmax > kMaxLmax) throw Error("", "lmax " + std::to_string(lmax) + " is out of range");
    if (weights.size() != lobes.size()) throw Error("", "a BRDF with " + std::to_string(lobes.size()) + " lobes and " +
                                                            std::to_string(weights.size()) + " weights");
    const int n = shCount(lmax);
    constexpr int kBandEnergyViewPanels = 2;  // × 8 nodes in cos θ_v
    std::vector<double> mus, wmu, y(n);
    compositeGauss(kBandEnergyViewPanels, mus, wmu);
    BrdfBandEnergy e;
    e.bands.assign(lmax + 1, 0.0);
    for (std::size_t a = 0; a < mus.size(); ++a) {
        const Vec3 wo{std::sqrt(std::max(0.0, 1 - mus[a] * mus[a])), 0, mus[a]};
        std::vector<std::array<double, 3>> g(n, {0, 0, 0});
        double total = 0;
        for (std::size_t k = 0; k < lobes.size(); ++k)
            lobeQuadrature(lobes[k], wo, [&](const Vec3& wi, double weight) {
                if (weight == 0) return;
                evalSH(lmax, wi[0], wi[1], wi[2], y);
                std::array<double, 3> h{0, 0, 0};  // h_c(wi) = Σ_k' w_k'[c] f_k'(wi, wo) wi_z
                for (std::size_t q = 0; q < lobes.size(); ++q) {
                    const double f = lobes[q].eval(wi, wo) * wi[2];
                    for (int c = 0; c < 3; ++c) h[c] += weights[q][c] * f;
                }
                for (int c = 0; c < 3; ++c) {
                    const double wk = weights[k][c] * weight;
                    for (int i = 0; i < n; ++i) g[i][c] += wk * y[i];
                    total += wk * h[c];
                }
            });
        for (int l = 0; l <= lmax; ++l)
            for (int i = l * l; i < (l + 1) * (l + 1); ++i)
                for (int c = 0; c < 3; ++c) e.bands[l] += wmu[a] * g[i][c] * g[i][c];
        e.total += wmu[a] * total;
    }
    return e;
}

GlossyLmaxChoice chooseGlossyLmax(const BrdfBandEnergy& energy, double tolerance) {
    GlossyLmaxChoice c;
    double kept = 0;
    for (std::size_t l = 0; l < energy.bands.size(); ++l) {
        kept += energy.bands[l];
        c.lmax = int(l);
        c.error = energy.total > 0 ? std::sqrt(std::max(0.0, 1 - kept / energy.total)) : 0.0;
        c.tried.push_back(c.error);
        if (c.error <= tolerance) return c;
    }
    c.met = false;
    return c;
}

std::vector<double> brdfMatrix(const BrdfLobe& lobe, int lmax) {
    if (lobe.anisotropic()) return anisotropicBrdfMatrix(lobe, lmax);
    if (lmax < 0 || lmax > kMaxLmax) throw Error("", "lmax " + std::to_string(lmax) + " is out of range");
    const int n = shCount(lmax), nphi = 2 * lmax + 2;
    std::vector<double> mus, wmu;
    compositeGauss(kViewPanels, mus, wmu);
    // Normal equations of min ∫_{views} Σ_i (g_i(v) − Σ_j B_ij Y_j(v))² dv:
    // G_jj' = ∫ Y_j Y_j' dv, R_j'i = ∫ g_i Y_j' dv; then Bᵀ = G⁻¹ R.
    std::vector<double> G(std::size_t(n) * n, 0.0), R(std::size_t(n) * n, 0.0), y(n), gr(n);
    for (std::size_t a = 0; a < mus.size(); ++a) {
        const double mu = mus[a], st = std::sqrt(std::max(0.0, 1 - mu * mu));
        // The lobe is isotropic: g at azimuth β follows from g at β = 0 by
        // turning (l, ±m) pairs: g_{l,m}(R_β v) = cos(mβ) g_{l,m} − sin(mβ) g_{l,−m},
        // g_{l,−m}(R_β v) = cos(mβ) g_{l,−m} + sin(mβ) g_{l,m} (m > 0).
        const std::vector<double> g0 = lobeExitIntegrals(lobe, lmax, Vec3{st, 0, mu});
        for (int p = 0; p < nphi; ++p) {
            const double beta = 2 * kPi * (p + 0.5) / nphi, w = wmu[a] * 2 * kPi / nphi;
            for (int l = 0; l <= lmax; ++l) {
                gr[shIndex(l, 0)] = g0[shIndex(l, 0)];
                for (int m = 1; m <= l; ++m) {
                    const double c = std::cos(m * beta), s = std::sin(m * beta);
                    const double gp = g0[shIndex(l, m)], gm = g0[shIndex(l, -m)];
                    gr[shIndex(l, m)] = c * gp - s * gm;
                    gr[shIndex(l, -m)] = c * gm + s * gp;
                }
            }
            evalSH(lmax, st * std::cos(beta), st * std::sin(beta), mu, y);
            for (int j = 0; j < n; ++j) {
                const double wy = w * y[j];
                for (int k = 0; k < n; ++k) G[j * n + k] += wy * y[k];
                for (int i = 0; i < n; ++i) R[j * n + i] += wy * gr[i];
            }
        }
    }
    choleskySolve(G, n, R, n);  // R now holds Bᵀ: R[j n + i] = B_ij
    std::vector<double> B(std::size_t(n) * n);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) B[i * n + j] = R[j * n + i];
    return B;
}

std::vector<double> anisotropicBrdfMatrix(const BrdfLobe& lobe, int lmax) {
    if (lmax < 0 || lmax > kMaxLmax) throw Error("", "lmax " + std::to_string(lmax) + " is out of range");
    const int n = shCount(lmax), nphi = kAnisotropicAzimuthsPerBand * lmax + 2;
    std::vector<double> mus, wmu;
    compositeGauss(kAnisotropicViewPanels, mus, wmu);
    const std::size_t views = mus.size() * std::size_t(nphi);
    auto viewDir = [&](std::size_t k) {
        const double mu = mus[k / nphi], st = std::sqrt(std::max(0.0, 1 - mu * mu));
        const double phi = 2 * kPi * (double(k % nphi) + 0.5) / nphi;
        return Vec3{st * std::cos(phi), st * std::sin(phi), mu};
    };
    // Each view's exit integrals on its own (any thread), then the normal
    // equations summed in view order.
    std::vector<std::vector<double>> g(views);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, views), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k < r.end(); ++k) g[k] = lobeExitIntegrals(lobe, lmax, viewDir(k));
    });
    std::vector<double> G(std::size_t(n) * n, 0.0), R(std::size_t(n) * n, 0.0), y(n);
    for (std::size_t k = 0; k < views; ++k) {
        const Vec3 v = viewDir(k);
        const double w = wmu[k / nphi] * 2 * kPi / nphi;
        evalSH(lmax, v[0], v[1], v[2], y);
        for (int j = 0; j < n; ++j) {
            const double wy = w * y[j];
            for (int q = 0; q < n; ++q) G[j * n + q] += wy * y[q];
            for (int i = 0; i < n; ++i) R[j * n + i] += wy * g[k][i];
        }
    }
    choleskySolve(G, n, R, n);  // R now holds Bᵀ
    std::vector<double> B(std::size_t(n) * n);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) B[i * n + j] = R[j * n + i];
    return B;
}

double ggxAnisotropicD(double alphaT, double alphaB, const Vec3& h) {
    if (!(h[2] > 0)) return 0;
    const double a2 = alphaT * alphaB;
    const Vec3 f{alphaB * h[0], alphaT * h[1], a2 * h[2]};
    const double w2 = a2 / dot(f, f);
    return a2 * w2 * w2 / kPi;
}

double smithVisibilityAnisotropic(double alphaT, double alphaB, const Vec3& wi, const Vec3& wo) {
    if (!(wi[2] > 0) || !(wo[2] > 0)) return 0;
    const double gv = wi[2] * length(Vec3{alphaT * wo[0], alphaB * wo[1], wo[2]});
    const double gl = wo[2] * length(Vec3{alphaT * wi[0], alphaB * wi[1], wi[2]});
    return std::clamp(0.5 / (gv + gl), 0.0, 1.0);
}

double anisotropicAlphaT(double alpha, double strength) {
    const double m = strength * strength;
    return alpha * (1 - m) + m;
}

std::vector<BrdfLobe> anisotropicLobes(std::vector<BrdfLobe> lobes, const Anisotropy& a) {
    if (!a.active()) return lobes;
    for (BrdfLobe& lobe : lobes)
        if (lobe.shape == LobeShape::Ggx) lobe.alphaT = anisotropicAlphaT(lobe.alpha, a.strength);
    return lobes;
}

Anisotropy anisotropyOf(const ScenePrimitive& prim) { return {prim.anisotropyStrength, prim.anisotropyRotation}; }

void writeAnisotropy(nlohmann::json& brdf, const Anisotropy& a, const std::string& tangentSource) {
    brdf["anisotropyStrength"] = a.strength;
    brdf["anisotropyRotation"] = a.rotation;
    brdf["tangentSource"] = a.active() ? tangentSource : "none";
    if (a.active())
        brdf["anisotropyEquation"] =
            "KHR_materials_anisotropy: the GGX lobes' D and V are the extension's D_GGX_anisotropic and V_GGX_anisotropic "
            "(V clamped to 0..1) with alpha_t = mix(alpha, 1, anisotropyStrength^2) along t' = cos(anisotropyRotation) t + "
            "sin(anisotropyRotation) b and alpha_b = alpha along n x t', (t, b = w n x t) the vertex's tangent frame from "
            "tangentSource; the renderer turns the lighting into the frame (t', n x t', n) per vertex; anisotropyTexture "
            "is not read";
}

std::string anisotropyTangentSource(const ScenePrimitive& prim, const std::string& path, bool perTexel) {
    const std::string where = "meshes[" + std::to_string(prim.mesh) + "].primitives[" + std::to_string(prim.primitive) + "]";
    if (perTexel)
        throw Error(path, where + ": KHR_materials_anisotropy in per-texel glossy transfer is not supported (bake per vertex)");
    return tangentSourceName(tangentSourceOf(prim, path, where));
}

void lobeViewIntegrals(std::span<const double> B, std::span<const double> yView, std::span<double> u) {
    const std::size_t n = yView.size();
    for (std::size_t i = 0; i < n; ++i) {
        const double* row = &B[i * n];
        double r = 0;
        for (std::size_t j = 0; j < n; ++j) r += row[j] * yView[j];
        u[i] = r;
    }
}

double lobeExitRadiance(std::span<const double> B, std::span<const double> t, std::span<const double> yView) {
    std::vector<double> u(t.size());
    lobeViewIntegrals(B, yView, u);
    double e = 0;
    for (std::size_t i = 0; i < t.size(); ++i) e += t[i] * u[i];
    return e;
}

}  // namespace shbake
