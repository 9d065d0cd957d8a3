#include "shbake/mesh/gltf_lights.h"

#include <algorithm>
#include <cmath>

#include "shbake/core/error.h"
#include "shbake/lighting/prefilter.h"
#include "shbake/mesh/texel_format.h"
#include "shbake/probe/layout.h"

namespace shbake {

using nlohmann::json;

namespace {

constexpr const char* kIbl = "EXT_lights_image_based";
constexpr const char* kPunctual = "KHR_lights_punctual";

// shbake's basis → Babylon's, and E(x, y, z) → E(−x, y, z) (gltf_lights.h).
constexpr std::array<double, 9> kBabylonSign = {1, -1, 1, 1, -1, -1, 1, 1, 1};

// The direction Babylon's lookup direction d stands for in the glTF frame.
Vec3 mirrored(const Vec3& d) { return {-d[0], d[1], d[2]}; }

}  // namespace

std::array<unsigned char, 4> encodeRgbd(float r, float g, float b) {
    const double m = std::max({double(r), double(g), double(b), 1e-30});
    const double D = std::min(std::floor(std::max(255.0 / m, 1.0)), 255.0) / 255.0;
    auto code = [](double v) { return (unsigned char)std::lround(255 * std::clamp(v, 0.0, 1.0)); };
    auto gamma = [&](float c) { return code(std::pow(std::max(0.0, double(c)) * D, 1 / 2.2)); };
    return {gamma(r), gamma(g), gamma(b), code(D)};
}

ImageBasedLight imageBasedLight(const SHCoefficients& radiance, const ProbeTexels& texels, int size,
                                const ProbeTexels* correction) {
    if (size < kIblMinSize || size > kMaxIblSize || (size & (size - 1)) != 0)
        throw Error("", "the image-based light's size must be a power of two from " + std::to_string(kIblMinSize) + " to " +
                            std::to_string(kMaxIblSize) + ", not " + std::to_string(size));
    if (radiance.lmax < 2 || radiance.quantity != Quantity::Radiance)
        throw Error("", "EXT_lights_image_based needs radiance coefficients up to lmax 2");
    ImageBasedLight ibl;
    ibl.size = size;
    const double Ahat[3] = {3.14159265358979323846, 2 * 3.14159265358979323846 / 3, 3.14159265358979323846 / 4};
    for (int i = 0; i < 9; ++i) {
        const int l = i == 0 ? 0 : i < 4 ? 1 : 2;
        for (int c = 0; c < 3; ++c) ibl.irradianceCoefficients[i][c] = kBabylonSign[i] * Ahat[l] * radiance.rgb[i][c];
    }
    int mips = 1;
    while ((size >> (mips - 1)) > kIblMinSize) ++mips;
    for (int m = 0; m < mips; ++m) {
        const int n = size >> m;
        const double alpha = mips == 1 ? 1.0 : std::pow(double(size), double(m) / (mips - 1) - 1);
        ibl.alpha.push_back(alpha);
        std::vector<Vec3> dirs;
        dirs.reserve(std::size_t(6) * n * n);
        for (int f = 0; f < 6; ++f)
            for (int r = 0; r < n; ++r)
                for (int c = 0; c < n; ++c)
                    dirs.push_back(mirrored(cubeFaceDirection(f, 2 * (c + 0.5) / n - 1, 2 * (r + 0.5) / n - 1)));
        const std::vector<RGB> L = prefilterGgx(texels, alpha, dirs, correction);
        std::array<std::vector<float>, 6> faces;
        for (int f = 0; f < 6; ++f) {
            faces[f].resize(std::size_t(n) * n * 3);
            for (std::size_t k = 0; k < std::size_t(n) * n; ++k)
                for (int c = 0; c < 3; ++c) faces[f][k * 3 + c] = float(L[std::size_t(f) * n * n + k][c]);
        }
        ibl.faces.push_back(std::move(faces));
    }
    return ibl;
}

std::array<double, 4> rotationFromZ(const Vec3& to) {
    // q = (z × t, 1 + z·t) normalised; t = −z needs a half turn about +X.
    const double w = 1 + to[2];
    if (w < 1e-12) return {1, 0, 0, 0};
    const double x = -to[1], y = to[0], n = std::sqrt(x * x + y * y + w * w);
    return {x / n, y / n, 0, w / n};
}

GltfRootAdditions lightAdditions(const ImageBasedLight* ibl, const std::vector<DirectionalLight>& lights) {
    GltfRootAdditions root;
    json rootExtensions = json::object();
    if (ibl) {
        root.extensionsUsed.push_back(kIbl);
        for (const auto& mip : ibl->faces) {
            const int n = int(std::lround(std::sqrt(mip[0].size() / 3)));
            for (const std::vector<float>& face : mip) {
                std::vector<std::uint16_t> codes(std::size_t(n) * n * 4);
                for (std::size_t k = 0; k < std::size_t(n) * n; ++k) {
                    const auto rgbd = encodeRgbd(face[k * 3], face[k * 3 + 1], face[k * 3 + 2]);
                    for (int e = 0; e < 4; ++e) codes[k * 4 + e] = rgbd[e];
                }
                root.pngImages.push_back(encodeTexelPng(n, n, 8, codes));
            }
        }
        json sh = json::array();
        for (const RGB& c : ibl->irradianceCoefficients) sh.push_back({c[0], c[1], c[2]});
        json alphas = ibl->alpha;
        const int size = ibl->size;
        root.sceneExtensions[kIbl] = {{"light", 0}};
        rootExtensions[kIbl] = {{"lights", json::array({{{"name", "shbake"},
                                                         {"intensity", 1.0},
                                                         {"rotation", {0, 0, 0, 1}},
                                                         {"irradianceCoefficients", sh},
                                                         {"specularImageSize", size},
                                                         {"specularImages", json::array()},
                                                         {"extras", {{"shbake", {{"ggxAlphaPerMip", alphas},
                                                                                 {"conventions", "see shbake-prt(1), --ibl"}}}}}}})}};
    }
    if (!lights.empty()) {
        root.extensionsUsed.push_back(kPunctual);
        json list = json::array();
        for (std::size_t k = 0; k < lights.size(); ++k) {
            const DirectionalLight& l = lights[k];
            const double intensity = std::max({l.irradiance[0], l.irradiance[1], l.irradiance[2]});
            const double s = intensity > 0 ? 1 / intensity : 0;
            list.push_back({{"type", "directional"},
                            {"name", "shbake sun " + std::to_string(k)},
                            {"color", {l.irradiance[0] * s, l.irradiance[1] * s, l.irradiance[2] * s}},
                            {"intensity", std::max(intensity, 0.0)}});
            const auto q = rotationFromZ(normalized(l.direction));
            root.nodes.push_back({{"name", "shbake sun " + std::to_string(k)},
                                  {"rotation", {q[0], q[1], q[2], q[3]}},
                                  {"extensions", {{kPunctual, {{"light", int(k)}}}}}});
        }
        rootExtensions[kPunctual] = {{"lights", list}};
    }
    const std::size_t images = root.pngImages.size();
    root.extensions = [rootExtensions, images](int first) {
        json out = rootExtensions;
        if (out.contains(kIbl)) {
            json& faces = out[kIbl]["lights"][0]["specularImages"];
            for (std::size_t k = 0; k < images; k += 6) {
                json mip = json::array();
                for (std::size_t f = 0; f < 6; ++f) mip.push_back(first + int(k + f));
                faces.push_back(mip);
            }
        }
        return out;
    };
    return root;
}

}  // namespace shbake
