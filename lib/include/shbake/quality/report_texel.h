// `report PROBE MESH --per-texel`: what a per-texel bake (texel.h) of the
// mesh costs and how far its lit result is from a reference, per ray count
// and PNG depth: the error of B = Σ_i L_i T_i over the baked texels (the
// texels as written: quantised to 8 or 16 bits, decoded) against an
// unquantised bake with the reference ray count (Rec.709 luminance,
// relative, as luminanceError()), the images' PNG bytes and the bake time.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "shbake/lighting/coefficients.h"
#include "shbake/lighting/irradiance.h"
#include "shbake/mesh/scene.h"
#include "shbake/transfer/texel.h"

namespace shbake {

struct TexelReportOptions {
    TexelSettings texel;
    std::vector<int> rays{16, 64, 256};
    int referenceRays = 1024;
    int lmax = 2;
    std::uint64_t seed = 0;
};

struct TexelErrorRow {
    int rays = 0;
    int bits = 16;
    double seconds = 0;          // sampling and tracing (not the encoding)
    IrradianceError error;       // of the written texels' lit luminance against the reference
    std::uint64_t pngBytes = 0;  // every primitive's images
    double quantisation = 0;     // the largest coefficient error the PNGs add (texel_format.h)
};

struct TexelErrorTable {
    std::string mesh;
    int size = 0, lmax = 0;
    std::size_t texels = 0;  // baked texels, all primitives
    std::vector<TexelErrorRow> rows;
};

// Shadowed per-texel bakes of every primitive with UVs (texelUvSet), lit by
// `lighting`. Throws Error as texelSamples() does.
TexelErrorTable measureTexels(const Scene& scene, const SHCoefficients& lighting, const TexelReportOptions& options);

// The table as text, one row per ray count and depth.
std::string texelReportText(const TexelErrorTable& table);

// The table as the "per_texel" member of report --json (shbake-report/1):
// mesh, size, lmax, texels and one row per ray count and depth (rays, bits,
// seconds, luminance {mean, rms, max}, png_bytes, quantisation).
nlohmann::ordered_json texelReportJson(const TexelErrorTable& table);

}  // namespace shbake
