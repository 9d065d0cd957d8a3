// The medium's ray marcher (medium.h) against closed forms and an
// independent numerical reference: a constant box transmits exp(−σ t) of the
// background along each eye ray; its single scattering under a uniform sky
// against a quadrature written here (eye ray × sphere, the box's exit
// distances in closed form), with negative controls; Henyey–Greenstein with
// G = 0 is the isotropic image; the image does not depend on the thread count.
#include "shbake/render/medium.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "shbake/core/error.h"
#include "shbake/core/math.h"
#include "shbake/core/sh.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;

// A constant density over [−1, 1]³ on a coarse grid.
DensityGrid constantBox(float density) {
    DensityGrid g;
    g.size = {4, 4, 4};
    g.boundsMin = {-1, -1, -1}, g.boundsMax = {1, 1, 1};
    g.density.assign(64, density);
    return g;
}

// The settings of a medium's bake over the density's box, points³ points
// (volume.h), single scattering.
VolumeSettings mediumSettings(const DensityGrid& g, double sigma, Phase phase, int points, int rays, int lmax) {
    VolumeSettings s;
    s.size = {points, points, points};
    s.boundsMin = g.boundsMin, s.boundsMax = g.boundsMax;
    s.rays = rays;
    s.lmax = lmax;
    s.medium = &g;
    s.sigma = sigma;
    s.phase = phase;
    return s;
}

// A bake's result as the grid a renderer reads.
std::shared_ptr<VolumeGridData> gridOf(VolumeResult r) {
    auto d = std::make_shared<VolumeGridData>();
    d->layout = r.layout;
    d->values = std::move(r.values);
    d->flags = std::move(r.flags);
    return d;
}

// The medium's transfer grid baked over the density's box, lmax 2.
std::shared_ptr<VolumeGridData> bakeGrid(const DensityGrid& g, double sigma, Phase phase, int points, int rays) {
    return gridOf(computeVolumeTransfer(nullptr, nullptr, mediumSettings(g, sigma, phase, points, rays, 2)));
}

// Looking from (0, 0, 5) toward −Z, 40° vertical field of view.
Camera frontCamera() {
    Camera c;
    c.yfov = 40 * kPi / 180;
    c.view = identityMat4();
    c.view[2][3] = -5;
    return c;
}

Image flatImage(int w, int h, float r, float g, float b, float a) {
    Image img;
    img.width = w, img.height = h;
    for (int k = 0; k < w * h; ++k) img.rgba.insert(img.rgba.end(), {r, g, b, a});
    return img;
}

// The eye ray of pixel (px, py) for frontCamera, written out here: origin
// (0, 0, 5), direction (sx tan(fov/2) aspect, sy tan(fov/2), −1) normalised.
void eyeRay(int px, int py, int w, int h, Vec3& o, Vec3& d) {
    const double t = std::tan(20 * kPi / 180);
    o = {0, 0, 5};
    d = normalized({(2 * (px + 0.5) / w - 1) * t * w / h, (1 - 2 * (py + 0.5) / h) * t, -1});
}

// Entry and exit of a ray through [−1, 1]³ (slab by slab).
bool boxSpan(const Vec3& o, const Vec3& d, double& t0, double& t1) {
    t0 = 0, t1 = INFINITY;
    for (int a = 0; a < 3; ++a) {
        const double ta = (-1 - o[a]) / d[a], tb = (1 - o[a]) / d[a];
        t0 = std::max(t0, std::min(ta, tb)), t1 = std::min(t1, std::max(ta, tb));
    }
    return t1 > t0;
}

