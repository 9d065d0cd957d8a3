// Engine presets (presets.h). Each engine's reconstruction is transcribed
// here from that engine's own source (cited at each function), so a preset
// passes only if the engine, reading the numbers its own way, sees the
// irradiance shbake computes.
#include "shbake/lighting/presets.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "shbake/core/error.h"
#include "shbake/probe/layout.h"
#include "shbake/core/rotation.h"
#include "shbake/core/sh.h"

using namespace shbake;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr Preset kAll[] = {Preset::ThreeJs, Preset::Filament, Preset::Unity, Preset::PrefilterC, Preset::Cmgen};
using Vec = std::array<double, 3>;

SHCoefficients withCoefficients(int lmax, std::vector<RGB> rgb) {
    SHCoefficients sh;
    sh.lmax = lmax;
    sh.rgb = std::move(rgb);
    return sh;
}

// A strongly directional lighting: a constant plus random bands 1 and 2 in
// [−1, 1] (seeded), so that every coefficient, sign and axis matters.
SHCoefficients randomLighting(unsigned seed, int lmax = 2) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<RGB> rgb(shCount(lmax));
    for (auto& c : rgb) c = {u(rng), u(rng), u(rng)};
    rgb[0] = {3 + u(rng), 3 + u(rng), 3 + u(rng)};
    return withCoefficients(lmax, rgb);
}

// The l ≤ 2 projection of a narrow lobe: a delta light of power (1, 2, 3)
// from direction `d` has L_i = power · Y_i(d).
SHCoefficients deltaLobe(double x, double y, double z) {
    const std::vector<double> y9 = evalSH(2, x, y, z);
    std::vector<RGB> rgb(9);
    for (int i = 0; i < 9; ++i) rgb[i] = {y9[i], 2 * y9[i], 3 * y9[i]};
    return withCoefficients(2, rgb);
}

// 50 seeded unit normals, uniform on the sphere.
std::vector<Vec> randomNormals() {
    std::mt19937 rng(1);
    std::normal_distribution<double> g;
    std::vector<Vec> n(50);
    for (auto& v : n) {
        v = {g(rng), g(rng), g(rng)};
        const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        for (double& c : v) c /= len;
    }
    return n;
}

// Σ_i |L_i| per channel: the largest |E| any coefficient error can scale
// with (|Y_i(n)| and the monomials are ≤ 1 on the unit sphere, up to a
// factor 3 for 3z² − 1), the yardstick of the tolerances below.
double magnitude(const SHCoefficients& sh, int c) {
    double m = 0;
    for (int i = 0; i < 9; ++i) m += std::abs(sh.rgb[i][c]);
    return m;
}

// --- The engines' reconstructions, transcribed ---------------------------

// three.js SphericalHarmonics3.getIrradianceAt (src/math/SphericalHarmonics3.js),
// same constants as the shader's shGetIrradianceAt (lights_pars_begin.glsl.js).
double threeJsIrradiance(const std::vector<RGB>& coeff, int c, const Vec& n) {
    const double x = n[0], y = n[1], z = n[2];
    double t = coeff[0][c] * 0.886227;
    t += coeff[1][c] * 2.0 * 0.511664 * y;
    t += coeff[2][c] * 2.0 * 0.511664 * z;
    t += coeff[3][c] * 2.0 * 0.511664 * x;
    t += coeff[4][c] * 2.0 * 0.429043 * x * y;
    t += coeff[5][c] * 2.0 * 0.429043 * y * z;
    t += coeff[6][c] * (0.743125 * z * z - 0.247708);
    t += coeff[7][c] * 2.0 * 0.429043 * x * z;
    t += coeff[8][c] * 0.429043 * (x * x - y * y);
    return t;
}

// Filament Irradiance_SphericalHarmonics (shaders/src/light_indirect.fs)
// without its final max(…, 0): E/π on the world normal.
double filamentIrradianceOverPi(const std::vector<RGB>& sh, int c, const Vec& n) {
    const double x = n[0], y = n[1], z = n[2];
    return sh[0][c] + sh[1][c] * y + sh[2][c] * z + sh[3][c] * x + sh[4][c] * (y * x) + sh[5][c] * (y * z) +
           sh[6][c] * (3.0 * z * z - 1.0) + sh[7][c] * (z * x) + sh[8][c] * (x * x - y * y);
}

