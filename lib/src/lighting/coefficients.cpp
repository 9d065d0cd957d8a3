#include "shbake/lighting/coefficients.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>

#include "core/format.h"
#include "shbake/core/error.h"
#include "shbake/core/output.h"
#include "shbake/core/sh.h"

namespace shbake {

using ojson = nlohmann::ordered_json;

// The convention strings of the schema; a file that says anything else was
// made in another convention and is refused rather than misread.
constexpr const char* kSchema = "shbake-sh/1";
constexpr const char* kBasis = "real orthonormal SH, polynomials in (x, y, z), polar axis +Z";
constexpr const char* kPhase = "no Condon-Shortley phase";
constexpr const char* kIndexing = "i = l*(l+1)+m";
constexpr const char* kFrame = "glTF world: right-handed, +Y up";

const char* quantityName(Quantity q) { return q == Quantity::Radiance ? "radiance" : "irradiance"; }

nlohmann::ordered_json rotationJson(const Mat3& r) {
    ojson rows = ojson::array();
    for (const auto& row : r) rows.push_back({row[0], row[1], row[2]});
    return {{"matrix", rows}, {"meaning", "the probe was turned by this world-frame rotation (rows act on column vectors)"}};
}

const char* const kLightsConventions =
    "directional lights extracted from the probe; the coefficients hold the residual (the probe with each source's texels "
    "replaced by its surrounding sky level). direction: unit vector toward the light, world frame (after the rotation); "
    "irradiance: RGB irradiance at normal incidence, integral of (L - sky) cos over the source (W m^-2 in the probe's units), "
    "adding E(n) = irradiance * max(n.direction, 0); solid_angle: of the source (sr); radiance: its mean RGB radiance above "
    "the sky; sky: the RGB radiance its texels were replaced by";

nlohmann::ordered_json lightsJson(const std::vector<DirectionalLight>& lights) {
    ojson a = ojson::array();
    for (const DirectionalLight& l : lights)
        a.push_back({{"type", "directional"},
                     {"direction", {l.direction[0], l.direction[1], l.direction[2]}},
                     {"irradiance", {l.irradiance[0], l.irradiance[1], l.irradiance[2]}},
                     {"solid_angle", l.solidAngle},
                     {"radiance", {l.radiance[0], l.radiance[1], l.radiance[2]}},
                     {"sky", {l.sky[0], l.sky[1], l.sky[2]}}});
    return a;
}

void rotateCoefficients(SHCoefficients& sh, const Mat3& r) {
    if (r == identityMat3()) return;
    std::vector<double> c(sh.rgb.size() * 3);
    for (std::size_t i = 0; i < sh.rgb.size(); ++i)
        for (int k = 0; k < 3; ++k) c[i * 3 + k] = sh.rgb[i][k];
    SHRotation(r, sh.lmax).apply(c, 3);
    for (std::size_t i = 0; i < sh.rgb.size(); ++i)
        for (int k = 0; k < 3; ++k) sh.rgb[i][k] = c[i * 3 + k];
    for (DirectionalLight& light : sh.lights) light.direction = multiply(r, light.direction);
    sh.rotation = multiply(r, sh.rotation);
}

RGB irradianceAt(const SHCoefficients& sh, double x, double y, double z) {
    std::vector<double> basis(shCount(sh.lmax));
    evalSH(sh.lmax, x, y, z, basis);
    RGB e{0, 0, 0};
    for (int l = 0; l <= sh.lmax; ++l) {
        const double a = sh.quantity == Quantity::Radiance ? cosineLobe(l) : 1.0;
        if (a == 0) continue;
        for (int m = -l; m <= l; ++m) {
            const int i = shIndex(l, m);
            for (int c = 0; c < 3; ++c) e[c] += a * sh.rgb[i][c] * basis[i];
        }
    }
    if (!sh.lights.empty()) {
        const Vec3 n = normalized({x, y, z});
        for (const DirectionalLight& light : sh.lights) {
            const double cosine = std::max(0.0, dot(n, light.direction));
            for (int c = 0; c < 3; ++c) e[c] += light.irradiance[c] * cosine;
        }
    }
    return e;
}

MinIrradiance minIrradiance(const SHCoefficients& sh, int samples) {
    // Fibonacci sphere: near-uniform, deterministic, covers both poles.
    std::vector<RGB> e(samples);
    const std::vector<Vec3> n = fibonacciSphere(samples);
    tbb::parallel_for(0, samples, [&](int i) { e[i] = irradianceAt(sh, n[i][0], n[i][1], n[i][2]); });
    MinIrradiance best;
    best.value = INFINITY;
    for (int i = 0; i < samples; ++i)
        for (int c = 0; c < 3; ++c)
            if (e[i][c] < best.value) best = {e[i][c], c, n[i]};
    return best;
}

CoeffFormat coeffFormatFromName(const std::string& name) {
    if (name == "json") return CoeffFormat::Json;
    if (name == "c") return CoeffFormat::C;
    if (name == "glsl") return CoeffFormat::Glsl;
    if (name == "text") return CoeffFormat::Text;
    throw Error("", "unknown format '" + name + "' (json, c, glsl, text)");
}

CoeffFormat coeffFormatFromPath(const std::string& path) {
    const std::string ext = std::filesystem::path(path).extension().string();
    if (ext == ".h" || ext == ".c" || ext == ".hpp") return CoeffFormat::C;
    if (ext == ".glsl" || ext == ".frag" || ext == ".vert") return CoeffFormat::Glsl;
    if (ext == ".txt") return CoeffFormat::Text;
    return CoeffFormat::Json;
}

namespace {

const char* channelName(int c) { return c == 0 ? "R" : c == 1 ? "G" : "B"; }

std::string describe(const SHCoefficients& sh) {
    std::string s = sh.quantity == Quantity::Radiance ? "SH radiance coefficients L_lm of the incident radiance"
                                                      : "SH irradiance coefficients E_lm = A_l L_lm";
    s += ", lmax " + std::to_string(sh.lmax) + " (" + std::to_string(shCount(sh.lmax)) + " RGB triples), " + kBasis +
         ", " + kPhase + ", " + kIndexing + ", " + kFrame + ", window " + sh.window;
    return s;
}

std::string num(double v, int digits = 9) { return formatNumber("%." + std::to_string(digits) + "g", v); }

}  // namespace

std::string lightsCode(const std::vector<DirectionalLight>& lights, LightsStyle style) {
    if (lights.empty()) return "";
    std::ostringstream o;
    const std::string n = std::to_string(lights.size());
    if (style == LightsStyle::Text) {
        for (const DirectionalLight& l : lights)
            o << "# light: direction " << num(l.direction[0]) << " " << num(l.direction[1]) << " " << num(l.direction[2])
              << " irradiance " << num(l.irradiance[0]) << " " << num(l.irradiance[1]) << " " << num(l.irradiance[2])
              << " solid_angle " << num(l.solidAngle) << "\n";
        return o.str();
    }
    const char* comment = style == LightsStyle::Glsl || style == LightsStyle::Hlsl ? "//" : "/*";
    const char* end = style == LightsStyle::C ? " */" : "";
    o << comment << " Directional lights: unit direction toward each light (world frame) and its RGB irradiance at normal "
      << "incidence; add irradiance * max(dot(n, direction), 0) to the SH irradiance." << end << "\n";
    auto array = [&](const char* name, auto get) {
        if (style == LightsStyle::Glsl) o << "const vec3 " << name << "[" << n << "] = vec3[" << n << "](";
        else if (style == LightsStyle::Hlsl) o << "static const float3 " << name << "[" << n << "] = {";
        else o << "static const float " << name << "[" << n << "][3] = {";
        for (std::size_t i = 0; i < lights.size(); ++i) {
            const Vec3 v = get(lights[i]);
            const std::string x = num(v[0]), y = num(v[1]), z = num(v[2]);
            o << (i ? ", " : "");
            if (style == LightsStyle::Glsl) o << "vec3(" << x << ", " << y << ", " << z << ")";
            else if (style == LightsStyle::Hlsl) o << "float3(" << x << ", " << y << ", " << z << ")";
            else o << "{" << formatCFloat(v[0]) << ", " << formatCFloat(v[1]) << ", " << formatCFloat(v[2]) << "}";
        }
        o << (style == LightsStyle::Glsl ? ");\n" : "};\n");
    };
    if (style == LightsStyle::C) o << "#define SHBAKE_LIGHT_COUNT " << n << "\n";
    else o << (style == LightsStyle::Glsl ? "const int" : "static const int") << " SHBAKE_LIGHT_COUNT = " << n << ";\n";
    array("SHBAKE_LIGHT_DIRECTION", [](const DirectionalLight& l) { return l.direction; });
    array("SHBAKE_LIGHT_IRRADIANCE", [](const DirectionalLight& l) { return Vec3(l.irradiance); });
    return o.str();
}

std::string toJson(const SHCoefficients& sh, const MinIrradiance& minE) {
    ojson j;
    j["schema"] = kSchema;
    j["generator"] = std::string("shbake ") + version();
    j["quantity"] = quantityName(sh.quantity);
    j["lmax"] = sh.lmax;
    j["count"] = shCount(sh.lmax);
    j["basis"] = kBasis;
    j["phase"] = kPhase;
    j["indexing"] = kIndexing;
    j["frame"] = kFrame;
    j["channels"] = {"R", "G", "B"};
    j["colorspace"] = "lin_rec709";
    j["window"] = sh.window;
    j["rotation"] = rotationJson(sh.rotation);
    if (!sh.lmaxAuto.is_null()) j["lmax_auto"] = sh.lmaxAuto;
    if (!sh.sun.is_null()) j["sun"] = sh.sun;
    if (!sh.basis.is_null()) j["lighting_basis"] = sh.basis;
    if (sh.source) {
        const SourceProbe& p = *sh.source;
        j["source"] = {{"path", p.path},
                       {"width", p.width},
                       {"height", p.height},
                       {"layout", p.layout},
                       {"colorspace", p.colorspace},
                       {"negative_pixels", p.stats.negativePixels},
                       {"nonfinite_replaced", p.stats.nonfiniteReplaced}};
    }
    j["min_irradiance"] = {{"value", minE.value},
                           {"channel", channelName(minE.channel)},
                           {"normal", {minE.normal[0], minE.normal[1], minE.normal[2]}}};
    ojson coeffs = ojson::array();
    for (const RGB& c : sh.rgb) coeffs.push_back({c[0], c[1], c[2]});
    j["coefficients"] = std::move(coeffs);
    if (!sh.lights.empty()) {
        j["lights_conventions"] = kLightsConventions;
        j["lights"] = lightsJson(sh.lights);
    }
    return dumpJson(j);
}

std::string toC(const SHCoefficients& sh) {
    std::ostringstream o;
    o << "/* Generated by shbake " << version() << ".\n * " << describe(sh) << ".\n */\n"
      << "#pragma once\n#define SHBAKE_SH_LMAX " << sh.lmax << "\n#define SHBAKE_SH_COUNT " << shCount(sh.lmax)
      << "\nstatic const float shbake_sh[SHBAKE_SH_COUNT][3] = {\n";
    for (std::size_t i = 0; i < sh.rgb.size(); ++i)
        o << "    {" << formatCFloat(sh.rgb[i][0]) << ", " << formatCFloat(sh.rgb[i][1]) << ", " << formatCFloat(sh.rgb[i][2]) << "},\n";
    o << "};\n" << lightsCode(sh.lights, LightsStyle::C);
    return o.str();
}

std::string toGlsl(const SHCoefficients& sh) {
    std::ostringstream o;
    const int n = shCount(sh.lmax);
    o << "// Generated by shbake " << version() << ".\n// " << describe(sh) << ".\n"
      << "const int SH_LMAX = " << sh.lmax << ";\nconst vec3 SH_COEFFS[" << n << "] = vec3[" << n << "](\n";
    for (int i = 0; i < n; ++i)
        o << "    vec3(" << num(sh.rgb[i][0]) << ", " << num(sh.rgb[i][1]) << ", " << num(sh.rgb[i][2]) << ")"
          << (i + 1 < n ? ",\n" : ");\n");
    o << lightsCode(sh.lights, LightsStyle::Glsl);
    return o.str();
}

std::string toText(const SHCoefficients& sh, const MinIrradiance& minE) {
    std::ostringstream o;
    o << "# " << describe(sh) << "\n# min irradiance " << num(minE.value) << " (" << channelName(minE.channel)
      << ")\n" << lightsCode(sh.lights, LightsStyle::Text) << "# l m R G B\n";
    for (int l = 0; l <= sh.lmax; ++l)
        for (int m = -l; m <= l; ++m) {
            const RGB& c = sh.rgb[shIndex(l, m)];
            o << l << " " << m << " " << num(c[0], 17) << " " << num(c[1], 17) << " " << num(c[2], 17) << "\n";
        }
    return o.str();
}

SHCoefficients parseCoefficientsJson(const std::string& text, const std::string& path) {
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded()) throw Error(path, "not valid JSON");
    if (!j.is_object()) throw Error(path, "not an SH coefficient file (expected a JSON object)");
    auto text_field = [&](const char* key) -> std::string {
        auto it = j.find(key);
        if (it == j.end() || !it->is_string()) throw Error(path, std::string("missing \"") + key + "\"");
        return it->get<std::string>();
    };
    if (text_field("schema") != kSchema) throw Error(path, "schema is not " + std::string(kSchema));
    const std::pair<const char*, const char*> conventions[] = {
        {"basis", kBasis}, {"phase", kPhase}, {"indexing", kIndexing}, {"frame", kFrame}};
    for (auto [key, expected] : conventions)
        if (text_field(key) != expected)
            throw Error(path, std::string("\"") + key + "\" is \"" + text_field(key) + "\", shbake reads only \"" + expected + "\"");