// Single scattering of a uniform sky of radiance `sky` by the box of
// extinction σ (albedo 1, isotropic) seen along (o, d):
//   L = ∫ σ e^{−σ s} (1/4π) ∫ sky e^{−σ ℓ(x_s, ω)} dω ds,
// ℓ the distance from x_s to the box's exit toward ω. Gauss–Legendre: 48
// nodes in s, 48 in cos θ × 96 in φ per point (ℓ is smooth but for its kinks
// toward the box's edges).
// `eyeAttenuation` false drops e^{−σ s} (a negative control).
double singleScatteringReference(const Vec3& o, const Vec3& d, double sigma, double sky, bool eyeAttenuation = true) {
    double t0, t1;
    if (!boxSpan(o, d, t0, t1)) return 0;
    std::vector<double> xs, ws, xm, wm;
    gaussLegendre(48, xs, ws);
    gaussLegendre(48, xm, wm);
    double total = 0;
    for (std::size_t a = 0; a < xs.size(); ++a) {
        const double s = t0 + 0.5 * (xs[a] + 1) * (t1 - t0), ds = 0.5 * ws[a] * (t1 - t0);
        const Vec3 x = add(o, scale(d, s));
        double inner = 0;
        for (std::size_t b = 0; b < xm.size(); ++b) {
            const double mu = xm[b], r = std::sqrt(1 - mu * mu);
            for (int k = 0; k < 96; ++k) {
                const double phi = 2 * kPi * (k + 0.5) / 96;
                const Vec3 w{r * std::cos(phi), r * std::sin(phi), mu};
                double e0, e1;
                boxSpan(x, w, e0, e1);
                inner += wm[b] * (2 * kPi / 96) * std::exp(-sigma * e1);
            }
        }
        total += ds * sigma * (eyeAttenuation ? std::exp(-sigma * (s - t0)) : 1.0) * sky * inner / (4 * kPi);
    }
    return total;
}

// Uniform sky radiance `sky`: L_00 = sky / Y00, the rest 0 (lmax 2).
SHCoefficients uniformSky(double sky) {
    SHCoefficients L;
    L.lmax = 2;
    L.rgb.assign(9, {0, 0, 0});
    L.rgb[0] = {sky * 2 * std::sqrt(kPi), sky * 2 * std::sqrt(kPi), sky * 2 * std::sqrt(kPi)};
    return L;
}

// A conservative box under a uniform sky holds the sky: the image of the
// multiply scattering bake `r` (settings `s`), lit by a sky of radiance 0.8
// over a background of the same colour, is 0.8 at every pixel (the callers'
// tolerance, 1e-3: their bakes' residual, sky · (1 − T) · t_0/Y00 + T · sky).
void expectSkyImage(const DensityGrid& g, const VolumeSettings& s, const VolumeResult& r, const std::string& what) {
    const double y00 = 0.5 / std::sqrt(kPi);
    MediumRenderer m(gridOf(r), g, s.sigma, s.phase);
    SHCoefficients L;
    L.lmax = 1;
    L.rgb.assign(4, {0, 0, 0});
    L.rgb[0] = {0.8 / y00, 0.8 / y00, 0.8 / y00};
    m.setLighting(L, identityMat3());
    Image img = flatImage(15, 15, 0.8f, 0.8f, 0.8f, 1);
    m.composite(frontCamera(), img);
    for (std::size_t k = 0; k < img.rgba.size(); k += 4) EXPECT_NEAR(img.rgba[k], 0.8, 0.8 * 1e-3) << what << " " << k / 4;
}

}  // namespace

// No light: the image is the background times T = exp(−σ ρ t), t the eye
// ray's chord through the box (closed form per pixel), alpha 1 − T + T a.
// The density is constant, so its trilinear samples are exactly ρ and the
// march's product of per-step exp(−σ ρ h) is exp(−σ ρ t) up to float
// rounding: 2e-6 relative (≤ ~60 float products and exps, ~1e-7 each).
TEST(MediumMarch, ConstantBoxTransmitsTheBackgroundByExpMinusSigmaT) {
    const DensityGrid g = constantBox(2.0f);
    const double sigma = 0.35;
    MediumRenderer m(bakeGrid(g, sigma, {PhaseKind::Isotropic, 0}, 4, 8), g, sigma, {PhaseKind::Isotropic, 0});
    SHCoefficients dark = uniformSky(0);
    m.setLighting(dark, identityMat3());
    const int W = 33, H = 25;
    Image img = flatImage(W, H, 0.2f, 0.5f, 1.0f, 0.5f);
    m.composite(frontCamera(), img);
    int inside = 0;
    for (int py = 0; py < H; ++py)
        for (int px = 0; px < W; ++px) {
            Vec3 o, d;
            eyeRay(px, py, W, H, o, d);
            double t0, t1;
            const double T = boxSpan(o, d, t0, t1) ? std::exp(-sigma * 2 * (t1 - t0)) : 1.0;
            inside += T < 1;
            const float* p = &img.rgba[(std::size_t(py) * W + px) * 4];
            EXPECT_NEAR(p[0], 0.2 * T, 2e-6 * 0.2) << px << "," << py;
            EXPECT_NEAR(p[2], 1.0 * T, 2e-6) << px << "," << py;
            EXPECT_NEAR(p[3], 1 - T + 0.5 * T, 2e-6) << px << "," << py;
        }
    EXPECT_GT(inside, W * H / 4);  // the box covers a good part of the image
    // The centre pixel looks straight through: t = 2, T = e^{-1.4}.
    EXPECT_NEAR(img.rgba[(std::size_t(12) * W + 16) * 4 + 2], std::exp(-1.4), 2e-6);
}