// Unity: unity_SHAr..unity_SHC packed from SphericalHarmonicsL2 as
// Unity-Technologies/Graphics HDRP SphericalHarmonics.cs PackCoefficients
// does, then ShadeSH9 (UnityCG.cginc: SHEvalLinearL0L1 + SHEvalLinearL2) on
// the Unity world normal. `sh` is the [3][9] layout flattened, sh[c·9 + i].
Vec unityShadeSH9(const std::vector<double>& sh, const Vec& nUnity) {
    auto at = [&](int c, int i) { return sh[c * 9 + i]; };
    std::array<std::array<double, 4>, 7> packed;
    for (int c = 0; c < 3; ++c) {
        packed[c] = {at(c, 3), at(c, 1), at(c, 2), at(c, 0) - at(c, 6)};
        packed[3 + c] = {at(c, 4), at(c, 5), at(c, 6) * 3.0, at(c, 7)};
    }
    packed[6] = {at(0, 8), at(1, 8), at(2, 8), 1.0};
    const double x = nUnity[0], y = nUnity[1], z = nUnity[2];
    const std::array<double, 4> normal{x, y, z, 1}, vB{x * y, y * z, z * z, z * x};
    const double vC = x * x - y * y;
    Vec res;
    for (int c = 0; c < 3; ++c) {
        double r = 0;
        for (int k = 0; k < 4; ++k) r += packed[c][k] * normal[k] + packed[3 + c][k] * vB[k];
        res[c] = r + packed[6][c] * vC;
    }
    return res;
}

// prefilter.c tomatrix() (eq. 12 of the paper, its 6-digit constants) and
// E(n) = nᵀ M n with n = (x, y, z, 1) in prefilter's own frame.
double prefilterIrradiance(const std::vector<RGB>& coeffs, int col, const Vec& n) {
    const double c1 = 0.429043, c2 = 0.511664, c3 = 0.743125, c4 = 0.886227, c5 = 0.247708;
    auto L = [&](int i) { return coeffs[i][col]; };
    const double m[4][4] = {{c1 * L(8), c1 * L(4), c1 * L(7), c2 * L(3)},
                            {c1 * L(4), -c1 * L(8), c1 * L(5), c2 * L(1)},
                            {c1 * L(7), c1 * L(5), c3 * L(6), c2 * L(2)},
                            {c2 * L(3), c2 * L(1), c2 * L(2), c4 * L(0) - c5 * L(6)}};
    const double v[4] = {n[0], n[1], n[2], 1};
    double e = 0;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) e += v[i] * m[i][j] * v[j];
    return e;
}

// Filament's Condon–Shortley basis, CubemapSH::TSH (libs/ibl/src/CubemapSH.cpp).
double filamentTSH(int i, const Vec& d) {
    const double sqrtPi = std::sqrt(kPi), x = d[0], y = d[1], z = d[2];
    switch (i) {
    case 0: return 1 / (2 * sqrtPi);
    case 1: return -(std::sqrt(3.0) * y) / (2 * sqrtPi);
    case 2: return (std::sqrt(3.0) * z) / (2 * sqrtPi);
    case 3: return -(std::sqrt(3.0) * x) / (2 * sqrtPi);
    case 4: return (std::sqrt(15.0) * y * x) / (2 * sqrtPi);
    case 5: return -(std::sqrt(15.0) * y * z) / (2 * sqrtPi);
    case 6: return (std::sqrt(5.0) * (3 * z * z - 1)) / (4 * sqrtPi);
    case 7: return -(std::sqrt(15.0) * z * x) / (2 * sqrtPi);
    default: return (std::sqrt(15.0) * (x * x - y * y)) / (4 * sqrtPi);
    }
}

// --- Exact quadrature ----------------------------------------------------

// ∫ F dω over the sphere by Gauss–Legendre in z (8 nodes, exact to degree
// 15) times 16 uniform φ nodes (exact to trigonometric degree 15): exact, up
// to round-off, for the degree ≤ 4 products of l ≤ 2 polynomials used here.
double integrateSphere(const std::function<double(const Vec&)>& f) {
    constexpr int n = 8, m = 16;
    double sum = 0;
    for (int i = 0; i < n; ++i) {
        double z = std::cos(kPi * (i + 0.75) / (n + 0.5)), dp = 0;
        for (int it = 0; it < 100; ++it) {  // Newton on P_n(z)
            double p0 = 1, p1 = z;
            for (int k = 2; k <= n; ++k) {
                const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
                p0 = p1, p1 = p2;
            }
            dp = n * (z * p1 - p0) / (z * z - 1);
            const double dz = p1 / dp;
            z -= dz;
            if (std::abs(dz) < 1e-16) break;
        }
        const double w = 2 / ((1 - z * z) * dp * dp), r = std::sqrt(1 - z * z);
        for (int j = 0; j < m; ++j) {
            const double phi = 2 * kPi * (j + 0.5) / m;
            sum += w * (2 * kPi / m) * f({r * std::cos(phi), r * std::sin(phi), z});
        }
    }
    return sum;
}

