#include "shbake/lighting/coefficients.h"

#include <cmath>
#include <fstream>
#include <numbers>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"
#include "test_util.h"

using namespace shbake;

namespace {
SHCoefficients sample(int lmax) {
    SHCoefficients sh;
    sh.lmax = lmax;
    for (int i = 0; i < shCount(lmax); ++i) sh.rgb.push_back({std::sin(i + 0.1), std::cos(i * 0.7) / 3, 1.0 / (i + 1)});
    sh.source = SourceProbe{"probe.exr", 64, 32, "latlong", "lin_rec709", {}};
    return sh;
}
}  // namespace

TEST(Coefficients, JsonRoundTripIsExact) {
    const SHCoefficients sh = sample(4);
    const SHCoefficients back = parseCoefficientsJson(toJson(sh, minIrradiance(sh)), "mem.json");
    EXPECT_EQ(back.lmax, 4);
    EXPECT_EQ(back.quantity, Quantity::Radiance);
    EXPECT_EQ(back.rgb, sh.rgb);  // 17 significant digits round-trip doubles exactly
}

TEST(Coefficients, JsonStatesItsConventions) {
    const auto j = nlohmann::json::parse(toJson(sample(2), {}));
    EXPECT_EQ(j["schema"], "shbake-sh/1");
    EXPECT_EQ(j["quantity"], "radiance");
    EXPECT_EQ(j["lmax"], 2);
    EXPECT_EQ(j["count"], 9);
    EXPECT_EQ(j["channels"], nlohmann::json({"R", "G", "B"}));
    for (const char* key : {"basis", "phase", "indexing", "frame", "window", "colorspace", "source", "min_irradiance"})
        EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_EQ(j["source"]["layout"], "latlong");
}

TEST(Coefficients, RejectsWrongCountsAndConventions) {
    auto j = nlohmann::json::parse(toJson(sample(2), {}));
    auto expectError = [](const nlohmann::json& doc, const std::string& needle) {
        try {
            parseCoefficientsJson(doc.dump(), "bad.json");
            ADD_FAILURE() << "accepted: " << needle;
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos);
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        }
    };
    auto k = j;
    k["coefficients"].erase(0);
    expectError(k, "needs 9 coefficients");
    k = j, k["phase"] = "Condon-Shortley";
    expectError(k, "phase");
    k = j, k["frame"] = "+Z up";
    expectError(k, "frame");
    k = j, k["schema"] = "other/1";
    expectError(k, "schema");
    k = j, k["quantity"] = "luminance";
    expectError(k, "quantity");
    k = j, k["lmax"] = -1;
    expectError(k, "lmax");
    k = j, k["coefficients"][3] = {1, 2};
    expectError(k, "coefficient 3");
    k = j, k["coefficients"][3] = {1, "x", 2};
    expectError(k, "coefficient 3");
    expectError(nlohmann::json::array(), "JSON object");
    EXPECT_THROW(parseCoefficientsJson("{\"schema\": ", "trunc.json"), Error);
}

TEST(Coefficients, IrradianceOfRadianceAndIrradianceAgree) {
    SHCoefficients rad = sample(6), irr = rad;
    irr.quantity = Quantity::Irradiance;
    for (int l = 0; l <= 6; ++l)
        for (int m = -l; m <= l; ++m)
            for (double& v : irr.rgb[shIndex(l, m)]) v *= cosineLobe(l);
    const RGB a = irradianceAt(rad, 0.3, -0.4, 0.866), b = irradianceAt(irr, 0.3, -0.4, 0.866);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(a[c], b[c], 1e-14);  // same sum, different rounding
}

TEST(Coefficients, MinIrradianceFindsTheDarkSide) {
    // L = Y00 c + Y10 d: E(n) = π c Y00 + (2π/3) d · 0.4886 n_z is lowest at n = −Z.
    SHCoefficients sh;
    sh.lmax = 1;
    sh.rgb = {{1, 1, 1}, {0, 0, 0}, {2, 2, 2}, {0, 0, 0}};
    const MinIrradiance m = minIrradiance(sh);
    const double exact = std::numbers::pi * 0.282094791773878 - 2 * std::numbers::pi / 3 * 2 * 0.488602511902920;
    // The Fibonacci sphere's nearest point to the pole is ~1/√N away: error ~ (2/N)·|slope|.
    EXPECT_NEAR(m.value, exact, 1e-3);
    EXPECT_LT(m.normal[2], -0.99);
}

TEST(Coefficients, FormatsByNameAndExtension) {
    EXPECT_EQ(coeffFormatFromPath("a.json"), CoeffFormat::Json);
    EXPECT_EQ(coeffFormatFromPath("a.h"), CoeffFormat::C);
    EXPECT_EQ(coeffFormatFromPath("a.glsl"), CoeffFormat::Glsl);
    EXPECT_EQ(coeffFormatFromPath("a.txt"), CoeffFormat::Text);
    EXPECT_EQ(coeffFormatFromPath("-"), CoeffFormat::Json);
    EXPECT_THROW(coeffFormatFromName("yaml"), Error);
    const std::string c = toC(sample(1)), glsl = toGlsl(sample(1)), text = toText(sample(1), {});
    EXPECT_NE(c.find("static const float shbake_sh[SHBAKE_SH_COUNT][3]"), std::string::npos);
    EXPECT_NE(glsl.find("const vec3 SH_COEFFS[4] = vec3[4]("), std::string::npos);
    EXPECT_NE(text.find("\n1 -1 "), std::string::npos);
}

TEST(Coefficients, ReadsFilesAndNamesThemInErrors) {
    const std::string dir = test::tempDir("coeffs");
    std::ofstream(dir + "/ok.json") << toJson(sample(3), {});
    EXPECT_EQ(readCoefficientsJson(dir + "/ok.json").lmax, 3);
    try {
        readCoefficientsJson(dir + "/missing.json");
        ADD_FAILURE();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("missing.json"), std::string::npos);
    }
}
