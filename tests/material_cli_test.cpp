// `prt --brdf material` and `evaluate` with the material extensions the
// glossy BRDF reads (brdf.h): KHR_materials_ior and KHR_materials_specular,
// end to end through the binary. The material is edited into a .gltf copy
// of the sample Suzanne (written by prt itself, its buffer embedded).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>
#include <functional>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenImageIO/imageio.h>

#include "fixtures.h"
#include "process.h"
#include "test_util.h"

using nlohmann::json;
using shbake::test::readFile;
using shbake::test::writeFile;

namespace {

using Result = shbake::test::RunResult;
Result cli(const std::vector<std::string>& args) { return shbake::test::runShbake(args); }

std::vector<float> readRgba(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) throw std::runtime_error("cannot open " + path);
    std::vector<float> px(std::size_t(in->spec().width) * in->spec().height * 4, 0.0f);
    if (in->spec().nchannels != 4 || !in->read_image(0, 0, 0, 4, OIIO::TypeFloat, px.data()))
        throw std::runtime_error("cannot read " + path + " as RGBA");
    return px;
}

// Σ |a − b| / Σ |b| over the RGB of the pixels the mesh covers (alpha 1 in b).
double relativeL1(const std::vector<float>& a, const std::vector<float>& b) {
    double num = 0, den = 0;
    for (std::size_t p = 0; p + 3 < b.size(); p += 4) {
        if (b[p + 3] < 1) continue;
        for (int c = 0; c < 3; ++c) num += std::abs(double(a[p + c]) - b[p + c]), den += std::abs(double(b[p + c]));
    }
    return den > 0 ? num / den : INFINITY;
}

class MaterialCli : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir_ = shbake::test::tempDir("material-cli");
        const Result r = cli({"-q", "prt", shbake::test::samplePath("suzanne-draco.glb"), "-o", dir_ + "/base.gltf",
                              "--transfer", "unshadowed", "--lmax", "1"});
        ASSERT_EQ(r.status, 0) << r;
    }
    // base.gltf with its material's roughness/metallic and `extensions`, as NAME.gltf.
    static std::string withMaterial(const std::string& name, double roughness, double metallic, const json& extensions) {
        json doc = json::parse(readFile(dir_ + "/base.gltf"));
        json& m = doc["materials"][0];
        m["pbrMetallicRoughness"] = {{"roughnessFactor", roughness}, {"metallicFactor", metallic}};
        if (!extensions.empty()) {
            m["extensions"] = extensions;
            for (const auto& e : extensions.items()) doc["extensionsUsed"].push_back(e.key());
        }
        const std::string path = dir_ + "/" + name + ".gltf";
        writeFile(path, doc.dump());
        return path;
    }
    // prt MESH --brdf BRDF (unshadowed, lmax 3) then evaluate (64², the SH
    // background, 4 samples a pixel): the image's RGBA.
    static std::vector<float> bakeAndRender(const std::string& mesh, const std::string& brdf) {
        const std::string baked = mesh + "." + brdf + ".glb", image = mesh + "." + brdf + ".exr";
        const Result p = cli({"-q", "prt", mesh, "-o", baked, "--brdf", brdf, "--transfer", "unshadowed", "--lmax", "3"});
        EXPECT_EQ(p.status, 0) << p;
        const Result e = cli({"-q", "evaluate", baked, "--light", shbake::test::samplePath("sky.exr"), "--size", "64x64",
                              "--background", "transparent", "--yaw", "30", "-o", image});
        EXPECT_EQ(e.status, 0) << e;
        return readRgba(image);
    }
    static std::string dir_;
};
std::string MaterialCli::dir_;