// The lighting L(d) = Σ L_i Y_i(d) of channel c.
double radiance(const SHCoefficients& sh, int c, const Vec& d) {
    const std::vector<double> y = evalSH(2, d[0], d[1], d[2]);
    double r = 0;
    for (int i = 0; i < 9; ++i) r += sh.rgb[i][c] * y[i];
    return r;
}

std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
}

const std::vector<SHCoefficients>& testLightings() {
    static const std::vector<SHCoefficients> all = {randomLighting(0), randomLighting(7), deltaLobe(0.3, 0.8, -0.52),
                                                    deltaLobe(-0.9, -0.1, 0.42)};
    return all;
}

}  // namespace

TEST(Presets, NamesRoundTripAndUnknownNamesAreRefused) {
    for (Preset p : kAll) EXPECT_EQ(presetFromName(presetName(p)), p) << presetName(p);
    try {
        presetFromName("unreal");
        ADD_FAILURE() << "accepted 'unreal'";
    } catch (const Error& e) {
        EXPECT_EQ(e.file(), "");
        for (const char* name : {"unreal", "threejs", "filament", "unity", "prefilter", "cmgen"})
            EXPECT_NE(e.cause().find(name), std::string::npos) << e.cause();
    }
}

// L ≡ 1 has L00 = 2√π: E = π everywhere, E/π = 1.
TEST(Presets, WhiteFurnace) {
    std::vector<RGB> rgb(9, RGB{0, 0, 0});
    rgb[0] = {2 * std::sqrt(kPi), 2 * std::sqrt(kPi), 2 * std::sqrt(kPi)};
    const SHCoefficients sh = withCoefficients(2, rgb);
    for (Preset p : {Preset::Filament, Preset::Cmgen}) {
        const auto f = presetCoefficients(p, sh);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(f[0][c], 1.0, 1e-15) << presetName(p);  // round-off of (2√π)/(2√π)
        for (int i = 1; i < 9; ++i) EXPECT_EQ(f[i], (RGB{0, 0, 0})) << presetName(p) << " " << i;
    }
    const auto u = presetArray(Preset::Unity, sh);
    for (int c = 0; c < 3; ++c)
        for (int i = 0; i < 9; ++i) EXPECT_NEAR(u[c * 9 + i], i == 0 ? 1.0 : 0.0, 1e-15) << c << " " << i;
    for (Preset p : {Preset::ThreeJs, Preset::PrefilterC})
        EXPECT_EQ(presetCoefficients(p, sh)[0], rgb[0]) << presetName(p);
    // cmgen's exact sh.txt line (outputSh: setw(18), fixed, precision 15).
    EXPECT_EQ(lines(presetText(Preset::Cmgen, sh))[0],
              "( 1.000000000000000,  1.000000000000000,  1.000000000000000); // L00, irradiance, pre-scaled base");
    EXPECT_EQ(lines(presetText(Preset::Cmgen, sh))[5],
              "( 0.000000000000000,  0.000000000000000,  0.000000000000000); // L2-1, irradiance, pre-scaled base");
}

TEST(Presets, ThreeJsIsShbakesOwnBasis) {
    for (const SHCoefficients& sh : testLightings()) EXPECT_EQ(presetCoefficients(Preset::ThreeJs, sh), sh.rgb);
}

