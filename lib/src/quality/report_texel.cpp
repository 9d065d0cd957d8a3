#include "shbake/quality/report_texel.h"

#include <chrono>
#include <algorithm>
#include <cstdio>

#include "shbake/quality/quality.h"
#include "shbake/transfer/raytrace.h"
#include "shbake/core/sh.h"

namespace shbake {
namespace {

// The lit RGB of every baked texel of `values` (TransferResult layout).
void litTexels(const std::vector<float>& values, int lmax, const SHCoefficients& lighting, std::vector<RGB>& out) {
    const std::size_t n = std::size_t(shCount(lmax)), used = std::min<std::size_t>(n, lighting.rgb.size());
    out.assign(values.size() / n, RGB{0, 0, 0});
    for (std::size_t s = 0; s < out.size(); ++s)
        for (std::size_t i = 0; i < used; ++i)
            for (int c = 0; c < 3; ++c) out[s][c] += lighting.rgb[i][c] * values[s * n + i];
}

}  // namespace

TexelErrorTable measureTexels(const Scene& scene, const SHCoefficients& lighting, const TexelReportOptions& options) {
    TexelErrorTable table;
    table.mesh = scene.path, table.size = options.texel.size, table.lmax = options.lmax;
    std::vector<char> receivers(scene.primitives.size());
    for (std::size_t p = 0; p < scene.primitives.size(); ++p) receivers[p] = texelUvSet(scene.primitives[p], options.texel.uvSet) >= 0;
    std::vector<TriangleMeshView> views;
    for (const ScenePrimitive& p : scene.primitives) views.push_back({p.positions, p.triangles});
    const RayTracer tracer(views);
    const TexelSamples texels = texelSamples(scene, receivers, options.texel, options.lmax, 1);
    table.texels = texels.samples.size();
    TransferSettings settings;
    settings.mode = TransferMode::Shadowed;
    settings.lmax = options.lmax;
    settings.seed = options.seed + 1;  // the reference's directions differ from the measured bakes'
    settings.rays = options.referenceRays;
    std::vector<RGB> reference, lit;
    litTexels(computeTransfer(tracer, texels.samples, nullptr, settings).values, options.lmax, lighting, reference);
    settings.seed = options.seed;
    for (int rays : options.rays) {
        settings.rays = rays;
        const auto t0 = std::chrono::steady_clock::now();
        const TexelSamples sampled = texelSamples(scene, receivers, options.texel, options.lmax, 1);
        TransferResult t = computeTransfer(tracer, sampled.samples, nullptr, settings);
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        for (int bits : {8, 16}) {
            TexelErrorRow row;
            row.rays = rays, row.bits = bits, row.seconds = seconds;
            // The written values: every atlas quantised, then decoded at its baked texels.
            TransferResult written = t;
            for (const TexelAtlas& a : sampled.atlases) {
                std::vector<std::uint8_t> filled;
                const std::vector<float> image = texelImage(a, t, kTexelDilation, &filled);
                TexelLayout layout;
                layout.lmax = t.lmax, layout.channels = 1, layout.size = a.size, layout.bits = bits, layout.uvSet = a.uvSet;
                for (std::uint8_t& f : filled) f = f == 1;
                const PackedTexels packed = packTexels(layout, image, filled);
                row.quantisation = std::max(row.quantisation, packed.maxError);
                const std::size_t n = std::size_t(layout.coefficients());
                for (std::size_t k = 0; k < a.texelSample.size(); ++k) {
                    if (a.texelSample[k] < 0) continue;
                    for (const PackedTexelImage& img : packed.images) {
                        for (std::size_t e = 0; e < 4 && img.firstCoefficient + e < n; ++e)
                            written.values[(a.first + std::size_t(a.texelSample[k])) * n + img.firstCoefficient + e] =
                                float(decodeTexel(layout, img, int(e), img.codes[k * 4 + e]));
                    }
                }
                for (const PackedTexelImage& img : packed.images)
                    row.pngBytes += encodeTexelPng(a.size, a.size, bits, img.codes).size();
            }
            litTexels(written.values, t.lmax, lighting, lit);
            row.error = luminanceError(lit, reference);
            table.rows.push_back(row);
        }
    }
    return table;
}

std::string texelReportText(const TexelErrorTable& table) {
    std::string s = "Per-texel transfer of " + table.mesh + ": shadowed, lmax " + std::to_string(table.lmax) + ", " +
                    std::to_string(table.size) + "x" + std::to_string(table.size) + " images, " + std::to_string(table.texels) +
                    " baked texels; error of the written texels' lit luminance against an unquantised reference bake\n";
    char line[160];
    std::snprintf(line, sizeof line, "%6s %5s %10s %10s %10s %10s %12s %12s\n", "rays", "bits", "seconds", "mean", "rms", "max",
                  "png_bytes", "quantisation");
    s += line;
    for (const TexelErrorRow& r : table.rows) {
        std::snprintf(line, sizeof line, "%6d %5d %10.3f %9.3f%% %9.3f%% %9.3f%% %12llu %12.3g\n", r.rays, r.bits, r.seconds,
                      100 * r.error.mean, 100 * r.error.rms, 100 * r.error.max, static_cast<unsigned long long>(r.pngBytes),
                      r.quantisation);
        s += line;
    }
    return s;
}

nlohmann::ordered_json texelReportJson(const TexelErrorTable& table) {
    nlohmann::ordered_json j;
    j["path"] = table.mesh;
    j["transfer"] = "shadowed";
    j["lmax"] = table.lmax;
    j["size"] = table.size;
    j["texels"] = table.texels;
    j["error"] = "of the written texels' lit luminance (quantised, decoded) against an unquantised reference bake";
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    for (const TexelErrorRow& r : table.rows)
        rows.push_back({{"rays", r.rays},
                        {"bits", r.bits},
                        {"seconds", r.seconds},
                        {"luminance", {{"mean", r.error.mean}, {"rms", r.error.rms}, {"max", r.error.max}}},
                        {"png_bytes", r.pngBytes},
                        {"quantisation", r.quantisation}});
    j["rows"] = rows;
    return j;
}

}  // namespace shbake