    SHCoefficients sh;
    const std::string q = text_field("quantity");
    if (q == "radiance") sh.quantity = Quantity::Radiance;
    else if (q == "irradiance") sh.quantity = Quantity::Irradiance;
    else throw Error(path, "quantity \"" + q + "\" is neither radiance nor irradiance");
    auto lm = j.find("lmax");
    if (lm == j.end() || !lm->is_number_integer() || lm->get<long long>() < 0 || lm->get<long long>() > kMaxLmax)
        throw Error(path, "\"lmax\" must be an integer from 0 to " + std::to_string(kMaxLmax));
    sh.lmax = lm->get<int>();
    if (auto w = j.find("window"); w != j.end() && w->is_string()) sh.window = w->get<std::string>();
    if (auto r = j.find("rotation"); r != j.end() && r->is_object() && r->contains("matrix")) {
        const auto& m = (*r)["matrix"];
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k) {
                if (!m.is_array() || m.size() != 3 || !m[i].is_array() || m[i].size() != 3 || !m[i][k].is_number())
                    throw Error(path, "\"rotation\".\"matrix\" must be 3 rows of 3 numbers");
                sh.rotation[i][k] = m[i][k].get<double>();
            }
        // 1e-5: a rotation typed to 6 digits passes (its error is ~1e-6);
        // anything else turns the lighting into something no rotation gives.
        double worst = 0;
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k) {
                double dot = 0;
                for (int c = 0; c < 3; ++c) dot += sh.rotation[c][i] * sh.rotation[c][k];
                worst = std::max(worst, std::abs(dot - (i == k)));
            }
        const Mat3& q = sh.rotation;
        const double det = q[0][0] * (q[1][1] * q[2][2] - q[1][2] * q[2][1]) -
                           q[0][1] * (q[1][0] * q[2][2] - q[1][2] * q[2][0]) + q[0][2] * (q[1][0] * q[2][1] - q[1][1] * q[2][0]);
        if (!(worst <= 1e-5) || !(det > 0))
            throw Error(path, "\"rotation\".\"matrix\" is not a rotation (|RᵀR − I| = " + std::to_string(worst) +
                                  ", det " + std::to_string(det) + ")");
    }
    auto cs = j.find("coefficients");
    if (cs == j.end() || !cs->is_array()) throw Error(path, "missing \"coefficients\" array");
    if (cs->size() != std::size_t(shCount(sh.lmax)))
        throw Error(path, "lmax " + std::to_string(sh.lmax) + " needs " + std::to_string(shCount(sh.lmax)) +
                              " coefficients, the file has " + std::to_string(cs->size()));
    for (std::size_t i = 0; i < cs->size(); ++i) {
        const auto& c = (*cs)[i];
        if (!c.is_array() || c.size() != 3)
            throw Error(path, "coefficient " + std::to_string(i) + " is not an [R, G, B] triple");
        RGB v;
        for (int k = 0; k < 3; ++k) {
            if (!c[k].is_number() || !std::isfinite(c[k].get<double>()))
                throw Error(path, "coefficient " + std::to_string(i) + " has a non-finite or non-numeric value");
            v[k] = c[k].get<double>();
        }
        sh.rgb.push_back(v);
    }
    if (auto ls = j.find("lights"); ls != j.end()) {
        if (!ls->is_array()) throw Error(path, "\"lights\" must be an array");
        auto triple = [&](const nlohmann::json& light, const char* key, std::size_t i, bool required) {
            Vec3 v{0, 0, 0};
            auto it = light.find(key);
            if (it == light.end() && !required) return v;
            if (it == light.end() || !it->is_array() || it->size() != 3)
                throw Error(path, "light " + std::to_string(i) + ": \"" + key + "\" must be 3 numbers");
            for (int k = 0; k < 3; ++k) {
                if (!(*it)[k].is_number() || !std::isfinite((*it)[k].get<double>()))
                    throw Error(path, "light " + std::to_string(i) + ": \"" + key + "\" has a non-finite or non-numeric value");
                v[k] = (*it)[k].get<double>();
            }
            return v;
        };
        for (std::size_t i = 0; i < ls->size(); ++i) {
            const auto& light = (*ls)[i];
            if (!light.is_object()) throw Error(path, "light " + std::to_string(i) + " is not an object");
            if (auto t = light.find("type"); t == light.end() || *t != "directional")
                throw Error(path, "light " + std::to_string(i) + ": \"type\" must be \"directional\"");
            DirectionalLight l;
            l.direction = triple(light, "direction", i, true);
            // 1e-5: a unit vector written to 6 digits passes; anything else is not a direction.
            if (!(std::abs(length(l.direction) - 1) <= 1e-5))
                throw Error(path, "light " + std::to_string(i) + ": \"direction\" is not a unit vector");
            l.direction = normalized(l.direction);
            const Vec3 e = triple(light, "irradiance", i, true);
            l.irradiance = {e[0], e[1], e[2]};
            const Vec3 r = triple(light, "radiance", i, false), k = triple(light, "sky", i, false);
            l.radiance = {r[0], r[1], r[2]};
            l.sky = {k[0], k[1], k[2]};
            if (auto w = light.find("solid_angle"); w != light.end() && w->is_number()) l.solidAngle = w->get<double>();
            sh.lights.push_back(l);
        }
    }
    return sh;
}

SHCoefficients readCoefficientsJson(const std::string& path) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) throw Error(path, ec.message());
    constexpr std::uintmax_t kMaxBytes = 64u << 20;  // lmax 64 at full precision is < 1 MiB
    if (size > kMaxBytes) throw Error(path, "too large for an SH coefficient file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open for reading");
    std::ostringstream s;
    s << in.rdbuf();
    return parseCoefficientsJson(s.str(), path);
}

}  // namespace shbake