// Each engine's own reconstruction formula, fed the preset's numbers, gives
// shbake's irradiance at 50 random normals.
TEST(Presets, EveryEngineReconstructsShbakesIrradiance) {
    const auto normals = randomNormals();
    for (const SHCoefficients& sh : testLightings()) {
        const auto three = presetCoefficients(Preset::ThreeJs, sh);
        const auto fil = presetCoefficients(Preset::Filament, sh);
        const auto cmg = presetCoefficients(Preset::Cmgen, sh);
        const auto unity = presetArray(Preset::Unity, sh);
        const auto pre = presetCoefficients(Preset::PrefilterC, sh);
        for (const Vec& n : normals) {
            const RGB e = irradianceAt(sh, n[0], n[1], n[2]);
            const Vec nUnity{-n[0], n[1], n[2]};     // UnityGLTF: x → −x
            const Vec nPrefilter{n[0], n[1], -n[2]};  // Debevec angular map: centre −Z is prefilter's +z
            const Vec shade = unityShadeSH9(unity, nUnity);
            for (int c = 0; c < 3; ++c) {
                const double scale = magnitude(sh, c);
                // three.js and prefilter.c round their constants to 6 decimals
                // (error ≤ 5e-7, ≤ 1e-6 for the doubled ones), so |ΔE| ≤ 1e-6 Σ|L_i|;
                // 2e-6 leaves a factor 2.
                const double sixDigits = 2e-6 * scale;
                // Filament and Unity evaluate exact monomials of pre-scaled
                // coefficients: only double round-off remains.
                const double exact = 1e-12 * scale;
                std::ostringstream where;
                where << "n (" << n[0] << ", " << n[1] << ", " << n[2] << ") channel " << c << " L00 " << sh.rgb[0][c];
                EXPECT_NEAR(threeJsIrradiance(three, c, n), e[c], sixDigits) << "threejs " << where.str();
                EXPECT_NEAR(kPi * filamentIrradianceOverPi(fil, c, n), e[c], exact) << "filament " << where.str();
                EXPECT_NEAR(kPi * filamentIrradianceOverPi(cmg, c, n), e[c], exact) << "cmgen " << where.str();
                EXPECT_NEAR(kPi * shade[c], e[c], exact) << "unity " << where.str();
                EXPECT_NEAR(prefilterIrradiance(pre, c, nPrefilter), e[c], sixDigits) << "prefilter " << where.str();
            }
        }
    }
}

// The test above must be able to fail: the same reconstructions without the
// frame changes the presets make are far off for a directional light.
TEST(Presets, FrameChangesAreNeeded) {
    const SHCoefficients sh = deltaLobe(0.6, 0.0, 0.8);  // light from +x+z
    const auto unity = presetArray(Preset::Unity, sh);
    const auto pre = presetCoefficients(Preset::PrefilterC, sh);
    const Vec n{0.6, 0.0, 0.8};
    const RGB e = irradianceAt(sh, n[0], n[1], n[2]);
    EXPECT_GT(std::abs(kPi * unityShadeSH9(unity, n)[0] - e[0]), 0.1 * e[0]);
    EXPECT_GT(std::abs(prefilterIrradiance(pre, 0, n) - e[0]), 0.1 * e[0]);
}

// Filament's own pipeline, transcribed: project onto its Condon–Shortley
// basis (CubemapSH::TSH), multiply by computeTruncatedCosSh(l) = Â_l
// (computeSH with irradiance = true), then by A[i]/π
// (preprocessSHForShader). The CS signs of the basis and of A cancel.
TEST(Presets, FilamentPresetEqualsFilamentsOwnPipeline) {
    const double A[9] = {1 / (2 * std::sqrt(kPi)),          -std::sqrt(3.0) / (2 * std::sqrt(kPi)),
                         std::sqrt(3.0) / (2 * std::sqrt(kPi)), -std::sqrt(3.0) / (2 * std::sqrt(kPi)),
                         std::sqrt(15.0) / (2 * std::sqrt(kPi)), -std::sqrt(15.0) / (2 * std::sqrt(kPi)),
                         std::sqrt(5.0) / (4 * std::sqrt(kPi)), -std::sqrt(15.0) / (2 * std::sqrt(kPi)),
                         std::sqrt(15.0) / (4 * std::sqrt(kPi))};
    const double truncatedCos[3] = {kPi, 2 * kPi / 3, 2 * kPi * (1.0 / 4) * (2.0 / (1 * 4))};  // l = 2: A0·A1
    constexpr int band[9] = {0, 1, 1, 1, 2, 2, 2, 2, 2};
    for (const SHCoefficients& sh : testLightings()) {
        const auto preset = presetCoefficients(Preset::Filament, sh);
        for (int i = 0; i < 9; ++i)
            for (int c = 0; c < 3; ++c) {
                const double lcs = integrateSphere([&](const Vec& d) { return radiance(sh, c, d) * filamentTSH(i, d); });
                const double shader = lcs * truncatedCos[band[i]] * A[i] / kPi;
                EXPECT_NEAR(preset[i][c], shader, 1e-12 * magnitude(sh, c)) << "i " << i << " channel " << c;
            }
    }
}