// A uniform sky on a black background: the image is single scattering
// alone. Reference: the quadrature above, independent of the bake (no SH,
// no grid, no march). Measured worst relative error over the 5 pixels:
// 1.12e-2 (8³ points, 256 rays); 1.07e-2 at 1024 rays, 1.11e-2 with the
// reference's quadrature doubled, 4.0e-3 on 16³ points: the grid's
// trilinear interpolation of the curved in-scattering near the faces
// dominates, not the rays or the reference. 2.5e-2 allows about twice the
// measured error. Negative controls: the reference without the eye ray's
// own attenuation (−150%), and with σ 20% smaller (−3% to −14%), are outside it.
TEST(MediumMarch, IsotropicSingleScatteringMatchesAnIndependentQuadrature) {
    const DensityGrid g = constantBox(1.0f);
    const double sigma = 1.2, sky = 0.8;
    MediumRenderer m(bakeGrid(g, sigma, {PhaseKind::Isotropic, 0}, 8, 256), g, sigma, {PhaseKind::Isotropic, 0});
    m.setLighting(uniformSky(sky), identityMat3());
    const int W = 21, H = 21;
    Image img = flatImage(W, H, 0, 0, 0, 0);
    m.composite(frontCamera(), img);
    double worst = 0;
    int checked = 0;
    for (const auto& [px, py] : std::vector<std::pair<int, int>>{{10, 10}, {13, 10}, {10, 5}, {15, 15}, {6, 8}}) {
        Vec3 o, d;
        eyeRay(px, py, W, H, o, d);
        const double ref = singleScatteringReference(o, d, sigma, sky);
        ASSERT_GT(ref, 0.05) << px << "," << py;  // the ray crosses the box
        const double got = img.rgba[(std::size_t(py) * W + px) * 4];
        worst = std::max(worst, std::abs(got - ref) / ref);
        ++checked;
        if (px == 10 && py == 10) {
            // Negative controls (see above): the same integral without the eye
            // ray's attenuation e^{−σ(s−t0)}, and with σ 20% smaller.
            EXPECT_GT(std::abs(got - singleScatteringReference(o, d, sigma, sky, false)) / ref, 2.5e-2);
            EXPECT_GT(std::abs(got - singleScatteringReference(o, d, 0.8 * sigma, sky)) / ref, 2.5e-2);
        }
    }
    EXPECT_EQ(checked, 5);
    EXPECT_LT(worst, 2.5e-2);
}

