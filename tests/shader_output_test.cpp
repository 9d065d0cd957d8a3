// The shader code shbake writes (project/matrix/irradiance --format glsl,
// --basis ... .glsl, matrix --format hlsl) compiles, and evaluates to what
// the library computes: GLSL runs as a compute shader on Mesa's llvmpipe
// (the renderer's EGL context), HLSL goes through glslang's HLSL front end.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "render/render_gl.h"
#include "shbake/core/error.h"
#include "shbake/core/sh.h"
#include "shbake/lighting/basis.h"
#include "shbake/lighting/coefficients.h"
#include "shbake/lighting/matrix.h"
#include "shbake/quality/quality.h"
#include "test_util.h"

using namespace shbake;

namespace {

// Lighting with every coefficient non-zero, magnitudes from 1e-20 to 1e20
// (the literals' exponents) and two lights.
SHCoefficients lighting(int lmax) {
    SHCoefficients sh;
    sh.lmax = lmax;
    sh.rgb.resize(shCount(lmax));
    for (int i = 0; i < shCount(lmax); ++i)
        for (int c = 0; c < 3; ++c) sh.rgb[i][c] = (i % 3 == 1 ? -1 : 1) * (1.5 + 0.25 * c + 0.1 * i);
    if (lmax >= 4) {
        sh.rgb[shCount(lmax) - 1] = {1e-20, -3e-12, 4e20};
        sh.rgb[5] = {-7e15, 1, 0};
    }
    DirectionalLight a, b;
    a.direction = normalized({0.2, 0.9, -0.4});
    a.irradiance = {3, 2.5, 2};
    b.direction = normalized({-0.7, 0.1, 0.7});
    b.irradiance = {0.5, 10, 0.25};
    sh.lights = {a, b};
    return sh;
}

// Runs `code` (shbake's output) with `body`, a compute shader body that
// writes out[i] for i < count, and returns out.
std::vector<std::array<float, 4>> runGlsl(const std::string& code, const std::string& body, int count) {
    static gl::Context context(1);
    const std::string source = "#version 430\nlayout(local_size_x = 1) in;\n"
                               "layout(std430, binding = 0) buffer Out { vec4 result[]; };\n" +
                               code + "\nvoid main() {\n    int i = int(gl_GlobalInvocationID.x);\n" + body + "\n}\n";
    const gl::Program program = gl::program("output", {{GL_COMPUTE_SHADER, source}});
    GLuint buffer = 0;
    glCreateBuffers(1, &buffer);
    glNamedBufferStorage(buffer, GLsizeiptr(count * 16), nullptr, GL_DYNAMIC_STORAGE_BIT);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, buffer);
    glUseProgram(program.id);
    glDispatchCompute(GLuint(count), 1, 1);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    std::vector<std::array<float, 4>> out(std::size_t(count), {0, 0, 0, 0});
    glGetNamedBufferSubData(buffer, 0, GLsizeiptr(count * 16), out.data());
    glDeleteBuffers(1, &buffer);
    glDeleteProgram(program.id);
    gl::check("shader output test");
    return out;
}

// The normals as a GLSL array NORMALS[n].
std::string normalsGlsl(const std::vector<Vec3>& normals) {
    std::string s = "const vec3 NORMALS[" + std::to_string(normals.size()) + "] = vec3[](";
    for (std::size_t i = 0; i < normals.size(); ++i)
        s += (i ? ", " : "") + std::string("vec3(") + std::to_string(normals[i][0]) + ", " + std::to_string(normals[i][1]) +
             ", " + std::to_string(normals[i][2]) + ")";
    return s + ");\n";
}

// The GLSL side reads NORMALS as written by std::to_string (6 decimals):
// the reference uses the same rounded normal.
Vec3 rounded(const Vec3& n) {
    return {std::stod(std::to_string(n[0])), std::stod(std::to_string(n[1])), std::stod(std::to_string(n[2]))};
}

// float32: a 9-significant-digit literal rounds to 2^-24 relative; the
// shaders' few float operations add a few ulps of the largest term.
constexpr double kFloatLiteral = 1.2e-7;
constexpr double kFloatEval = 2e-6;

}  // namespace

TEST(ShaderOutput, GlslCoefficientsAndLightsAreTheValues) {
    for (int lmax : {2, 8}) {
        const SHCoefficients sh = lighting(lmax);
        const int n = shCount(lmax);
        const auto out = runGlsl(toGlsl(sh),
                                 "    if (i < SH_LMAX * 0 + " + std::to_string(n) + ") result[i] = vec4(SH_COEFFS[i], float(SH_LMAX));\n"
                                 "    else { int k = i - " + std::to_string(n) + "; result[i] = k < SHBAKE_LIGHT_COUNT ? "
                                 "vec4(SHBAKE_LIGHT_IRRADIANCE[k], 0.0) : vec4(SHBAKE_LIGHT_DIRECTION[k - SHBAKE_LIGHT_COUNT], 0.0); }",
                                 n + 4);
        for (int i = 0; i < n; ++i) {
            EXPECT_EQ(out[i][3], float(lmax));
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(out[i][c], sh.rgb[i][c], kFloatLiteral * std::abs(sh.rgb[i][c])) << lmax << " " << i << " " << c;
        }
        for (int k = 0; k < 2; ++k)
            for (int c = 0; c < 3; ++c) {
                EXPECT_NEAR(out[n + k][c], sh.lights[k].irradiance[c], kFloatLiteral * sh.lights[k].irradiance[c]);
                EXPECT_NEAR(out[n + 2 + k][c], sh.lights[k].direction[c], kFloatLiteral);
            }
    }
}