// Unity's UndoCosineRescaling (HDRP SphericalHarmonics.cs) turns the preset
// back into canonical CS radiance coefficients, which must be the
// projection onto the CS basis in Unity's frame (x → −x).
TEST(Presets, UnityPresetUndoesToCanonicalRadianceInUnitysFrame) {
    const double c0 = 0.28209479177387814347, c1 = 0.32573500793527994772, c2 = 0.27313710764801976764,
                 c3 = 0.07884789131313000151, c4 = 0.13656855382400988382;
    const double invNormConsts[9] = {1 / c0, -1 / c1, 1 / c1, -1 / c1, 1 / c2, -1 / c2, 1 / c3, -1 / c2, 1 / c4};
    for (const SHCoefficients& sh : testLightings()) {
        const auto unity = presetArray(Preset::Unity, sh);
        for (int i = 0; i < 9; ++i)
            for (int c = 0; c < 3; ++c) {
                const double canonical = integrateSphere([&](const Vec& d) {
                    return radiance(sh, c, d) * filamentTSH(i, Vec{-d[0], d[1], d[2]});
                });
                // HDRP's constants have 20 digits: round-off only.
                EXPECT_NEAR(unity[c * 9 + i] * invNormConsts[i], canonical, 1e-12 * magnitude(sh, c))
                    << "i " << i << " channel " << c;
            }
    }
}

// prefilter.c's own integration loop, transcribed, run on the angular map
// shbake reads for the same lighting (layout.h: centre −Z, up +Y, right +X;
// pixel centres), prints the prefilter preset's numbers.
TEST(Presets, PrefilterPresetIsWhatPrefilterCPrintsForTheAngularMap) {
    const int width = 600;
    for (const SHCoefficients& sh : {randomLighting(3), deltaLobe(0.2, -0.5, 0.84)}) {
        double coeffs[9][3] = {};
        const double PI = 3.141593;  // prefilter.c's #define
        for (int i = 0; i < width; ++i)
            for (int j = 0; j < width; ++j) {
                // The image: what shbake's angular layout says pixel (j, i) sees.
                const Vec d = angularDirection(2 * (j + 0.5) / width - 1, 1 - 2 * (i + 0.5) / width);
                const bool inside = d[0] != 0 || d[1] != 0 || d[2] != 0;
                // prefilter(): its direction and solid angle for pixel (i, j).
                const double v = (width / 2.0 - i) / (width / 2.0), u = (j - width / 2.0) / (width / 2.0);
                const double r = std::sqrt(u * u + v * v);
                if (r > 1.0) continue;
                const double theta = PI * r, phi = std::atan2(v, u);
                const double x = std::sin(theta) * std::cos(phi), y = std::sin(theta) * std::sin(phi), z = std::cos(theta);
                const double sinc = std::abs(theta) < 1e-4 ? 1.0 : std::sin(theta) / theta;
                const double domega = (2 * PI / width) * (2 * PI / width) * sinc;
                for (int col = 0; col < 3; ++col) {
                    const double hdr = inside ? radiance(sh, col, d) : 0.0;
                    coeffs[0][col] += hdr * 0.282095 * domega;
                    coeffs[1][col] += hdr * (0.488603 * y) * domega;
                    coeffs[2][col] += hdr * (0.488603 * z) * domega;
                    coeffs[3][col] += hdr * (0.488603 * x) * domega;
                    coeffs[4][col] += hdr * (1.092548 * x * y) * domega;
                    coeffs[5][col] += hdr * (1.092548 * y * z) * domega;
                    coeffs[7][col] += hdr * (1.092548 * x * z) * domega;
                    coeffs[6][col] += hdr * (0.315392 * (3 * z * z - 1)) * domega;
                    coeffs[8][col] += hdr * (0.546274 * (x * x - y * y)) * domega;
                }
            }
        const auto preset = presetCoefficients(Preset::PrefilterC, sh);
        for (int i = 0; i < 9; ++i)
            for (int c = 0; c < 3; ++c) {
                // prefilter.c samples each pixel at its corner, half a pixel
                // from the centre the value belongs to, and sums a midpoint
                // rule: its error falls as 1/width (measured ≈ 2e-3 Σ|L| at
                // width 600). A wrong sign on L10, L2−1 or L21 would be off
                // by 2|L_i|, hundreds of times more.
                EXPECT_NEAR(coeffs[i][c], preset[i][c], 1e-2 * magnitude(sh, c)) << "i " << i << " channel " << c;
            }
    }
}