// KHR_materials_specular's specularFactor 0 on a dielectric (F0 = F90 = 0)
// leaves the Lambertian c_diff/π, which the glossy path must render as the
// diffuse path renders --brdf lambert (unshadowed, the same lmax: both are
// Σ L_i ∫ Y_i cos/π, band-limited alike). Tolerance 1e-3: float32 matrices
// and the GL interpolation; measured 3e-7. Negative control: the same
// material without the extension (specularFactor 1) renders more than 2%
// away from Lambert (measured 3.0%), and so does a renderer that ignores
// the extension.
TEST_F(MaterialCli, SpecularFactorZeroRendersAsLambert) {
    const std::string none = withMaterial("specular0", 0.5, 0.0, {{"KHR_materials_specular", {{"specularFactor", 0.0}}}});
    const std::string plain = withMaterial("plain", 0.5, 0.0, json::object());
    const std::vector<float> glossy = bakeAndRender(none, "material");
    const std::vector<float> lambert = bakeAndRender(none, "lambert");
    const std::vector<float> ggx = bakeAndRender(plain, "material");
    const double same = relativeL1(glossy, lambert), apart = relativeL1(ggx, lambert);
    std::printf("specularFactor 0 vs lambert: %.2e; specularFactor 1 vs lambert: %.4f\n", same, apart);
    EXPECT_LT(same, 1e-3);
    EXPECT_GT(apart, 0.02);
}

// The bake states the extensions' values and the equation, with the
// fourth lobe (s/π, w_3 = c_diff (1 − F90)) when F90 < 1; a colored
// specular at ior 2.4 renders differently from the plain material (F0 =
// (1.4/3.4)² × colour × 0.5 = 0.017, 0.085, 0.051 against 0.04, F90 0.5
// against 1): measured 2.6% apart (relativeL1), so more than 1%.
TEST_F(MaterialCli, BakeStatesIorAndSpecular) {
    const json exts = {{"KHR_materials_specular", {{"specularFactor", 0.5}, {"specularColorFactor", {0.2, 1.0, 0.6}}}},
                       {"KHR_materials_ior", {{"ior", 2.4}}}};
    const std::string mesh = withMaterial("coloured", 0.4, 0.0, exts);
    const Result p = cli({"-q", "prt", mesh, "-o", dir_ + "/coloured.gltf.out.gltf", "--brdf", "material", "--transfer",
                          "unshadowed", "--lmax", "2"});
    ASSERT_EQ(p.status, 0) << p;
    const json doc = json::parse(readFile(dir_ + "/coloured.gltf.out.gltf"));
    const json& brdf = doc["meshes"][0]["primitives"][0]["extras"]["shbake"]["brdf"];
    EXPECT_EQ(brdf["model"], "material");
    EXPECT_DOUBLE_EQ(brdf["ior"].get<double>(), 2.4f);  // the loader keeps float32, as glTF's factors are
    EXPECT_DOUBLE_EQ(brdf["specularFactor"].get<double>(), 0.5);
    EXPECT_DOUBLE_EQ(brdf["specularColorFactor"][0].get<double>(), 0.2f);
    EXPECT_EQ(brdf["lobes"].size(), 4u);
    EXPECT_NE(brdf["equation"].get<std::string>().find("f0_d = min(((ior - 1)/(ior + 1))^2 specularColorFactor, 1) specularFactor"),
              std::string::npos);
    const std::vector<float> coloured = bakeAndRender(mesh, "material");
    const std::vector<float> plain = bakeAndRender(withMaterial("plain4", 0.4, 0.0, json::object()), "material");
    EXPECT_GT(relativeL1(coloured, plain), 0.01);
}

// --lmax auto with --brdf material: the smallest lmax whose BRDF truncation
// error (brdf.h: chooseGlossyLmax) meets --tolerance, stated on stderr and
// in the metadata, the bake at that lmax; a sharper material needs more
// bands at the same tolerance (at 30%: roughness 0.8 needs lmax 2, its
// e(1), e(2) = 44%, 27% in brdf_test; roughness 0.6 lmax 6).
TEST_F(MaterialCli, LmaxAutoChoosesByTheBrdfError) {
    int chosen[2] = {0, 0}, k = 0;
    for (double roughness : {0.8, 0.6}) {
        const std::string mesh = withMaterial("auto" + std::to_string(k), roughness, 1.0, json::object());
        const std::string out = mesh + ".auto.gltf";
        const Result r = cli({"prt", mesh, "-o", out, "--brdf", "material", "--transfer", "unshadowed", "--lmax", "auto",
                              "--tolerance", "0.3"});
        ASSERT_EQ(r.status, 0) << r;
        EXPECT_NE(r.err.find("lmax auto: lmax "), std::string::npos) << r;
        const json c = json::parse(readFile(out))["meshes"][0]["primitives"][0]["extras"]["shbake"];
        const json& a = c["lmax_auto"];
        chosen[k++] = c["lmax"].get<int>();
        EXPECT_EQ(a["lmax"], c["lmax"]);
        EXPECT_EQ(a["met"], true);
        EXPECT_LE(a["error"].get<double>(), 0.3);
        ASSERT_EQ(a["tried"].size(), std::size_t(c["lmax"].get<int>() + 1));
        if (c["lmax"].get<int>() > 0) {
            EXPECT_GT(a["tried"][c["lmax"].get<int>() - 1]["error"].get<double>(), 0.3);
        }
        EXPECT_NE(a["measure"].get<std::string>().find("BRDF"), std::string::npos);
    }
    std::printf("--lmax auto --tolerance 0.3: roughness 0.8 -> lmax %d, roughness 0.6 -> lmax %d\n", chosen[0], chosen[1]);
    EXPECT_GT(chosen[1], chosen[0]);
}

