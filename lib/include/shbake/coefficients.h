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

#include "shbake/probe_stats.h"
#include "shbake/rotation.h"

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

struct SHCoefficients {
    int lmax = 0;
    Quantity quantity = Quantity::Radiance;
    std::vector<RGB> rgb;             // shCount(lmax) entries
    std::string window = "none";      // the window applied (none so far)
    Mat3 rotation = identityMat3();   // rotation applied to the probe (rotation.h)
    nlohmann::ordered_json lmaxAuto;  // how --lmax auto chose lmax (quality.h's lmaxAutoJson), null when it did not
    std::optional<SourceProbe> source;
};

// Turns the lighting by `r`, after any rotation already applied.
void rotateCoefficients(SHCoefficients& sh, const Mat3& r);

// E(n) per channel from radiance coefficients (E = Σ Â_l L_lm Y_lm(n)), or
// from irradiance coefficients (E = Σ E_lm Y_lm(n)).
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

// The "rotation" object of the schemas.
nlohmann::ordered_json rotationJson(const Mat3& r);

// Reads a "shbake-sh/1" JSON file; throws Error(path, cause) when the schema,
// conventions or coefficient count are wrong. Returns radiance or irradiance
// coefficients as the file says.
SHCoefficients readCoefficientsJson(const std::string& path);
// Parses JSON text (for fuzzing and stdin); `path` names it in errors.
SHCoefficients parseCoefficientsJson(const std::string& text, const std::string& path);

}  // namespace shbake