// presets.h's claim about cmgen's lat-long input: its environment is
// shbake's turned by rotationY(−90°). cmgen: equirectangularToCubemap's
// toRectilinear (u = atan2(x, z)/π, v = asin(y)·2/π, without the pixel
// rounding) read after mirrorCubemap's x → −x.
TEST(Presets, CmgenLatLongIsShbakesTurnedByMinus90) {
    const SHCoefficients sh = randomLighting(11);
    SHRotation turn(rotationY(-90), 2);
    for (int c = 0; c < 3; ++c) {
        std::vector<double> expected(9);
        for (int i = 0; i < 9; ++i) expected[i] = sh.rgb[i][c];
        turn.apply(expected, 1);
        auto cmgenEnvironment = [&](const Vec& n) {
            const Vec s{-n[0], n[1], n[2]};  // mirrorCubemap samples the source at (−x, y, z)
            const double u = (std::atan2(s[0], s[2]) / kPi + 1) * 0.5, v = (1 - std::asin(s[1]) * 2 / kPi) * 0.5;
            const Vec d = latlongDirection(u, v);  // what shbake says pixel (u, v) of that file sees
            return radiance(sh, c, d);
        };
        for (int i = 0; i < 9; ++i) {
            const double got = integrateSphere([&](const Vec& n) { return cmgenEnvironment(n) * evalSH(2, n[0], n[1], n[2])[i]; });
            EXPECT_NEAR(got, expected[i], 1e-12 * magnitude(sh, c)) << "i " << i << " channel " << c;
        }
    }
}

TEST(Presets, LmaxBelowTwoIsRefusedAndHigherBandsAreDropped) {
    for (Preset p : kAll) {
        const SHCoefficients l1 = randomLighting(5, 1);
        try {
            presetCoefficients(p, l1);
            ADD_FAILURE() << presetName(p) << " accepted lmax 1";
        } catch (const Error& e) {
            EXPECT_NE(e.cause().find("lmax >= 2"), std::string::npos) << e.cause();
            EXPECT_NE(e.cause().find(presetName(p)), std::string::npos) << e.cause();
        }
        EXPECT_THROW(presetText(p, l1), Error);
        const SHCoefficients l4 = randomLighting(5, 4);
        SHCoefficients l2 = l4;
        l2.lmax = 2;
        l2.rgb.resize(9);
        EXPECT_EQ(presetCoefficients(p, l4), presetCoefficients(p, l2)) << presetName(p);
    }
}

TEST(Presets, IrradianceInputIsDividedByTheCosineLobe) {
    const SHCoefficients rad = randomLighting(9);
    SHCoefficients irr = rad;
    irr.quantity = Quantity::Irradiance;
    constexpr int band[9] = {0, 1, 1, 1, 2, 2, 2, 2, 2};
    for (int i = 0; i < 9; ++i)
        for (double& v : irr.rgb[i]) v *= cosineLobe(band[i]);
    for (Preset p : kAll) {
        const auto a = presetCoefficients(p, rad), b = presetCoefficients(p, irr);
        for (int i = 0; i < 9; ++i)
            for (int c = 0; c < 3; ++c) EXPECT_NEAR(a[i][c], b[i][c], 1e-15 * magnitude(rad, c)) << presetName(p);
    }
}

TEST(Presets, BadInputThrows) {
    SHCoefficients sh = randomLighting(2);
    sh.rgb[4][1] = NAN;
    for (Preset p : kAll) EXPECT_THROW(presetCoefficients(p, sh), Error) << presetName(p);
    sh = randomLighting(2);
    sh.rgb.pop_back();
    for (Preset p : kAll) EXPECT_THROW(presetText(p, sh), Error) << presetName(p);
}

// --- The texts ------------------------------------------------------------