// Values outside the extensions' schemas are one-line errors naming the
// material and the member, before anything is written.
TEST_F(MaterialCli, RefusesOutOfRangeExtensions) {
    const std::vector<std::pair<json, std::string>> cases = {
        {{{"KHR_materials_ior", {{"ior", 0.5}}}}, "materials[0].extensions.KHR_materials_ior.ior is 0.5, not 0 or >= 1"},
        {{{"KHR_materials_specular", {{"specularFactor", 1.5}}}},
         "materials[0].extensions.KHR_materials_specular.specularFactor is 1.5, outside 0..1"},
        {{{"KHR_materials_specular", {{"specularColorFactor", {1, -1, 1}}}}},
         "materials[0].extensions.KHR_materials_specular.specularColorFactor[1] is -1, below 0"},
        {{{"KHR_materials_specular", {{"specularColorFactor", {1, 1}}}}}, "materials[0].extensions.KHR_materials_specular.specularColorFactor is not three numbers"}};
    int k = 0;
    for (const auto& [ext, cause] : cases) {
        const std::string mesh = withMaterial("bad" + std::to_string(k++), 0.5, 0.0, ext);
        const Result r = cli({"prt", mesh, "-o", dir_ + "/bad.glb", "--brdf", "material"});
        EXPECT_EQ(r.status, 1) << r;
        EXPECT_NE(r.err.find(mesh + ": " + cause), std::string::npos) << r;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r;
        EXPECT_FALSE(std::ifstream(dir_ + "/bad.glb").good());
    }
}


// KHR_materials_anisotropy (brdf.h, tangent_frame.h) end to end: a UV
// sphere written here (16 × 32, TEXCOORD_0 = (φ/2π, θ/π), with TANGENT =
// ∂p/∂φ when `tangents`), a rough metal with anisotropy.
std::string anisotropicSphere(const std::string& path, double strength, double rotation, bool uvs, bool tangents) {
    constexpr double kPi = std::numbers::pi;
    const int rings = 16, segments = 32;
    std::vector<float> pos, nrm, uv, tan;
    std::vector<std::uint32_t> idx;
    for (int i = 0; i <= rings; ++i)
        for (int j = 0; j <= segments; ++j) {
            const double th = kPi * i / rings, ph = 2 * kPi * j / segments;
            const float n[3] = {float(std::sin(th) * std::cos(ph)), float(std::cos(th)), float(std::sin(th) * std::sin(ph))};
            pos.insert(pos.end(), n, n + 3), nrm.insert(nrm.end(), n, n + 3);
            uv.insert(uv.end(), {float(double(j) / segments), float(double(i) / rings)});
            tan.insert(tan.end(), {float(-std::sin(ph)), 0.0f, float(std::cos(ph)), 1.0f});
        }
    auto at = [&](int i, int j) { return std::uint32_t(i * (segments + 1) + j); };
    for (int i = 0; i < rings; ++i)
        for (int j = 0; j < segments; ++j) {
            if (i > 0) idx.insert(idx.end(), {at(i, j), at(i, j + 1), at(i + 1, j)});
            if (i < rings - 1) idx.insert(idx.end(), {at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)});
        }
    std::string bin;
    json views = json::array(), accessors = json::array(), attributes;
    const std::size_t count = pos.size() / 3;
    auto add = [&](const void* data, std::size_t bytes, const json& accessor) {
        views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}});
        bin.append(static_cast<const char*>(data), bytes);
        json a = accessor;
        a["bufferView"] = views.size() - 1;
        accessors.push_back(a);
        return int(accessors.size() - 1);
    };
    attributes["POSITION"] = add(pos.data(), pos.size() * 4,
                                 {{"componentType", 5126}, {"count", count}, {"type", "VEC3"}, {"min", {-1, -1, -1}}, {"max", {1, 1, 1}}});
    attributes["NORMAL"] = add(nrm.data(), nrm.size() * 4, {{"componentType", 5126}, {"count", count}, {"type", "VEC3"}});
    if (uvs) attributes["TEXCOORD_0"] = add(uv.data(), uv.size() * 4, {{"componentType", 5126}, {"count", count}, {"type", "VEC2"}});
    if (tangents) attributes["TANGENT"] = add(tan.data(), tan.size() * 4, {{"componentType", 5126}, {"count", count}, {"type", "VEC4"}});
    const int indices = add(idx.data(), idx.size() * 4, {{"componentType", 5125}, {"count", idx.size()}, {"type", "SCALAR"}});
    json material = {{"pbrMetallicRoughness", {{"roughnessFactor", 0.4}, {"metallicFactor", 1.0}}}};
    if (strength >= 0)
        material["extensions"] = {{"KHR_materials_anisotropy", {{"anisotropyStrength", strength}, {"anisotropyRotation", rotation}}}};
    const json doc = {{"asset", {{"version", "2.0"}}},
                      {"extensionsUsed", strength >= 0 ? json::array({"KHR_materials_anisotropy"}) : json::array()},
                      {"scene", 0},
                      {"scenes", {{{"nodes", {0}}}}},
                      {"nodes", {{{"mesh", 0}}}},
                      {"materials", {material}},
                      {"meshes", {{{"primitives", {{{"attributes", attributes}, {"indices", indices}, {"material", 0}}}}}}},
                      {"buffers", {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + shbake::fixtures::base64(bin)}}}},
                      {"bufferViews", views},
                      {"accessors", accessors}};
    writeFile(path, doc.dump());
    return path;
}