// Henyey–Greenstein with G = 0 is isotropic: M' = diag(1, 0, …) M, so
// Σ_i Y_i(d) u_i = Y00 (M L)_0 = t · L whatever d. Same image to float
// rounding (1e-6 relative: the two sums take different orders).
TEST(MediumMarch, HenyeyGreensteinWithZeroAsymmetryIsTheIsotropicImage) {
    const DensityGrid g = constantBox(1.5f);
    const double sigma = 0.9;
    SHCoefficients L = uniformSky(0.5);
    L.rgb[1] = {0.2, 0.1, 0.0}, L.rgb[2] = {0.3, 0.3, 0.1}, L.rgb[6] = {-0.1, 0.05, 0.2};
    const Mat3 turn = rotationY(35);
    MediumRenderer iso(bakeGrid(g, sigma, {PhaseKind::Isotropic, 0}, 4, 64), g, sigma, {PhaseKind::Isotropic, 0});
    MediumRenderer hg(bakeGrid(g, sigma, {PhaseKind::HenyeyGreenstein, 0}, 4, 64), g, sigma, {PhaseKind::HenyeyGreenstein, 0});
    MediumRenderer hgForward(bakeGrid(g, sigma, {PhaseKind::HenyeyGreenstein, 0.6}, 4, 64), g, sigma,
                             {PhaseKind::HenyeyGreenstein, 0.6});
    iso.setLighting(L, turn), hg.setLighting(L, turn), hgForward.setLighting(L, turn);
    Image a = flatImage(17, 17, 0, 0, 0, 0), b = a, c = a;
    iso.composite(frontCamera(), a);
    hg.composite(frontCamera(), b);
    hgForward.composite(frontCamera(), c);
    double maxA = 0, diffC = 0;
    for (std::size_t k = 0; k < a.rgba.size(); ++k) {
        EXPECT_NEAR(b.rgba[k], a.rgba[k], 1e-6 * std::max(1.0f, std::abs(a.rgba[k]))) << k;
        maxA = std::max(maxA, double(std::abs(a.rgba[k])));
        diffC = std::max(diffC, double(std::abs(c.rgba[k] - a.rgba[k])));
    }
    EXPECT_GT(maxA, 0.05);
    // Negative control: a forward-scattering medium (G = 0.6) looks different.
    EXPECT_GT(diffC, 0.01);
}

// The march once per view (reuseView) gives the per-frame march's image to
// float rounding, for both phases and as the light turns (the sums are the
// same terms in another order: 2e-5 relative, ~100 float terms of ~1e-7
// each; measured 9e-8 on values up to ~1); a second light reuses the view. Negative control: the
// image of another light differs by far more.
TEST(MediumMarch, MarchOncePerViewIsTheMarchPerFrame) {
    const DensityGrid g = constantBox(1.3f);
    SHCoefficients L = uniformSky(0.6);
    L.rgb[1] = {0.3, 0.1, 0.0}, L.rgb[3] = {-0.2, 0.1, 0.3}, L.rgb[7] = {0.1, -0.05, 0.2};
    for (Phase phase : {Phase{PhaseKind::Isotropic, 0}, Phase{PhaseKind::HenyeyGreenstein, 0.5}}) {
        MediumRenderer m(bakeGrid(g, 0.8, phase, 4, 32), g, 0.8, phase);
        std::vector<Image> frames;
        for (double turn : {0.0, 70.0, 70.0, 200.0})
            for (bool reuse : {false, true}) {
                m.setLighting(L, rotationY(turn));
                Image img = flatImage(19, 15, 0.1f, 0.2f, 0.3f, 1);
                m.composite(frontCamera(), img, reuse);
                frames.push_back(std::move(img));
            }
        double other = 0;
        for (std::size_t f = 0; f < frames.size(); f += 2)
            for (std::size_t k = 0; k < frames[f].rgba.size(); ++k) {
                EXPECT_NEAR(frames[f + 1].rgba[k], frames[f].rgba[k], 2e-5 * std::max(1.0f, std::abs(frames[f].rgba[k])))
                    << phaseName(phase) << " frame " << f / 2 << " value " << k;
                other = std::max(other, double(std::abs(frames[6].rgba[k] - frames[0].rgba[k])));
            }
        EXPECT_GT(other, 1e-2) << phaseName(phase);
    }
}