TEST(PresetTexts, StartWithProvenanceExceptCmgenAndThreeJs) {
    SHCoefficients sh = randomLighting(4);
    sh.window = "none";
    for (Preset p : kAll) {
        const auto ls = lines(presetText(p, sh));
        ASSERT_FALSE(ls.empty());
        // threejs is plain JSON: its provenance is metadata.shbake.
        if (p == Preset::ThreeJs) {
            const std::string head = nlohmann::json::parse(presetText(p, sh))["metadata"]["shbake"].get<std::string>();
            EXPECT_EQ(head.rfind("shbake ", 0), 0u) << head;
            EXPECT_NE(head.find("--preset threejs"), std::string::npos) << head;
            EXPECT_NE(head.find("window none"), std::string::npos) << head;
            continue;
        }
        // cmgen's nine lines must come first (IBL.cpp reads only them), its
        // provenance line right after.
        const std::string& head = p == Preset::Cmgen ? ls.at(9) : ls[0];
        const std::string mark = p == Preset::PrefilterC ? "# shbake " : "// shbake ";
        EXPECT_EQ(head.rfind(mark, 0), 0u) << presetName(p) << ": " << head;
        EXPECT_NE(head.find(std::string("--preset ") + presetName(p)), std::string::npos) << head;
        EXPECT_NE(head.find("window none"), std::string::npos) << head;
        EXPECT_NE(head.find("lmax 2"), std::string::npos) << head;
    }
}

// Plain JSON (issue 18: the comment line it had kept JSON.parse from it):
// three.js's Object format, a LightProbe whose sh holds fromArray()'s 27
// numbers. tests/pipeline_test.cpp loads it with three's own ObjectLoader.
TEST(PresetTexts, ThreeJsIsThreesObjectJson) {
    const SHCoefficients sh = randomLighting(6);
    const auto doc = nlohmann::json::parse(presetText(Preset::ThreeJs, sh));
    EXPECT_EQ(doc["metadata"]["type"], "Object");
    EXPECT_EQ(doc["object"]["type"], "LightProbe");
    EXPECT_EQ(doc["object"]["intensity"], 1);
    const auto& j = doc["object"]["sh"];
    ASSERT_TRUE(j.is_array());
    ASSERT_EQ(j.size(), 27u);
    const auto flat = presetArray(Preset::ThreeJs, sh);
    for (int k = 0; k < 27; ++k) EXPECT_EQ(j[k].get<double>(), flat[k]) << k;  // shortest round-trip text: exact
}

TEST(PresetTexts, FilamentArrayParses) {
    const SHCoefficients sh = randomLighting(8);
    const auto want = presetCoefficients(Preset::Filament, sh);
    const auto ls = lines(presetText(Preset::Filament, sh));
    int found = 0;
    for (const std::string& line : ls) {
        double r, g, b;
        if (std::sscanf(line.c_str(), " { %lf%*[f], %lf%*[f], %lf%*[f] }", &r, &g, &b) != 3) continue;
        // 9 significant digits: relative error ≤ 5e-9.
        for (int c = 0; c < 3; ++c) EXPECT_NEAR((c == 0 ? r : c == 1 ? g : b), want[found][c], 1e-8 * std::abs(want[found][c]));
        ++found;
    }
    EXPECT_EQ(found, 9);
    EXPECT_NE(presetText(Preset::Filament, sh).find("filament::math::float3 kShbakeIrradianceSH[9]"), std::string::npos);
}

TEST(PresetTexts, CmgenLinesReadBackAsFilamentAppDoes) {
    const SHCoefficients sh = randomLighting(10);
    const auto want = presetCoefficients(Preset::Cmgen, sh);
    const auto ls = lines(presetText(Preset::Cmgen, sh));
    ASSERT_GE(ls.size(), 10u);
    for (int i = 0; i < 9; ++i) {
        float rf, gf, bf;  // libs/filamentapp/src/IBL.cpp, loadFromDirectory
        EXPECT_EQ(std::sscanf(ls[i].c_str(), "(%f,%f,%f)", &rf, &gf, &bf), 3) << ls[i];
        double r, g, b;
        ASSERT_EQ(std::sscanf(ls[i].c_str(), "(%lf,%lf,%lf)", &r, &g, &b), 3);
        // 15 decimals: absolute error ≤ 5e-16, plus the round-off of the value.
        EXPECT_NEAR(r, want[i][0], 1e-15);
        EXPECT_NEAR(g, want[i][1], 1e-15);
        EXPECT_NEAR(b, want[i][2], 1e-15);
        EXPECT_NE(ls[i].find("irradiance, pre-scaled base"), std::string::npos) << ls[i];
    }
    EXPECT_NE(ls[4].find("// L2-2,"), std::string::npos) << ls[4];
}

