// SH coefficient sets with the conventions they were computed in, and their
// serialisations (JSON "shbake-sh/1", C header, GLSL, plain text).
//
// Coefficients are RGB triples in index order i = l(l+1)+m (sh.h basis).
// `quantity` says what they expand:
//   radiance   — L_lm of the incident radiance L(ω) (what `project` writes);
//   irradiance — E_lm = Â_l L_lm, the irradiance E(n) = ∫ L max(n·ω,0) dω.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/probe/probe_stats.h"
#include "shbake/core/rotation.h"

namespace shbake {

enum class Quantity { Radiance, Irradiance };
const char* quantityName(Quantity);

struct SourceProbe {
    std::string path;
    int width = 0, height = 0;
    std::string layout, colorspace;
    ProbeStats stats;
};

// The lowest irradiance E(n) that the coefficients reconstruct, searched on a
// dense sphere of normals, and where.
struct MinIrradiance {
    double value = 0;                 // min over normals and channels
    int channel = 0;                  // 0 = R, 1 = G, 2 = B
    std::array<double, 3> normal{0, 0, 1};
};

// A light taken out of a probe (sun.h): a directional light, given by the
// unit direction toward the light in the world frame (turned with the
// coefficients) and its RGB irradiance at normal incidence, ∫ L cos dω over
// the source (W·m⁻² in the probe's units), so that it adds
// E(n) = irradiance · max(n·direction, 0). What the source looked like in the
// probe is kept for the record: its solid angle (sr), mean RGB radiance over
// it (irradiance ≈ radiance · solidAngle), and the surrounding sky level
// its texels were replaced by.
struct DirectionalLight {
    Vec3 direction{0, 1, 0};
    RGB irradiance{0, 0, 0};
    double solidAngle = 0;
    RGB radiance{0, 0, 0};
    RGB sky{0, 0, 0};
};

struct SHCoefficients {
    int lmax = 0;
    Quantity quantity = Quantity::Radiance;
    std::vector<RGB> rgb;             // shCount(lmax) entries
    // Lights extracted from the probe (sun.h); the coefficients then hold the
    // residual, the probe with those sources removed. Empty: the coefficients
    // are the whole probe.
    std::vector<DirectionalLight> lights;
    std::string window = "none";      // the window applied (none so far)
    Mat3 rotation = identityMat3();   // rotation applied to the probe (rotation.h)
    nlohmann::ordered_json sun;       // how --sun chose the lights (quality.h's sunJson), null when it was off
    nlohmann::ordered_json lmaxAuto;  // how --lmax auto chose lmax (quality.h's lmaxAutoJson), null when it did not
    nlohmann::ordered_json basis;     // --basis (basis.h): {"name", "floats", "auto": how --basis auto chose}, null without --basis
    std::optional<SourceProbe> source;
};

// Turns the lighting (coefficients and lights) by `r`, after any rotation
// already applied.
void rotateCoefficients(SHCoefficients& sh, const Mat3& r);

// E(n) per channel from radiance coefficients (E = Σ Â_l L_lm Y_lm(n)), or
// from irradiance coefficients (E = Σ E_lm Y_lm(n)), plus each light's
// clamped cosine, irradiance · max(n̂·direction, 0).
RGB irradianceAt(const SHCoefficients& sh, double x, double y, double z);

// Minimum of irradianceAt over `samples` normals of a Fibonacci sphere.
MinIrradiance minIrradiance(const SHCoefficients& sh, int samples = 16384);

enum class CoeffFormat { Json, C, Glsl, Text };
// "json", "c", "glsl", "text"; throws Error("", ...) for another name.
CoeffFormat coeffFormatFromName(const std::string& name);
// From an output path's extension (.json, .h/.c, .glsl, .txt); Json if none.
CoeffFormat coeffFormatFromPath(const std::string& path);

std::string toJson(const SHCoefficients& sh, const MinIrradiance& minE);
std::string toC(const SHCoefficients& sh);
std::string toGlsl(const SHCoefficients& sh);
std::string toText(const SHCoefficients& sh, const MinIrradiance& minE);

// The "lights" array of the schemas (shbake-sh/1, shbake-matrix/1): one
// object per light with direction, irradiance, solid_angle, radiance, sky;
// and the text that states its conventions ("lights_conventions").
nlohmann::ordered_json lightsJson(const std::vector<DirectionalLight>& lights);
extern const char* const kLightsConventions;
// The lights as constants of a shader or header: GLSL (vec3), HLSL (float3)
// or C (float[3]) arrays SHBAKE_LIGHT_DIRECTION[N] and
// SHBAKE_LIGHT_IRRADIANCE[N], with SHBAKE_LIGHT_COUNT; text: one comment
// line per light. Empty when there are none.
enum class LightsStyle { Glsl, Hlsl, C, Text };
std::string lightsCode(const std::vector<DirectionalLight>& lights, LightsStyle style);

// The "rotation" object of the schemas.
nlohmann::ordered_json rotationJson(const Mat3& r);

// Reads a "shbake-sh/1" JSON file; throws Error(path, cause) when the schema,
// conventions or coefficient count are wrong. Returns radiance or irradiance
// coefficients as the file says.
SHCoefficients readCoefficientsJson(const std::string& path);
// Parses JSON text (for fuzzing and stdin); `path` names it in errors.
SHCoefficients parseCoefficientsJson(const std::string& text, const std::string& path);

}  // namespace shbake