// Rows are shaded alone: 1 and 3 threads give the same bytes, both ways.
TEST(MediumMarch, ImageDoesNotDependOnTheThreadCount) {
    const DensityGrid g = constantBox(1.0f);
    auto grid = bakeGrid(g, 1.0, {PhaseKind::HenyeyGreenstein, 0.3}, 4, 32);
    SHCoefficients L = uniformSky(0.7);
    L.rgb[3] = {0.4, 0.2, 0.1};
    std::vector<Image> out;
    for (int threads : {1, 3}) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
        for (bool reuse : {false, true}) {
            MediumRenderer fresh(grid, g, 1.0, {PhaseKind::HenyeyGreenstein, 0.3});
            fresh.setLighting(L, rotationY(20));
            Image img = flatImage(31, 23, 0.1f, 0.2f, 0.3f, 1);
            fresh.composite(frontCamera(), img, reuse);
            out.push_back(std::move(img));
        }
    }
    EXPECT_EQ(out[0].rgba, out[2].rgba);
    EXPECT_EQ(out[1].rgba, out[3].rgba);
}

// A scene's grid (matrices without a phase) and a grid of another lmax are refused.
TEST(MediumMarch, GridsThatAreNotThisMediumAreRefused) {
    const DensityGrid g = constantBox(1.0f);
    auto grid = bakeGrid(g, 1.0, {PhaseKind::Isotropic, 0}, 2, 8);
    EXPECT_THROW(MediumRenderer(grid, g, 1.0, Phase{PhaseKind::HenyeyGreenstein, 0.2}), Error);
    EXPECT_THROW(MediumRenderer(grid, g, 1.0, Phase{PhaseKind::None, 0}), Error);
}

// Multiple scattering (volume.h, scatterPasses) against a closed form: a
// box of albedo 1 under a uniform sky holds a uniform radiance field, the
// sky's (L = sky solves the transfer equation: dL/ds = −σL + σL), so with
// every order t_0 = Y00 at every point, and the image is the sky wherever
// the background is the sky. For a constant density that is also the
// discrete iteration's exact fixed point (the direct and gathered
// transmittances are exact exponentials). Measured (6³ points, 64 rays,
// σρ = 1.5 over the half-width 1), worst 1 − t_0/Y00 over the points:
// 0.82 single, 0.63 after 1 pass, 0.16 (5), 0.024 (10), 5.0e-4 (20),
// 2.7e-7 (40): geometric, each pass's max change ~0.68 of the last (the
// box's single-scattering albedo of escape). Tolerance 1e-3 after 20
// passes (twice the measured residual), the image's too (it is
// sky · (1 − T) · t_0/Y00 + T · sky); each pass's change must shrink.
TEST(MediumScattering, PassesConvergeToTheSkyInAConservativeBox) {
    const DensityGrid g = constantBox(1.0f);
    const double sigma = 1.5, y00 = 0.5 / std::sqrt(kPi);
    VolumeSettings s = mediumSettings(g, sigma, {PhaseKind::Isotropic, 0}, 6, 64, 1);
    const VolumeResult single = computeVolumeTransfer(nullptr, nullptr, s);
    s.scatterPasses = 20;
    const VolumeResult multi = computeVolumeTransfer(nullptr, nullptr, s);
    ASSERT_EQ(multi.passChange.size(), 20u);
    for (std::size_t k = 1; k < multi.passChange.size(); ++k) EXPECT_LT(multi.passChange[k], multi.passChange[k - 1]) << k;
    const int n = 4;
    const std::size_t centre = (2 * 36 + 2 * 6 + 2) * n;  // a point next to the centre
    double worst = 0;
    for (std::size_t p = 0; p < 216; ++p) worst = std::max(worst, std::abs(1 - multi.values[p * n] / y00));
    EXPECT_LT(worst, 1e-3);
    // Negative control: single scattering alone is far from it.
    EXPECT_GT(1 - single.values[centre] / y00, 0.3);
    expectSkyImage(g, s, multi, "iso");
}