TEST(ShaderOutput, GlslMatricesEvaluateTheIrradiance) {
    const SHCoefficients sh = lighting(2);
    const IrradianceMatrices m = irradianceMatrices(sh);
    const std::vector<Vec3> normals = fibonacciSphere(32);
    const auto out = runGlsl(matrixToGlsl(m) + normalsGlsl(normals),
                             "    vec4 n = vec4(NORMALS[i], 1.0);\n"
                             "    result[i] = vec4(dot(n, SH_IRRADIANCE_R * n), dot(n, SH_IRRADIANCE_G * n), dot(n, SH_IRRADIANCE_B * n), 0.0);",
                             int(normals.size()));
    double scale = 0;
    for (const Vec3& n : normals) scale = std::max(scale, std::abs(evalMatrix(m.rgb[0], n[0], n[1], n[2])));
    for (std::size_t i = 0; i < normals.size(); ++i) {
        const Vec3 n = rounded(normals[i]);
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(out[i][c], evalMatrix(m.rgb[c], n[0], n[1], n[2]), kFloatEval * 10 * scale) << i << " " << c;
    }
}

TEST(ShaderOutput, GlslBasesEvaluateBasisIrradiance) {
    const std::vector<Vec3> normals = fibonacciSphere(32);
    std::vector<Vec3> at;
    for (const Vec3& n : normals) at.push_back(normalized(rounded(n)));
    for (LightingBasis basis : {LightingBasis::L1Geomerics, LightingBasis::Zh3, LightingBasis::Zh3Hallucinated, LightingBasis::Zh3Fitted}) {
        const BasisLighting b = toBasis(lighting(2), basis);
        const auto out = runGlsl(basisToGlsl(b) + normalsGlsl(normals),
                                 "    result[i] = vec4(shbakeIrradiance(NORMALS[i]), 0.0);", int(normals.size()));
        const std::vector<RGB> want = basisIrradiance(b, at);
        double scale = 0;
        for (const RGB& e : want) scale = std::max({scale, std::abs(e[0]), std::abs(e[1]), std::abs(e[2])});
        for (std::size_t i = 0; i < normals.size(); ++i)
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(out[i][c], want[i][c], kFloatEval * scale) << basisName(basis) << " " << i << " " << c;
    }
}

// The harness sees a compile error: the C literal bug of an earlier version
// ("3f") in GLSL.
TEST(ShaderOutput, ACompileErrorIsReported) {
    EXPECT_THROW(runGlsl("const float k = 3f;\n", "    result[i] = vec4(k);", 1), Error);
}

// HLSL has no runtime here: glslang's HLSL front end compiles a pixel shader
// that uses every matrix and light.
TEST(ShaderOutput, HlslMatricesCompile) {
    const std::string dir = test::tempDir("shader_hlsl");
    SHCoefficients sh = lighting(2);
    const std::string code = matrixToHlsl(irradianceMatrices(sh)) + lightsCode(sh.lights, LightsStyle::Hlsl);
    auto compiles = [&](const std::string& name, const std::string& text) {
        const std::string file = dir + "/" + name + ".hlsl";
        std::ofstream(file) << text;
        return std::system(("glslangValidator -D -V -S frag -e main -o " + file + ".spv " + file + " > " + file + ".log 2>&1").c_str()) == 0;
    };
    ASSERT_TRUE(compiles("matrices",
                         code + "float4 main(float3 n : NORMAL) : SV_Target {\n    float4 v = float4(normalize(n), 1.0);\n"
                                "    float3 e = float3(dot(v, mul(SH_IRRADIANCE_R, v)), dot(v, mul(SH_IRRADIANCE_G, v)), dot(v, mul(SH_IRRADIANCE_B, v)));\n"
                                "    for (int i = 0; i < SHBAKE_LIGHT_COUNT; ++i) e += SHBAKE_LIGHT_IRRADIANCE[i] * max(dot(n, SHBAKE_LIGHT_DIRECTION[i]), 0.0);\n"
                                "    return float4(e, 1.0);\n}\n"))
        << "glslangValidator (Debian's glslang-tools) rejects matrix --format hlsl; see " << dir << "/matrices.hlsl.log";
    EXPECT_FALSE(compiles("broken", code + "float4 main() : SV_Target { return SH_IRRADIANCE_Q[0]; }\n"));
}