// The bake states the anisotropy, the tangent source (TANGENT when present,
// else TEXCOORD_0) and the anisotropic lobes; evaluate renders it
// differently from the isotropic material (α_t 0.46 against α 0.16 under
// sky.exr's sun: measured 44% apart at lmax 2, 32², relativeL1; bound 10%) and nearly the
// same whichever source gave the tangents (TANGENT = ∂p/∂φ against the UVs'
// summed ∂p/∂u, up to 0.1 rad apart near the poles: measured 0.15% apart,
// bound 1%).
TEST_F(MaterialCli, AnisotropyIsBakedStatedAndRendered) {
    std::vector<std::vector<float>> images;
    for (const auto& [name, strength, tangents] :
         {std::tuple{"aniso-uv", 0.6, false}, {"aniso-tangent", 0.6, true}, {"aniso-none", -1.0, false}}) {
        const std::string mesh = anisotropicSphere(dir_ + "/" + name + ".gltf", strength, 0.0, true, tangents);
        const std::string baked = mesh + ".out.gltf", image = mesh + ".exr";
        const Result p = cli({"-q", "prt", mesh, "-o", baked, "--brdf", "material", "--transfer", "unshadowed", "--lmax", "2"});
        ASSERT_EQ(p.status, 0) << p;
        const json brdf = json::parse(readFile(baked))["meshes"][0]["primitives"][0]["extras"]["shbake"]["brdf"];
        if (strength > 0) {
            EXPECT_DOUBLE_EQ(brdf["anisotropyStrength"].get<double>(), 0.6f) << brdf;
            EXPECT_DOUBLE_EQ(brdf["anisotropyRotation"].get<double>(), 0.0) << brdf;
            EXPECT_EQ(brdf["tangentSource"], tangents ? "TANGENT" : "TEXCOORD_0") << brdf;
            EXPECT_NE(brdf["lobes"][1].get<std::string>().find("D_GGX_anisotropic"), std::string::npos) << brdf;
            EXPECT_TRUE(brdf.contains("anisotropyEquation")) << brdf;
        } else {
            EXPECT_EQ(brdf["anisotropyStrength"], 0.0) << brdf;
            EXPECT_EQ(brdf["tangentSource"], "none") << brdf;
        }
        const Result e = cli({"-q", "evaluate", baked, "--light", shbake::test::samplePath("sky.exr"), "--size", "32x32",
                              "--background", "transparent", "--yaw", "30", "-o", image});
        ASSERT_EQ(e.status, 0) << e;
        images.push_back(readRgba(image));
    }
    const double sources = relativeL1(images[0], images[1]), apart = relativeL1(images[0], images[2]);
    std::printf("anisotropy 0.6: TEXCOORD_0 vs TANGENT frames %.4f apart, anisotropic vs isotropic %.4f\n", sources, apart);
    EXPECT_LT(sources, 0.01);
    EXPECT_GT(apart, 0.1);
}