// Henyey–Greenstein multiple scattering (volume.h, scatterPasses): with
// G = 0 the phase function is isotropic, so the matrices' row 0 times Y00
// is the iso bake's vector after the same passes (same rays, same
// marches; float rounding of sums in another order: 1e-5 relative), and
// rows 1.. are 0 (G^l = 0).
TEST(MediumScattering, HenyeyGreensteinWithZeroAsymmetryIsTheIsotropicBake) {
    const DensityGrid g = constantBox(1.0f);
    VolumeSettings s = mediumSettings(g, 1.5, {PhaseKind::Isotropic, 0}, 4, 32, 1);
    s.scatterPasses = 3;
    const VolumeResult iso = computeVolumeTransfer(nullptr, nullptr, s);
    s.phase = {PhaseKind::HenyeyGreenstein, 0};
    const VolumeResult hg = computeVolumeTransfer(nullptr, nullptr, s);
    s.phase = {PhaseKind::HenyeyGreenstein, 0.5};
    const VolumeResult forward = computeVolumeTransfer(nullptr, nullptr, s);
    const int n = 4;
    const double y00 = 0.5 / std::sqrt(kPi);
    double worstForward = 0;
    for (std::size_t p = 0; p < 64; ++p)
        for (int j = 0; j < n; ++j) {
            const double want = iso.values[p * n + j];
            EXPECT_NEAR(y00 * hg.values[p * n * n + j], want, 1e-5 * std::abs(iso.values[p * n])) << p << "," << j;
            for (int i = 1; i < n; ++i) EXPECT_EQ(hg.values[p * n * n + i * n + j], 0.0f);
            worstForward = std::max(worstForward, std::abs(y00 * forward.values[p * n * n + j] - want));
        }
    // Negative control: G = 0.5 scatters the gathered light differently
    // (measured 0.027).
    EXPECT_GT(worstForward, 1e-3);
}

// The closed form of PassesConvergeToTheSkyInAConservativeBox whatever G: a
// conservative box under a uniform sky holds the sky's uniform radiance, so
// the incident radiance at every point is the sky's, M_p e_0 = e_0 and
// M'_p e_0 = diag(G^l) e_0 = e_0: column 0 of every matrix is e_0 (the
// discrete iteration's exact fixed point, as there). Measured (5³ points,
// 32 rays, σρ = 1.5, lmax 1), worst |M'_i0 − δ_i0|: G = 0.6 after 14
// passes 4.7e-4 (each pass's change ~0.58 of the last), G = −0.4 after 24
// passes 3.8e-4 (~0.72: back scattering escapes less readily); 0.83
// single. Tolerance 1e-3 (about twice the residual), the image's too.
TEST(MediumScattering, HenyeyGreensteinPassesConvergeToTheSkyInAConservativeBox) {
    const DensityGrid g = constantBox(1.0f);
    const double sigma = 1.5;
    for (auto [G, passes] : {std::pair{0.6, 14}, std::pair{-0.4, 24}}) {
        VolumeSettings s = mediumSettings(g, sigma, {PhaseKind::HenyeyGreenstein, G}, 5, 32, 1);
        const VolumeResult single = computeVolumeTransfer(nullptr, nullptr, s);
        s.scatterPasses = passes;
        const VolumeResult multi = computeVolumeTransfer(nullptr, nullptr, s);
        const int n = 4;
        double worst = 0, worstSingle = 0;
        for (std::size_t p = 0; p < 125; ++p)
            for (int i = 0; i < n; ++i) {
                const double want = i == 0 ? 1.0 : 0.0;
                worst = std::max(worst, std::abs(multi.values[p * n * n + i * n] - want));
                worstSingle = std::max(worstSingle, std::abs(single.values[p * n * n + i * n] - want));
            }
        EXPECT_LT(worst, 1e-3) << G;
        EXPECT_GT(worstSingle, 0.3) << G;  // negative control: single scattering alone is far from it
        expectSkyImage(g, s, multi, "G = " + std::to_string(G));
    }
}