TEST(PresetTexts, UnityStatementsFillEveryCoefficient) {
    const SHCoefficients sh = randomLighting(12);
    const auto flat = presetArray(Preset::Unity, sh);
    std::vector<int> seen(27, 0);
    for (const std::string& line : lines(presetText(Preset::Unity, sh))) {
        const char* p = line.c_str();
        int c, i, used;
        double v;
        while (std::sscanf(p, " sh[%d, %d] = %lf%*[f];%n", &c, &i, &v, &used) == 3) {
            ASSERT_TRUE(c >= 0 && c < 3 && i >= 0 && i < 9) << line;
            EXPECT_NEAR(v, flat[c * 9 + i], 1e-8 * std::abs(flat[c * 9 + i])) << line;  // 9 significant digits
            ++seen[c * 9 + i];
            p += used;
        }
    }
    for (int k = 0; k < 27; ++k) EXPECT_EQ(seen[k], 1) << k;
}

// prefilter.c's report layout, checked against the Grace Cathedral run
// printed at the end of prefilter.c (in its own frame, so shbake's input is
// σ_i times it).
TEST(PresetTexts, PrefilterReportMatchesPrefilterCsOwnOutput) {
    const double grace[9][3] = {{0.078908, 0.043710, 0.054161},   {0.039499, 0.034989, 0.060488},
                                {-0.033974, -0.018236, -0.026940}, {-0.029213, -0.005562, 0.000944},
                                {-0.011141, -0.005090, -0.012231}, {-0.026240, -0.022401, -0.047479},
                                {-0.015570, -0.009471, -0.014733}, {0.056014, 0.021444, 0.013915},
                                {0.021205, -0.005432, -0.030374}};
    std::vector<RGB> rgb(9);
    for (int i = 0; i < 9; ++i) {
        const double sigma = i == 2 || i == 5 || i == 7 ? -1 : 1;
        rgb[i] = {sigma * grace[i][0], sigma * grace[i][1], sigma * grace[i][2]};
    }
    const auto ls = lines(presetText(Preset::PrefilterC, withCoefficients(2, rgb)));
    const std::vector<std::string> reference = {
        "",
        "         Lighting Coefficients",
        "",
        "(l,m)       RED        GREEN     BLUE",
        "L_{0,0}    0.078908  0.043710  0.054161",
        "L_{1,-1}   0.039499  0.034989  0.060488",
        "L_{1,0}   -0.033974 -0.018236 -0.026940",
        "L_{1,1}   -0.029213 -0.005562  0.000944",
        "L_{2,-2}  -0.011141 -0.005090 -0.012231",
        "L_{2,-1}  -0.026240 -0.022401 -0.047479",
        "L_{2,0}   -0.015570 -0.009471 -0.014733",
        "L_{2,1}    0.056014  0.021444  0.013915",
        "L_{2,2}    0.021205 -0.005432 -0.030374",
        "",
        "MATRIX M: RED",
    };
    ASSERT_GE(ls.size(), 1 + reference.size() + 4);
    for (std::size_t k = 0; k < reference.size(); ++k) EXPECT_EQ(ls[1 + k], reference[k]) << k;
    // prefilter.c's RED matrix. Our input is its rounded output, so an entry
    // may differ from its print by one in the last place: 1.5e-6.
    const double red[4][4] = {{0.009098, -0.004780, 0.024033, -0.014947},
                              {-0.004780, -0.009098, -0.011258, 0.020210},
                              {0.024033, -0.011258, -0.011570, -0.017383},
                              {-0.014947, 0.020210, -0.017383, 0.073787}};
    for (int r = 0; r < 4; ++r) {
        const std::string& row = ls[1 + reference.size() + r];
        double v[4];
        ASSERT_EQ(std::sscanf(row.c_str(), "%lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3]), 4) << row;
        EXPECT_EQ(row.size(), 40u) << row;  // four "%9.6f " fields
        for (int c = 0; c < 4; ++c) EXPECT_NEAR(v[c], red[r][c], 1.5e-6) << r << " " << c;
    }
    EXPECT_NE(std::find(ls.begin(), ls.end(), "MATRIX M: GREEN"), ls.end());
    EXPECT_NE(std::find(ls.begin(), ls.end(), "MATRIX M: BLUE"), ls.end());
}