// evaluate refuses glossy transfer whose anisotropy is not the material's
// (the file edited after the bake, or a bake without the members) or is
// malformed: one line naming the file and the primitive, no image.
TEST_F(MaterialCli, EvaluateRefusesStaleAnisotropy) {
    const std::string mesh = anisotropicSphere(dir_ + "/stale.gltf", 0.6, 0.0, true, false), baked = mesh + ".out.gltf";
    const Result p = cli({"-q", "prt", mesh, "-o", baked, "--brdf", "material", "--transfer", "unshadowed", "--lmax", "2"});
    ASSERT_EQ(p.status, 0) << p;
    const json doc = json::parse(readFile(baked));
    const std::vector<std::pair<std::function<void(json&)>, std::string>> edits = {
        {[](json& d) { d["materials"][0]["extensions"]["KHR_materials_anisotropy"]["anisotropyStrength"] = 0.3; },
         "glossy transfer baked with anisotropyStrength 0.6, anisotropyRotation 0; the material has 0.3, 0: bake again"},
        {[](json& d) { d["meshes"][0]["primitives"][0]["extras"]["shbake"]["brdf"].erase("anisotropyStrength"); },
         "glossy transfer baked without KHR_materials_anisotropy, but the material has anisotropyStrength 0.6: bake again"},
        {[](json& d) { d["meshes"][0]["primitives"][0]["extras"]["shbake"]["brdf"]["anisotropyStrength"] = 2; },
         "brdf.anisotropyStrength is not a number in 0..1"},
        {[](json& d) { d["meshes"][0]["primitives"][0]["extras"]["shbake"]["brdf"]["tangentSource"] = "TANGENT"; },
         "tangent frame was baked from TANGENT, the primitive's now comes from TEXCOORD_0: bake again"}};
    int k = 0;
    for (const auto& [edit, cause] : edits) {
        json d = doc;
        edit(d);
        const std::string path = dir_ + "/stale" + std::to_string(k++) + ".gltf", image = path + ".exr";
        writeFile(path, d.dump());
        const Result e = cli({"evaluate", path, "--light", shbake::test::samplePath("sky.exr"), "--size", "16x16", "-o", image});
        EXPECT_EQ(e.status, 1) << e;
        EXPECT_NE(e.err.find(path + ": meshes[0].primitives[0]"), std::string::npos) << e;
        EXPECT_NE(e.err.find(cause), std::string::npos) << e;
        EXPECT_EQ(std::count(e.err.begin(), e.err.end(), '\n'), 1) << e;
        EXPECT_FALSE(std::ifstream(image).good());
    }
}

// prt refuses anisotropy outside 0..1 and a primitive with neither TANGENT
// nor TEXCOORD_0 (issue 15 item 7): one line, nothing written.
TEST_F(MaterialCli, RefusesAnisotropyWithoutATangentFrame) {
    const std::vector<std::pair<std::string, std::string>> cases = {
        {anisotropicSphere(dir_ + "/strong.gltf", 1.5, 0.0, true, false),
         "materials[0].extensions.KHR_materials_anisotropy.anisotropyStrength is 1.5, outside 0..1"},
        {anisotropicSphere(dir_ + "/bare.gltf", 0.5, 0.0, false, false),
         "meshes[0].primitives[0]: KHR_materials_anisotropy needs a tangent frame, and the primitive has neither TANGENT nor TEXCOORD_0"}};
    for (const auto& [mesh, cause] : cases) {
        const Result r = cli({"prt", mesh, "-o", dir_ + "/refused.glb", "--brdf", "material"});
        EXPECT_EQ(r.status, 1) << r;
        EXPECT_NE(r.err.find(mesh + ": " + cause), std::string::npos) << r;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r;
        EXPECT_FALSE(std::ifstream(dir_ + "/refused.glb").good());
    }
}

}  // namespace