// The direction of the gathered light: a sun at the zenith (lmax 1 lighting
// (Y00, 0, Y10, 0)/..., brighter from +z) over the box; light scattered once
// above the bottom-centre point reaches it going down, along the sun's
// light, so a forward-scattering medium (G = 0.6) gathers more of it there
// than a back-scattering one (G = −0.6): the second order's part of
// (M' L)_0 (the pass's change), which a gather that projected the arriving
// light on Y(−ω) instead of Y(ω) would reverse (tried: 0.40 and 0.79).
// Measured (3³ points, 64 rays, σρ = 1.5): 0.79 and 0.40; asserted with a
// margin, a ratio above 1.5.
TEST(MediumScattering, ForwardScatteringCarriesAZenithSunDown) {
    const DensityGrid g = constantBox(1.0f);
    const double y00 = 0.5 / std::sqrt(kPi), y10 = std::sqrt(3 / (4 * kPi));
    double gathered[2];
    for (int f = 0; f < 2; ++f) {
        VolumeSettings s = mediumSettings(g, 1.5, {PhaseKind::HenyeyGreenstein, f == 0 ? 0.6 : -0.6}, 3, 64, 1);
        const VolumeResult single = computeVolumeTransfer(nullptr, nullptr, s);
        s.scatterPasses = 1;
        const VolumeResult multi = computeVolumeTransfer(nullptr, nullptr, s);
        const int n = 4;
        const std::size_t p = 0 * 9 + 1 * 3 + 1;  // bottom centre (z lowest)
        const double L[4] = {1 / y00, 0, 0.9 / y10, 0};  // radiance 1 + 0.9 z: brighter from above
        double out = 0;
        for (int k = 0; k < n; ++k) out += (multi.values[p * n * n + k] - single.values[p * n * n + k]) * L[k];
        gathered[f] = out;
    }
    EXPECT_GT(gathered[0], 1.5 * gathered[1]);
}

// The header's "medium" entry (parseMediumEntry, the fuzzed reader): what
// tools/volume.cpp writes is read back; each bad member is refused with its
// name, before anything is read or allocated (a 10^9-voxel claim included).
TEST(MediumEntry, ReadsTheBakesEntryAndRefusesBadMembers) {
    const nlohmann::json good = {{"medium",
                                  {{"density", "cloud.raw"},
                                   {"densityGrid", {4, 3, 2}},
                                   {"densityBoundsMin", {-1, -1, -1}},
                                   {"densityBoundsMax", {1, 2, 3}},
                                   {"sigma", 1.5},
                                   {"phase", "hg=0.5"}}}};
    const MediumEntry e = parseMediumEntry(good, "g.json");
    EXPECT_EQ(e.density, "cloud.raw");
    EXPECT_EQ(e.densityGrid, (std::array<int, 3>{4, 3, 2}));
    EXPECT_EQ(e.densityBoundsMax[2], 3.0f);
    EXPECT_EQ(e.sigma, 1.5);
    EXPECT_EQ(e.phase.kind, PhaseKind::HenyeyGreenstein);
    EXPECT_EQ(e.phase.g, 0.5);
    const auto refused = [&](const char* member, const nlohmann::json& value, const std::string& words) {
        nlohmann::json h = good;
        if (value.is_null()) h["medium"].erase(member);
        else h["medium"][member] = value;
        try {
            parseMediumEntry(h, "g.json");
            ADD_FAILURE() << member << " " << value << " accepted";
        } catch (const Error& err) {
            EXPECT_EQ(err.file(), "g.json");
            EXPECT_NE(err.cause().find(words), std::string::npos) << err.cause();
        }
    };
    refused("density", nullptr, "no \"density\"");
    refused("density", "../../etc/passwd", "not a file name");
    refused("density", "", "not a file name");
    refused("density", 3, "not a string");
    refused("densityGrid", {1000, 1000, 1000}, "more than 16777216");
    refused("densityGrid", {0, 3, 2}, "densityGrid");
    refused("densityGrid", {4.5, 3, 2}, "densityGrid");
    refused("densityGrid", {4, 3}, "not 3 numbers");
    refused("densityBoundsMax", {1, -1, 3}, "zero volume");
    refused("densityBoundsMin", {-1e39, 0, 0}, "not finite");
    refused("sigma", -1, "sigma");
    refused("sigma", "1", "sigma");
    refused("phase", "hg=2", "phase");
    refused("phase", nullptr, "no \"phase\"");
    EXPECT_THROW(parseMediumEntry(nlohmann::json::array(), "g.json"), Error);
    EXPECT_THROW(parseMediumEntry(nlohmann::json::object(), "g.json"), Error);  // a scene's grid
}
