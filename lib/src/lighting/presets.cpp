#include "shbake/lighting/presets.h"

#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <string>

#include <nlohmann/json.hpp>

#include "core/format.h"
#include "shbake/core/error.h"
#include "shbake/core/sh.h"

namespace shbake {

namespace {

constexpr int kCount = 9;                                  // bands 0..2
constexpr int kBand[kCount] = {0, 1, 1, 1, 2, 2, 2, 2, 2};
constexpr const char* kLabel[kCount] = {"00", "1-1", "10", "11", "2-2", "2-1", "20", "21", "22"};

// k_i, the constant of shbake's basis polynomial i (presets.h), exactly.
double basisConstant(int i) {
    const double sqrtPi = std::sqrt(std::numbers::pi);
    switch (i) {
    case 0: return 0.5 / sqrtPi;
    case 1: case 2: case 3: return std::sqrt(3.0) / (2 * sqrtPi);
    case 6: return std::sqrt(5.0) / (4 * sqrtPi);
    case 8: return std::sqrt(15.0) / (4 * sqrtPi);
    default: return std::sqrt(15.0) / (2 * sqrtPi);  // 4, 5, 7
    }
}

// σ_i of presets.h: −1 where the engine's frame reverses an axis the basis
// function is odd in. Unity (UnityGLTF's x → −x): x, xy, xz. prefilter.c
// (world z → −z): z, yz, xz.
double frameSign(Preset p, int i) {
    if (p == Preset::Unity) return i == 3 || i == 4 || i == 7 ? -1 : 1;
    if (p == Preset::PrefilterC) return i == 2 || i == 5 || i == 7 ? -1 : 1;
    return 1;
}

// (Â_l/π) k_i: the pre-scaling of Filament's table and Unity's
// kNormalizationConstants, with the CS signs cancelled (presets.h).
double prescale(int i) { return cosineLobe(kBand[i]) / std::numbers::pi * basisConstant(i); }

// The l ≤ 2 radiance coefficients of `sh`, checked.
std::array<RGB, kCount> radianceL2(Preset p, const SHCoefficients& sh) {
    if (sh.lmax < 2)
        throw Error("", std::string("preset ") + presetName(p) + " needs bands 0..2 (lmax >= 2); these coefficients have lmax " +
                            std::to_string(sh.lmax) + ": project with --lmax 2 or more");
    if (sh.lmax > kMaxLmax || sh.rgb.size() != std::size_t(shCount(sh.lmax)))
        throw Error("", "lmax " + std::to_string(sh.lmax) + " needs " + std::to_string(shCount(sh.lmax)) +
                            " coefficients, there are " + std::to_string(sh.rgb.size()));
    std::array<RGB, kCount> L;
    for (int i = 0; i < kCount; ++i) {
        // E_lm = Â_l L_lm; Â_l ≠ 0 for l ≤ 2.
        const double a = sh.quantity == Quantity::Irradiance ? cosineLobe(kBand[i]) : 1.0;
        for (int c = 0; c < 3; ++c) {
            if (!std::isfinite(sh.rgb[i][c]))
                throw Error("", "coefficient " + std::to_string(i) + " (L" + kLabel[i] + ") is not finite");
            L[i][c] = sh.rgb[i][c] / a;
        }
    }
    return L;
}

// A float literal C++ and C# both accept: 9 significant digits (a float
// round-trips), always with a '.' or an exponent before the 'f'.
std::string floatLiteral(double v) {
    std::string s = formatNumber("%.9g", v);
    if (s.find_first_of(".e") == std::string::npos) s += ".0";
    return s + "f";
}

// One comment line: shbake, the preset, what the numbers are and what the
// input was (SPEC §2: every output says what it holds).
std::string provenance(const char* commentMark, Preset p, const char* what, const SHCoefficients& sh) {
    std::string s = std::string(commentMark) + " shbake " + version() + " --preset " + presetName(p) + ": " + what +
                    "; from " + quantityName(sh.quantity) + " coefficients with lmax " + std::to_string(sh.lmax) +
                    (sh.lmax > 2 ? " (bands above 2 dropped)" : "") + ", window " + sh.window +
                    (sh.rotation == identityMat3() ? "" : ", rotated") + ", linear Rec.709 RGB";
    if (sh.source) s += ", probe " + sh.source->path;
    return s + "\n";
}

constexpr const char* kWhatThreeJs =
    "three.js SphericalHarmonics3 radiance coefficients L_lm (real orthonormal SH, no Condon-Shortley phase, "
    "world +Y up right-handed = glTF), object.sh: 9 RGB triples in l(l+1)+m order for fromArray(); the whole "
    "file is a LightProbe for THREE.ObjectLoader.parse()";
constexpr const char* kWhatFilament =
    "Filament IndirectLight::Builder::irradiance(3, sh) coefficients: irradiance E_lm / pi pre-scaled by the SH "
    "basis constants (Condon-Shortley signs folded in, as cmgen --sh-shader), glTF world frame; sh[0] is the "
    "average of E / pi";
constexpr const char* kWhatCmgen =
    "the nine lines above are cmgen --sh-shader sh.txt: irradiance E_lm / pi pre-scaled by the SH basis constants "
    "(Condon-Shortley signs folded in), glTF world frame, no sh-window; Filament's loader reads only those nine lines";
constexpr const char* kWhatUnity =
    "Unity SphericalHarmonicsL2 sh[channel, i] in Unity's convention (E_lm / pi times the basis constants, as "
    "ShadeSH9 reads them), Unity world = glTF with x negated (UnityGLTF's import)";
constexpr const char* kWhatPrefilter =
    "Ramamoorthi & Hanrahan prefilter.c output: radiance L_lm and the eq. 12 matrices, in prefilter.c's "
    "angular-map frame (x, y, z) = glTF world (x, y, -z)";

// The shortest text that reads back as exactly `v` (valid JSON and JS for
// finite values; locale-independent).
std::string shortest(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

// three.js's JSON Object format (what Object3D.toJSON writes and
// ObjectLoader reads): a LightProbe whose `sh` is fromArray()'s 27 numbers,
// intensity 1, the provenance in metadata.shbake. Plain JSON: JSON.parse,
// ObjectLoader.parse and `import ... with { type: "json" }` read it as it is.
std::string threeJsText(const std::array<RGB, kCount>& t, const SHCoefficients& sh) {
    std::string what = provenance("", Preset::ThreeJs, kWhatThreeJs, sh);
    what = what.substr(1, what.size() - 2);  // without the comment mark's space and the newline
    std::string s = "{\n  \"metadata\": {\"version\": 4.6, \"type\": \"Object\", \"generator\": \"shbake " +
                    std::string(version()) + "\",\n    \"shbake\": " + nlohmann::json(what).dump() +
                    "},\n  \"object\": {\"type\": \"LightProbe\", \"name\": \"shbake\", \"intensity\": 1, \"sh\": [\n";
    for (int i = 0; i < kCount; ++i)
        s += "    " + shortest(t[i][0]) + ", " + shortest(t[i][1]) + ", " + shortest(t[i][2]) + (i + 1 < kCount ? ",\n" : "\n");
    return s + "  ]}\n}\n";
}

std::string filamentText(const std::array<RGB, kCount>& f, const SHCoefficients& sh) {
    std::string s = provenance("//", Preset::Filament, kWhatFilament, sh);
    s += "// Use: filament::IndirectLight::Builder().irradiance(3, kShbakeIrradianceSH); intensity(1) at exposure 1 keeps "
         "shbake's radiance units (Filament's default intensity is 30000).\n"
         "static const filament::math::float3 kShbakeIrradianceSH[9] = {\n";
    for (int i = 0; i < kCount; ++i)
        s += "    { " + floatLiteral(f[i][0]) + ", " + floatLiteral(f[i][1]) + ", " + floatLiteral(f[i][2]) + " }" +
             (i + 1 < kCount ? "," : " ") + "  // L" + kLabel[i] + "\n";
    return s + "};\n";
}

std::string cmgenText(const std::array<RGB, kCount>& f, const SHCoefficients& sh) {
    // tools/cmgen/src/cmgen.cpp, outputSh: "(" setw(18) fixed setprecision(15)
    // r ", " g ", " b "); // L" l m ", irradiance, pre-scaled base".
    std::string s;
    for (int i = 0; i < kCount; ++i)
        s += "(" + formatNumber("%18.15f", f[i][0]) + ", " + formatNumber("%18.15f", f[i][1]) + ", " +
             formatNumber("%18.15f", f[i][2]) + "); // L" + kLabel[i] + ", irradiance, pre-scaled base\n";
    return s + provenance("//", Preset::Cmgen, kWhatCmgen, sh);
}

std::string unityText(const std::array<RGB, kCount>& u, const SHCoefficients& sh) {
    std::string s = provenance("//", Preset::Unity, kWhatUnity, sh);
    s += "var sh = new UnityEngine.Rendering.SphericalHarmonicsL2();\n";
    for (int i = 0; i < kCount; ++i) {
        for (int c = 0; c < 3; ++c)
            s += std::string(c ? " " : "") + "sh[" + std::to_string(c) + ", " + std::to_string(i) + "] = " +
                 floatLiteral(u[i][c]) + ";";
        s += "  // L" + std::string(kLabel[i]) + "\n";
    }
    return s + "// For example: RenderSettings.ambientMode = UnityEngine.Rendering.AmbientMode.Custom; "
               "RenderSettings.ambientProbe = sh;\n";
}

std::string prefilterText(const std::array<RGB, kCount>& p, const SHCoefficients& sh) {
    // prefilter.c, main(): the coefficient table, then tomatrix()'s eq. 12
    // matrices with its own 6-digit constants, all "%9.6f".
    constexpr const char* kRow[kCount] = {"L_{0,0}   ", "L_{1,-1}  ", "L_{1,0}   ", "L_{1,1}   ", "L_{2,-2}  ",
                                          "L_{2,-1}  ", "L_{2,0}   ", "L_{2,1}   ", "L_{2,2}   "};
    std::string s = provenance("#", Preset::PrefilterC, kWhatPrefilter, sh);
    s += "\n         Lighting Coefficients\n\n(l,m)       RED        GREEN     BLUE\n";
    for (int i = 0; i < kCount; ++i)
        s += std::string(kRow[i]) + formatNumber("%9.6f", p[i][0]) + " " + formatNumber("%9.6f", p[i][1]) + " " +
             formatNumber("%9.6f", p[i][2]) + "\n";
    const double c1 = 0.429043, c2 = 0.511664, c3 = 0.743125, c4 = 0.886227, c5 = 0.247708;
    constexpr const char* kChannel[3] = {"RED", "GREEN", "BLUE"};
    for (int c = 0; c < 3; ++c) {
        auto L = [&](int i) { return p[i][c]; };
        const double m[4][4] = {{c1 * L(8), c1 * L(4), c1 * L(7), c2 * L(3)},
                                {c1 * L(4), -c1 * L(8), c1 * L(5), c2 * L(1)},
                                {c1 * L(7), c1 * L(5), c3 * L(6), c2 * L(2)},
                                {c2 * L(3), c2 * L(1), c2 * L(2), c4 * L(0) - c5 * L(6)}};
        s += std::string("\nMATRIX M: ") + kChannel[c] + "\n";
        for (const auto& row : m) {
            for (double v : row) s += formatNumber("%9.6f", v) + " ";
            s += "\n";
        }
    }
    return s;
}

}  // namespace

Preset presetFromName(const std::string& name) {
    for (Preset p : {Preset::ThreeJs, Preset::Filament, Preset::Unity, Preset::PrefilterC, Preset::Cmgen})
        if (name == presetName(p)) return p;
    throw Error("", "unknown preset '" + name + "' (" + kPresetList + ")");
}

const char* presetName(Preset p) {
    switch (p) {
    case Preset::ThreeJs: return "threejs";
    case Preset::Filament: return "filament";
    case Preset::Unity: return "unity";
    case Preset::PrefilterC: return "prefilter";
    case Preset::Cmgen: return "cmgen";
    }
    return "?";
}

std::vector<RGB> presetCoefficients(Preset p, const SHCoefficients& sh) {
    const std::array<RGB, kCount> L = radianceL2(p, sh);
    std::vector<RGB> out(kCount);
    for (int i = 0; i < kCount; ++i) {
        const bool prescaled = p == Preset::Filament || p == Preset::Cmgen || p == Preset::Unity;
        const double scale = frameSign(p, i) * (prescaled ? prescale(i) : 1.0);
        // + 0.0 turns the −0 of a negated zero into +0 (no "-0.000" in the texts).
        for (int c = 0; c < 3; ++c) out[i][c] = scale * L[i][c] + 0.0;
    }
    return out;
}

std::vector<double> presetArray(Preset p, const SHCoefficients& sh) {
    const std::vector<RGB> v = presetCoefficients(p, sh);
    std::vector<double> flat(3 * kCount);
    for (int i = 0; i < kCount; ++i)
        for (int c = 0; c < 3; ++c) flat[p == Preset::Unity ? c * kCount + i : i * 3 + c] = v[i][c];
    return flat;
}

std::string presetText(Preset p, const SHCoefficients& sh) {
    const std::vector<RGB> v = presetCoefficients(p, sh);
    std::array<RGB, kCount> a;
    for (int i = 0; i < kCount; ++i) a[i] = v[i];
    switch (p) {
    case Preset::ThreeJs: return threeJsText(a, sh);
    case Preset::Filament: return filamentText(a, sh);
    case Preset::Cmgen: return cmgenText(a, sh);
    case Preset::Unity: return unityText(a, sh);
    case Preset::PrefilterC: return prefilterText(a, sh);
    }
    return {};
}

}  // namespace shbake
