// shbake prt MESH -o OUT: per-vertex radiance transfer baked into a copy of
// a glTF file. The pipeline, one stage per library module:
//   gltf (read) → scene (world-space triangles) → raytrace (Embree BVH)
//   → transfer (samples at the vertices, T per sample) → gltf (write).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>

#include <fnmatch.h>
#include <unistd.h>

#include "cli.h"
#include "shbake/core/error.h"
#include "shbake/mesh/gltf.h"
#include "shbake/core/output.h"
#include "shbake/transfer/raytrace.h"
#include "shbake/quality/quality.h"
#include "shbake/mesh/scene.h"
#include "shbake/core/sh.h"
#include "shbake/transfer/transfer.h"
#include "shbake/mesh/transfer_format.h"
#include "shbake/transfer/brdf.h"
#include "shbake/transfer/brdf_table.h"
#include "shbake/transfer/glossy_transfer.h"
#include "shbake/quality/glossy_quality.h"
#include "shbake/transfer/texel.h"
#include "shbake/transfer/texel_glossy.h"
#include "shbake/mesh/gltf_lights.h"

namespace shbake::cli {

namespace {

// Field names mirror the flags; defaults are transfer.h's constants.
struct PrtSettings {
    std::string mesh;
    std::string output;
    TransferMode transfer = TransferMode::Shadowed;
    int lmax = kDefaultLmax;
    bool lmaxAuto = false;   // --lmax auto: the smallest lmax whose truncation meets --tolerance
    int rays = kDefaultRays;
    bool raysAuto = false;   // --rays auto: the fewest rays whose standard error meets --tolerance
    int bounces = kDefaultBounces;
    double tolerance = kDefaultTolerance;
    std::optional<double> maxError;  // --max-error: the quality gate on the standard error
    std::uint64_t seed = 0;
    Sequence sequence = Sequence::Sobol;
    std::vector<std::string> receivers{"*"};
    std::vector<std::string> blockers{"*"};
    GltfOptions gltfOptions;
    BrdfSpec brdf{BrdfModel::Lambert, 0};  // --brdf: lambert bakes diffuse transfer vectors
    bool halfPrecision = false;            // --precision half: glossy matrices as binary16
    int quantize = 5126;                   // --quantize: FLOAT (none), SHORT (5122) or BYTE (5120)
    GltfCompression compress = GltfCompression::None;  // --compress
    bool perTexel = false;                 // --per-texel: samples at texel centres (texel.h)
    TexelSettings texel;                   // --uv, --texture-size
    int texelBits = kDefaultTexelBits;     // --texel-bits
    std::string depfile;
    std::string ibl;                       // --ibl PROBE: EXT_lights_image_based (gltf_lights.h)
    int iblSize = kDefaultIblSize;         // --ibl-size
    LightingSettings iblLighting;          // --sun: its sources as KHR_lights_punctual
    std::shared_ptr<const GltfRootAdditions> root;  // what --ibl and --sun add, made before the bake
};

bool matchesAny(const std::vector<std::string>& globs, const std::string& name) {
    for (const std::string& g : globs)
        if (::fnmatch(g.c_str(), name.c_str(), 0) == 0) return true;
    return false;
}

std::string percent(double fraction) { return fmt("%.3g%%", 100 * fraction); }

std::string joinedWords(const std::vector<std::string>& words) {
    std::string s;
    for (const std::string& w : words) s += (s.empty() ? "" : " ") + w;
    return s;
}

// The bake's settings, as the flags give them.
TransferSettings transferSettings(const PrtSettings& s) {
    TransferSettings t;
    t.mode = s.transfer;
    // --lmax auto bakes once at the largest lmax and truncates: each
    // coefficient is its own integral over the same directions.
    t.lmax = s.lmaxAuto ? kMaxTransferLmax : s.lmax;
    t.rays = s.rays;
    t.sequence = s.sequence;
    t.seed = s.seed;
    t.bounces = s.bounces;
    t.tolerance = s.tolerance;
    return t;
}

// Writes the baked glTF (the asset's extras: the conventions, where the bake
// came from and what it traced) and the depfile.
void writeBake(const PrtSettings& s, const GltfDocument& doc, const Scene& scene, const std::vector<InstanceAttributes>& added,
               const nlohmann::json& conventions) {
    nlohmann::json assetExtras = conventions;
    assetExtras["source"] = std::filesystem::path(s.mesh).filename().string();
    assetExtras["receivers"] = s.receivers;
    assetExtras["blockers"] = s.blockers;
    assetExtras["degenerateTriangles"] = scene.degenerateTriangles;
    writeGltfWithAttributes(doc, added, {{"shbake", assetExtras}}, s.output, s.compress, s.root ? *s.root : GltfRootAdditions{});
    std::vector<std::string> read = doc.files();
    if (!s.ibl.empty()) read.push_back(s.ibl);
    writeDepfile(s.depfile, s.output, read, false);
}

// --ibl PROBE (and --sun): the probe's lmax 2 SH (the residual, with --sun)
// and GGX cube chain as EXT_lights_image_based, its sources as
// KHR_lights_punctual. The texels are gathered at about the density of the
// first mip (6 S^2 texels or more).
std::shared_ptr<const GltfRootAdditions> prtLights(const PrtSettings& s, const Context& ctx) {
    if (s.ibl.empty()) return nullptr;
    const Lighting lighting = prepareLighting(ctx, s.ibl, ProbeOptions{}, s.iblLighting);
    ProbeReader probe(s.ibl, ProbeOptions{});
    const double texels = double(probe.header().width) * probe.header().height;
    const int downsample = std::max(1, int(std::floor(std::sqrt(texels / (6.0 * s.iblSize * s.iblSize)))));
    // The sources taken out (the first lights.size() of the search, as
    // removeSources takes them): their excess, negated, at full resolution.
    ProbeTexels taken;
    if (!lighting.sh.lights.empty()) {
        const SourceSearch search = searchSources(s.ibl, ProbeOptions{}, s.iblLighting);
        for (std::size_t k = 0; k < lighting.sh.lights.size(); ++k)
            for (std::size_t j = 0; j < search.sources[k].texels.size(); ++j) {
                const std::size_t index = search.sources[k].texels[j];
                const Texel t = texelGeometry(search.layout, int(index % search.width), int(index / search.width), search.width,
                                              search.height);
                const RGB& e = search.sources[k].excess[j];
                taken.x.push_back(t.vector[0]), taken.y.push_back(t.vector[1]), taken.z.push_back(t.vector[2]);
                taken.r.push_back(-e[0]), taken.g.push_back(-e[1]), taken.b.push_back(-e[2]);
            }
    }
    const ImageBasedLight ibl = imageBasedLight(lighting.sh, gatherTexels(probe, downsample), s.iblSize, &taken);
    ctx.note(s.ibl + ": EXT_lights_image_based, " + std::to_string(ibl.faces.size()) + " mips of " + std::to_string(s.iblSize) +
             "^2 down to " + std::to_string(kIblMinSize) + "^2 (probe downsampled " + std::to_string(downsample) + "x)" +
             (lighting.sh.lights.empty() ? std::string() : ", " + std::to_string(lighting.sh.lights.size()) +
                                                               " KHR_lights_punctual directional lights"));
    return std::make_shared<const GltfRootAdditions>(lightAdditions(&ibl, lighting.sh.lights));
}

// --brdf phong=S | material: a glossy transfer matrix per vertex
// (glossy_transfer.h) in a buffer, the BRDF described in the metadata; with
// `texels` (--per-texel) per texel of each receiver's atlas (texel_glossy.h).
int runGlossyPrt(const PrtSettings& s, const Context& ctx, const GltfDocument& doc, const Scene& scene,
                 const std::vector<char>& receiver, const RayTracer& tracer, const SampleSet& samples,
                 const std::vector<std::int64_t>& offset, std::chrono::steady_clock::time_point t0,
                 const nlohmann::ordered_json& lmaxAuto, const TexelSamples* texels = nullptr) {
    const TransferSettings settings = transferSettings(s);
    // --transfer auto, --rays auto, --max-error: glossy_quality.h; hits
    // shade as the diffuse interreflection's (transfer.h).
    const SceneHitShading shading(scene);
    GlossyBake bake = bakeGlossy(tracer, samples, settings, s.raysAuto, s.maxError.has_value(), s.tolerance, kDefaultRaysAutoMax,
                                 &shading);
    const GlossyTransferResult& result = bake.result;
    if (!bake.reason.empty()) ctx.note("auto: " + bake.reason);
    if (s.raysAuto && !bake.raysTried.empty()) {
        std::string tried;
        for (const auto& [n, e] : bake.raysTried) tried += (tried.empty() ? "" : ", ") + std::to_string(n) + ": " + percent(e);
        const std::string line = "rays auto: " + std::to_string(bake.raysTried.back().first) + " rays, standard error " +
                                 percent(*bake.standardError) + (bake.raysMet ? " <= " : " > ") + percent(s.tolerance) +
                                 " (tried " + tried + ")";
        if (bake.raysMet) ctx.note(line);
        else ctx.warn(line + "; no ray count up to " + std::to_string(kDefaultRaysAutoMax) + " meets --tolerance");
    }
    if (s.maxError) {
        const bool passed = *bake.standardError <= *s.maxError;
        const std::string line = "max-error: standard error " + percent(*bake.standardError) + (passed ? " <= " : " > ") +
                                 percent(*s.maxError) + " (relative RMS of the glossy matrices, " +
                                 (result.mode == TransferMode::Unshadowed ? std::string("closed form, no Monte Carlo error")
                                                                          : "from a replicate bake with an independent seed") +
                                 "): " + (passed ? "PASS" : "FAILURE");
        if (!passed) throw QualityGateFailure(line);
        ctx.note(line);
    }
    const GlossyLayout layout{result.lmax, result.matrices.empty(), s.halfPrecision, result.channels};
    nlohmann::json conventions = glossyFormatMetadata(layout, texels != nullptr);
    conventions["generator"] = std::string("shbake ") + version();
    conventions["shbakeVersion"] = version();
    conventions["mode"] = transferModeName(result.mode);
    const int rays = s.raysAuto && !bake.raysTried.empty() ? bake.raysTried.back().first : settings.rays;
    conventions["rays"] = result.mode == TransferMode::Unshadowed ? 0 : rays;
    if (!bake.reason.empty()) conventions["autoReason"] = bake.reason;
    if (s.raysAuto) {
        conventions["rays_auto"] = true;
        nlohmann::json tried = nlohmann::json::array();
        for (const auto& [n, e] : bake.raysTried) tried.push_back({{"rays", n}, {"standard_error", e}});
        conventions["rays_tried"] = tried;
    }
    if (bake.standardError) conventions["standard_error"] = *bake.standardError;
    if (s.maxError) conventions["max_error"] = *s.maxError;
    if (!lmaxAuto.is_null()) conventions["lmax_auto"] = lmaxAuto;
    conventions["sequence"] = settings.sequence == Sequence::Sobol ? "sobol" : "random";
    conventions["sampling"] = "uniform hemisphere about the normal, concentric map lifted to the hemisphere";
    conventions["seed"] = settings.seed;
    if (!texels)  // per texel: texelSampleMetadata's, per primitive
        conventions["rayOrigins"] = "vertex moved by 1e-3 of its mean edge length toward its triangles and along its normal; "
                                    "no triangle ignored";
    if (result.mode == TransferMode::Interreflected) {
        conventions["interreflection"] = "each blocked ray continues as the diffuse interreflection's random walk from its "
                                         "hit (cosine-weighted bounces about the hit's geometric normal, throughput times "
                                         "the hit's diffuse albedo, Russian roulette, at most bounceLimit bounces): "
                                         "M_c = I - (2 pi/N) sum_blocked Y(w) (Y(w) - beta_c Y(d))^T, d the escape "
                                         "direction; hit surfaces reflect diffusely (their specular lobes are not bounced)";
        conventions["bounceLimit"] = result.bounceLimit;
        conventions["maxAlbedo"] = result.maxAlbedo;
        conventions["maxBounces"] = settings.bounces;
        conventions["tolerance"] = settings.tolerance;
    }
    std::vector<InstanceAttributes> added;
    std::size_t vertices = 0;
    std::uint64_t bytes = 0;
    const int n = shCount(result.lmax);
    for (std::size_t p = 0; p < scene.primitives.size(); ++p) {
        if (!receiver[p]) continue;
        const ScenePrimitive& prim = scene.primitives[p];
        nlohmann::json brdf = {{"model", brdfName(s.brdf)}};
        if (s.brdf.model == BrdfModel::Material) {
            brdf["roughnessFactor"] = prim.roughnessFactor;
            writeDielectricSpecular(brdf, dielectricSpecular(prim));
            const Anisotropy aniso = anisotropyOf(prim);
            writeAnisotropy(brdf, aniso, aniso.active() ? anisotropyTangentSource(prim, s.mesh, false) : "none");
            brdf["equation"] = "glTF 2.0 Appendix B with KHR_materials_ior/KHR_materials_specular's Fresnel: "
                               "f = (1 - F) c_diff / pi + F D V, c_diff = baseColor (1 - metallic), F = F0 + (F90 - F0) s, "
                               "s = (1 - |v.h|)^5, F0 = lerp(f0_d, baseColor, metallic), F90 = lerp(f90_d, 1, metallic), "
                               "f0_d = min(((ior - 1)/(ior + 1))^2 specularColorFactor, 1) specularFactor, "
                               "f90_d = specularFactor (ior 1.5, specular 1, white: f0_d = 0.04, f90_d = 1), "
                               "alpha = max(roughness^2, 0.001); lobes f_0 = (1 - s)/pi, w_0 = c_diff (1 - F0); "
                               "f_1 = (1 - s) D V, w_1 = F0; f_2 = s D V, w_2 = F90; when F90 < 1 also f_3 = s/pi, "
                               "w_3 = c_diff (1 - F90)";
        } else if (s.brdf.model == BrdfModel::Measured) {
            brdf["equation"] = "measured (MERL): f_c = table_c[cell(theta_h, theta_d, phi_d)] x scale_c, scales 1/1500, "
                               "1.15/1500, 1.66/1500; lobes f_c, w_c = unit vector of channel c; the file is read again "
                               "by the renderer, at this path";
            brdf["file"] = s.brdf.file;
        } else {
            brdf["equation"] = "normalised Phong about the mirror direction: f = (S+2)/(2 pi) max(0, r.w)^S, w_0 = base colour";
        }
        nlohmann::json lobes = nlohmann::json::array();
        const Anisotropy aniso = s.brdf.model == BrdfModel::Material ? anisotropyOf(prim) : Anisotropy{};
        for (const BrdfLobe& lobe :
             anisotropicLobes(brdfLobes(s.brdf, prim.roughnessFactor, dielectricSpecular(prim), prim.metallicFactor), aniso))
            lobes.push_back(lobe.describe());
        brdf["lobes"] = lobes;
        brdf["viewFit"] = "least squares over the hemisphere of views, band-limited to lmax";
        if (const nlohmann::json t = brdfTextureMetadata(s.brdf); !t.is_null()) brdf["textures"] = t;
        nlohmann::json c = conventions;
        c["brdf"] = brdf;
        InstanceAttributes a;
        a.node = prim.node, a.mesh = prim.mesh, a.primitive = prim.primitive;
        a.extras = {{"shbake", c}};
        if (texels) {
            const auto atlas = std::find_if(texels->atlases.begin(), texels->atlases.end(),
                                            [p](const TexelAtlas& t) { return t.primitive == p; });
            TexelGlossyOutput o = texelGlossyOutput(*atlas, result, layout, s.texel.dilation);
            a.extras["shbake"].update(o.metadata, true);
            bytes += o.matrices.bytes.size();
            if (!layout.identity) a.buffers.push_back(std::move(o.matrices));
            vertices += atlas->count;
        } else if (!layout.identity) {
            AddedBuffer b;
            b.member = kGlossyMatricesMember;
            b.componentType = layout.componentType();
            b.count = std::uint64_t(prim.positions.size()) * layout.valuesPerVertex();
            b.bytes = encodeGlossyMatrices(layout, result.matrices, std::size_t(offset[p]), prim.positions.size());
            bytes += b.bytes.size();
            a.buffers.push_back(std::move(b));
        }
        if (!texels) vertices += prim.positions.size();
        added.push_back(std::move(a));
    }
    std::vector<float>().swap(bake.result.matrices);  // encoded: not held while the writer copies them (peak memory)
    writeBake(s, doc, scene, added, conventions);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::string summary = s.mesh + " -> " + s.output + ": " + (texels ? "per-texel " : "") + "glossy " +
                          std::string(transferModeName(result.mode)) +
                          " transfer (--brdf " + brdfName(s.brdf) + "), lmax " + std::to_string(result.lmax) + " (" +
                          std::to_string(n) + "x" + std::to_string(n) + " matrices, " +
                          (layout.identity ? std::string("identity, none stored") : std::to_string(bytes) + " bytes") + "), " +
                          std::to_string(vertices) + (texels ? " texels of " + std::to_string(s.texel.size) + "x" +
                                                                    std::to_string(s.texel.size) + " atlases"
                                                              : std::string(" vertices")) +
                          " in " + std::to_string(added.size()) + " primitive instances";
    if (result.mode == TransferMode::Interreflected)
        summary += ", at most " + std::to_string(result.bounceLimit) + " bounces (" + std::to_string(result.bounceRays) +
                   " bounce rays)";
    if (bake.raysTraced > 0)
        summary += ", " + std::to_string(bake.raysTraced) + " rays (" +
                   fmt("%.2f", result.rays / std::max(result.traceSeconds, 1e-9) / 1e6) + " Mrays/s)";
    ctx.note(summary + ", " + formatSeconds(secs));
    return kExitOk;
}

// The usage checks that need no file.
void checkPrtUsage(const PrtSettings& s) {
    if (s.mesh.empty()) throw UsageError("a mesh is needed: shbake prt MESH -o OUT");
    if (s.output.empty()) throw UsageError("an output is needed: -o OUT.glb or -o OUT.gltf");
    const std::string ext = std::filesystem::path(s.output).extension().string();
    if (ext != ".glb" && ext != ".gltf") throw UsageError("the output must end in .glb or .gltf: " + s.output);
    refuseOverwritingInputs(s.output, s.ibl.empty() ? std::vector<std::string>{s.mesh} : std::vector<std::string>{s.mesh, s.ibl});
    checkDepfile(s.depfile, s.output);
    if (s.iblLighting.sunRequested() && s.ibl.empty()) throw UsageError("--sun takes its sources from the --ibl probe: give --ibl PROBE");
}

// The mesh read, its scene in the world frame, and which primitives receive
// transfer (--receivers) and block rays (--blockers).
struct PrtScene {
    GltfDocument doc;
    Scene scene;
    std::vector<char> receiver, blocker;

    PrtScene(const PrtSettings& s, const Context& ctx) : doc(s.mesh, s.gltfOptions) {
        const bool bounces = s.transfer == TransferMode::Interreflected || s.transfer == TransferMode::Auto;
        // Per texel, the normal textures tilt the samples' normals (texel.h).
        scene = loadScene(doc, {.loadTextures = bounces || s.perTexel, .warnMaterials = bounces});
        for (const std::string& w : scene.warnings) ctx.warn(w);
        if (scene.degenerateTriangles > 0)
            ctx.warn(s.mesh + ": skipped " + std::to_string(scene.degenerateTriangles) + " degenerate triangles");
        if (scene.zeroNormals > 0)
            ctx.warn(s.mesh + ": replaced " + std::to_string(scene.zeroNormals) + " zero or non-finite normals by computed ones");
        const std::size_t P = scene.primitives.size();
        receiver.assign(P, 0), blocker.assign(P, 0);
        std::size_t receiverCount = 0;
        for (std::size_t p = 0; p < P; ++p) {
            const ScenePrimitive& prim = scene.primitives[p];
            receiver[p] = matchesAny(s.receivers, prim.nodeName) && !prim.positions.empty();
            blocker[p] = matchesAny(s.blockers, prim.nodeName);
            receiverCount += receiver[p];
        }
        if (receiverCount == 0) throw Error(s.mesh, "no triangle primitive of the default scene matches --receivers");
    }
};

// Glossy bakes' limits, checked before the tracer and the matrices are
// allocated; --precision half only for them.
void checkGlossyUsage(const PrtSettings& s, const PrtScene& ps) {
    if (s.brdf.model == BrdfModel::Lambert) {
        if (s.halfPrecision) throw UsageError("--precision half applies to glossy matrices (--brdf phong=S or material) only");
        return;
    }
    if (s.lmax > kMaxGlossyLmax) throw UsageError("--brdf glossy transfer: --lmax is at most " + std::to_string(kMaxGlossyLmax));
    if (s.quantize != 5126) throw UsageError("--quantize stores diffuse transfer vectors; glossy matrices take --precision half");
    for (std::size_t p = 0; p < ps.scene.primitives.size(); ++p)  // KHR_materials_anisotropy needs a tangent frame
        if (ps.receiver[p] && s.brdf.model == BrdfModel::Material && anisotropyOf(ps.scene.primitives[p]).active())
            anisotropyTangentSource(ps.scene.primitives[p], s.mesh, s.perTexel);
    std::uint64_t count = 0;
    for (std::size_t p = 0; p < ps.scene.primitives.size(); ++p)
        if (ps.receiver[p]) count += ps.scene.primitives[p].positions.size();
    // The float matrices, a replicate's when the standard error is measured, and the encoded buffer.
    const bool replicate = s.raysAuto || s.maxError;
    const std::uint64_t channels = s.transfer == TransferMode::Interreflected ? 3 : 1;
    if (s.perTexel) {  // texel_glossy.h: the atlases' matrices, before anything is allocated
        checkTexelMemory(s.mesh, s.texel.size,
                         texelGlossyBakeBytes(ps.scene, ps.receiver, s.texel, s.lmax, int(channels), s.halfPrecision ? 2 : 4,
                                              replicate || s.transfer == TransferMode::Auto),
                         physicalMemoryBytes(), "a glossy per-texel bake");
        return;
    }
    checkGlossyMemory(s.mesh, channels * count, s.lmax, 4 + (replicate ? 4 : 0) + (s.halfPrecision ? 2 : 4),
                      physicalMemoryBytes());
}

// A diffuse bake and what its auto choices and gate found.
struct DiffuseBake {
    TransferSettings settings;
    TransferResult result, replicate;  // replicate: of --rays auto's chosen bake (empty otherwise)
    RaysChoice raysChoice;
    TransferLmaxChoice lmaxChoice;
    std::optional<double> standardError;  // of what is written, when known
    std::uint64_t raysTraced = 0;
    double traceSeconds = 0;
};

// The trace, with --rays auto's search; notes what auto chose and each bounce.
DiffuseBake traceDiffuse(const PrtSettings& s, const Context& ctx, const RayTracer& tracer, const SampleSet& samples,
                         const SceneHitShading& shading) {
    DiffuseBake bake;
    TransferSettings& settings = bake.settings;
    settings = transferSettings(s);
    const bool bar = !ctx.global.quiet && ::isatty(2);
    if (bar)
        settings.progress = [&ctx](double f) {
            std::fprintf(stderr, "\rshbake %s: tracing %3d%%", ctx.command.c_str(), int(f * 100));
            std::fflush(stderr);
        };
    const auto t1 = std::chrono::steady_clock::now();
    RaysChoice& raysChoice = bake.raysChoice;
    if (s.raysAuto) {
        raysChoice = chooseRays(tracer, samples, &shading, settings, s.tolerance, kDefaultRaysAutoMax);
        bake.result = std::move(raysChoice.result);
        bake.replicate = std::move(raysChoice.replicate);
        settings.rays = std::max(raysChoice.rays, 1);  // 0 for unshadowed, which takes none
        for (const auto& [n, e] : raysChoice.tried) bake.raysTraced += 2 * std::uint64_t(n) * samples.size();
    } else {
        bake.result = computeTransfer(tracer, samples, &shading, settings);
        bake.raysTraced = bake.result.rays;
    }
    bake.traceSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    if (bar) std::fputs("\r\033[K", stderr);
    const TransferResult& result = bake.result;
    if (!result.reason.empty()) ctx.note("auto: " + result.reason);
    if (result.mode == TransferMode::Interreflected && result.maxAlbedo <= 0)
        ctx.warn(s.mesh + ": no surface has a diffuse albedo (metallic materials, or glTF's default material): "
                 "interreflection adds nothing");
    // The first bounces a line each, the rest (up to --bounces' limit) in one.
    constexpr std::size_t kBounceLines = 3;
    const std::vector<double>& energy = result.bounceEnergy;
    for (std::size_t b = 0; b < energy.size() && b < kBounceLines; ++b)
        ctx.note("bounce " + std::to_string(b + 1) + ": added energy " + fmt("%.4f", 100 * energy[b]) + "% of the direct light");
    if (energy.size() > kBounceLines)
        ctx.note("bounces " + std::to_string(kBounceLines + 1) + "-" + std::to_string(energy.size()) + ": added energy " +
                 fmt("%.4f", 100 * energy[kBounceLines]) + "% down to " + fmt("%.4f", 100 * energy.back()) +
                 "% of the direct light (each in the metadata's bounceEnergy)");
    if (s.raysAuto) {
        if (s.transfer == TransferMode::Unshadowed) {
            ctx.note("rays auto: unshadowed transfer needs no rays (the closed form)");
        } else {
            std::string tried;
            for (const auto& [n, e] : raysChoice.tried) tried += (tried.empty() ? "" : ", ") + std::to_string(n) + ": " + percent(e);
            const std::string line = "rays auto: " + std::to_string(raysChoice.rays) + " rays, standard error " +
                                     percent(raysChoice.standardError) + (raysChoice.met ? " <= " : " > ") +
                                     percent(s.tolerance) + " (tried " + tried + ")";
            if (raysChoice.met) ctx.note(line);
            else ctx.warn(line + "; no ray count up to " + std::to_string(kDefaultRaysAutoMax) +
                          " meets --tolerance, using " + std::to_string(raysChoice.rays));
        }
    }
    return bake;
}

// --lmax auto: the bake truncated to the smallest lmax within --tolerance.
void chooseLmax(const PrtSettings& s, const Context& ctx, DiffuseBake& bake) {
    if (!s.lmaxAuto) return;
    TransferLmaxChoice& choice = bake.lmaxChoice;
    choice = chooseTransferLmax(bake.result, s.tolerance);
    bake.result = truncateTransfer(bake.result, choice.lmax);
    if (!bake.replicate.values.empty()) bake.replicate = truncateTransfer(bake.replicate, choice.lmax);
    bake.settings.lmax = choice.lmax;
    std::string tried;
    for (std::size_t l = 0; l < choice.tried.size(); ++l)
        tried += (tried.empty() ? "" : ", ") + std::to_string(l) + ": " + percent(choice.tried[l]);
    ctx.note("lmax auto: lmax " + std::to_string(choice.lmax) + ", truncation error " + percent(choice.error) + " <= " +
             percent(s.tolerance) + " (the transfer energy of bands above it; tried lmax " + tried + ")");
}

// The Monte Carlo standard error of what is written: from --rays auto's
// replicate, or (for --max-error) one replicate bake at the settings used;
// --max-error's gate (QualityGateFailure when it fails).
void gateError(const PrtSettings& s, const Context& ctx, const RayTracer& tracer, const SampleSet& samples,
               const SceneHitShading& shading, DiffuseBake& bake) {
    const TransferResult& result = bake.result;
    if (result.mode == TransferMode::Unshadowed) bake.standardError = 0.0;
    else if (s.raysAuto) bake.standardError = transferStandardError(result, bake.replicate);
    else if (s.maxError) bake.standardError = bakeStandardError(tracer, samples, &shading, bake.settings, result);
    if (!s.maxError) return;
    const double maxError = *s.maxError;
    const bool passed = *bake.standardError <= maxError;
    const std::string line = "max-error: standard error " + percent(*bake.standardError) + (passed ? " <= " : " > ") +
                             percent(maxError) + " (relative RMS of the transfer, " +
                             (result.mode == TransferMode::Unshadowed ? std::string("closed form, no Monte Carlo error")
                                                                      : "from a replicate bake with an independent seed") +
                             "): " + (passed ? "PASS" : "FAILURE");
    if (!passed) throw QualityGateFailure(line);
    ctx.note(line);
}

// The bake's metadata: the transfer's conventions and what auto chose.
nlohmann::json diffuseConventions(const PrtSettings& s, const DiffuseBake& bake) {
    nlohmann::json conventions = transferConventions(bake.result, bake.settings);
    if (s.raysAuto) {
        conventions["rays_auto"] = true;
        nlohmann::json tried = nlohmann::json::array();
        for (const auto& [n, e] : bake.raysChoice.tried) tried.push_back({{"rays", n}, {"standard_error", e}});
        conventions["rays_tried"] = tried;
    }
    if (bake.standardError) conventions["standard_error"] = *bake.standardError;
    if (s.lmaxAuto) conventions["lmax_auto"] = lmaxAutoJson(bake.lmaxChoice, s.tolerance);
    if (s.maxError) conventions["max_error"] = *s.maxError;
    return conventions;
}

int runDiffusePrt(const PrtSettings& s, const Context& ctx, const PrtScene& ps, const RayTracer& tracer, const SampleSet& samples,
                  const std::vector<std::int64_t>& offset, std::chrono::steady_clock::time_point t0) {
    const SceneHitShading shading(ps.scene);
    DiffuseBake bake = traceDiffuse(s, ctx, tracer, samples, shading);
    chooseLmax(s, ctx, bake);
    gateError(s, ctx, tracer, samples, shading, bake);
    const nlohmann::json conventions = diffuseConventions(s, bake);
    const TransferResult& result = bake.result;
    std::vector<InstanceAttributes> added;
    std::size_t vertices = 0;
    for (std::size_t p = 0; p < ps.scene.primitives.size(); ++p) {
        if (!ps.receiver[p]) continue;
        const ScenePrimitive& prim = ps.scene.primitives[p];
        InstanceAttributes a;
        a.node = prim.node, a.mesh = prim.mesh, a.primitive = prim.primitive;
        a.attributes = transferAttributes(result, std::size_t(offset[p]), prim.positions.size());
        a.extras = {{"shbake", conventions}};
        if (s.quantize != 5126) {  // --quantize: the scale and offset are this primitive's
            a.extras["shbake"]["quantization"] = quantizeTransferAttributes(a.attributes, s.quantize);
            a.extras["shbake"]["packing"] = transferPacking({result.lmax, result.channels}, s.quantize);
        }
        vertices += prim.positions.size();
        added.push_back(std::move(a));
    }
    writeBake(s, ps.doc, ps.scene, added, conventions);

    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::string summary = s.mesh + " -> " + s.output + ": " + transferModeName(result.mode) + " transfer, lmax " +
                          std::to_string(result.lmax) + " (" + std::to_string(result.channels * shCount(result.lmax)) +
                          " values per vertex), " + std::to_string(vertices) + " vertices in " +
                          std::to_string(added.size()) + " primitive instances";
    if (result.rays > 0)
        summary += ", " + std::to_string(result.rays) + " rays (" +
                   fmt("%.2f", bake.raysTraced / std::max(bake.traceSeconds, 1e-9) / 1e6) + " Mrays/s)";
    if (result.mode == TransferMode::Interreflected) summary += ", " + std::to_string(result.bounceEnergy.size()) + " bounces";
    ctx.note(summary + ", " + formatSeconds(secs));
    return kExitOk;
}

// --brdf material's rule: roughness 1 with metallic 0 stays diffuse transfer
// vectors (applied when every receiver is so; a mix bakes glossy matrices).
bool allDiffuseMaterials(const PrtScene& ps) {
    for (std::size_t p = 0; p < ps.scene.primitives.size(); ++p)
        if (ps.receiver[p] && (ps.scene.primitives[p].roughnessFactor < 1 || ps.scene.primitives[p].metallicFactor > 0)) return false;
    return true;
}

// --per-texel: the diffuse bake at texel samples, written as images; a
// glossy --brdf bakes matrices per texel (runGlossyPrt).
int runTexelPrt(const PrtSettings& s, const Context& ctx, const PrtScene& ps, const RayTracer& tracer,
                std::chrono::steady_clock::time_point t0, const nlohmann::ordered_json& lmaxAuto) {
    if (s.brdf.model != BrdfModel::Lambert) {
        const TexelSamples texels = texelSamples(ps.scene, ps.receiver, s.texel, 0, 1);  // memory: checkGlossyUsage
        for (const std::string& w : texels.warnings) ctx.warn(w);
        return runGlossyPrt(s, ctx, ps.doc, ps.scene, ps.receiver, tracer, texels.samples, {}, t0, lmaxAuto, &texels);
    }
    const TexelSamples texels = texelSamples(ps.scene, ps.receiver, s.texel, s.lmaxAuto ? kMaxTransferLmax : s.lmax,
                                             s.transfer == TransferMode::Unshadowed || s.transfer == TransferMode::Shadowed ? 1 : 3);
    for (const std::string& w : texels.warnings) ctx.warn(w);
    const SceneHitShading shading(ps.scene);
    DiffuseBake bake = traceDiffuse(s, ctx, tracer, texels.samples, shading);
    chooseLmax(s, ctx, bake);
    gateError(s, ctx, tracer, texels.samples, shading, bake);
    const nlohmann::json conventions = diffuseConventions(s, bake);
    const std::filesystem::path out(s.output);
    std::vector<TexelOutput> outputs;
    std::vector<InstanceAttributes> added;
    double maxError = 0;
    std::uint64_t pngBytes = 0;
    for (const TexelAtlas& atlas : texels.atlases) {
        outputs.push_back(texelOutput(ps.scene, atlas, bake.result, conventions, s.texelBits, s.texel.dilation,
                                      out.stem().string() + "_"));
        maxError = std::max(maxError, outputs.back().maxError);
        pngBytes += outputs.back().pngBytes;
        added.push_back(outputs.back().instance);
    }
    // The EXRs appear with the glTF or not at all: temporaries until it is written.
    const std::vector<std::unique_ptr<AtomicOutput>> exrs = writeTexelExrs(out.parent_path().string(), outputs);
    writeBake(s, ps.doc, ps.scene, added, conventions);
    for (const auto& exr : exrs) exr->commit();
    const TransferResult& result = bake.result;
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::string summary = s.mesh + " -> " + s.output + ": per-texel " + transferModeName(result.mode) + " transfer, lmax " +
                          std::to_string(result.lmax) + ", " + std::to_string(texels.samples.size()) + " texels of " +
                          std::to_string(s.texel.size) + "x" + std::to_string(s.texel.size) + " images in " +
                          std::to_string(added.size()) + " primitive instances, " + std::to_string(pngBytes) + " bytes of " +
                          std::to_string(s.texelBits) + "-bit PNG, max quantisation error " + fmt("%.3g", maxError);
    if (result.rays > 0)
        summary += ", " + std::to_string(result.rays) + " rays (" +
                   fmt("%.2f", bake.raysTraced / std::max(bake.traceSeconds, 1e-9) / 1e6) + " Mrays/s)";
    ctx.note(summary + ", " + formatSeconds(secs));
    return kExitOk;
}

// --lmax auto with a glossy --brdf: the smallest lmax (at most
// kMaxGlossyLmax) whose truncation of the receivers' BRDFs meets
// --tolerance (brdf.h: chooseGlossyLmax), the band energies summed over the
// receivers' vertices (each vertex with its primitive's material). Sets
// s.lmax; the choice for the metadata.
nlohmann::ordered_json chooseGlossyLmax(PrtSettings& s, const Context& ctx, const PrtScene& ps) {
    BrdfBandEnergy sum;
    sum.bands.assign(kMaxGlossyLmax + 1, 0.0);
    for (std::size_t p = 0; p < ps.scene.primitives.size(); ++p) {
        if (!ps.receiver[p]) continue;
        const ScenePrimitive& prim = ps.scene.primitives[p];
        const DielectricSpecular d = dielectricSpecular(prim);
        const BrdfBandEnergy e = brdfBandEnergy(
            brdfLobes(s.brdf, prim.roughnessFactor, d, prim.metallicFactor),
            brdfLobeWeights(s.brdf, {prim.baseColorFactor[0], prim.baseColorFactor[1], prim.baseColorFactor[2]}, prim.metallicFactor, d),
            kMaxGlossyLmax);
        const double count = double(prim.positions.size());
        for (int l = 0; l <= kMaxGlossyLmax; ++l) sum.bands[l] += count * e.bands[l];
        sum.total += count * e.total;
    }
    const GlossyLmaxChoice choice = chooseGlossyLmax(sum, s.tolerance);
    std::string tried;
    for (std::size_t l = 0; l < choice.tried.size(); ++l)
        tried += (tried.empty() ? "" : ", ") + std::to_string(l) + ": " + percent(choice.tried[l]);
    const std::string line = "lmax auto: lmax " + std::to_string(choice.lmax) + ", BRDF truncation error " +
                             percent(choice.error) + (choice.met ? " <= " : " > ") + percent(s.tolerance) +
                             " (the exit integrals' energy in the bands above it; tried lmax " + tried + ")";
    if (choice.met) ctx.note(line);
    else ctx.warn(line + "; glossy transfer stops at lmax " + std::to_string(kMaxGlossyLmax));
    s.lmax = choice.lmax;
    s.lmaxAuto = false;
    return lmaxAutoJson(choice.lmax, s.tolerance,
                        "relative rms of the BRDF's exit integrals in the dropped bands, over the hemisphere of views, the "
                        "receivers' vertices and R, G, B (truncation error of the BRDF)",
                        choice.error, choice.met, 0, choice.tried);
}

int runPrt(const PrtSettings& s, const Context& ctx) {
    checkPrtUsage(s);
    const auto t0 = std::chrono::steady_clock::now();
    const PrtScene ps(s, ctx);
    PrtSettings eff = s;
    eff.root = prtLights(s, ctx);
    loadMeasuredBrdf(eff.brdf);  // --brdf measured=FILE: read and checked before anything is traced or written
    if (s.brdf.model == BrdfModel::Material && allDiffuseMaterials(ps)) {
        ctx.note("--brdf material: every receiver has roughness 1 and metallic 0 (a diffuse material): diffuse transfer vectors");
        eff.brdf = {BrdfModel::Lambert, 0};
        eff.halfPrecision = false;  // no matrices
    }
    const nlohmann::ordered_json lmaxAuto =
        eff.brdf.model != BrdfModel::Lambert && eff.lmaxAuto ? chooseGlossyLmax(eff, ctx, ps) : nlohmann::ordered_json();
    checkGlossyUsage(eff, ps);

    const std::size_t P = ps.scene.primitives.size();
    std::vector<TriangleMeshView> views(P);
    for (std::size_t p = 0; p < P; ++p)
        if (ps.blocker[p]) views[p] = {ps.scene.primitives[p].positions, ps.scene.primitives[p].triangles};
    const RayTracer tracer(views);
    if (s.perTexel) return runTexelPrt(eff, ctx, ps, tracer, t0, lmaxAuto);
    std::vector<std::int64_t> offset;
    const SampleSet samples = vertexSamples(ps.scene, ps.receiver, offset);
    ctx.detail(s.mesh + ": " + std::to_string(P) + " primitive instances, " + std::to_string(tracer.triangleCount()) +
               " blocking triangles, " + std::to_string(samples.size()) + " vertex samples");
    if (eff.brdf.model != BrdfModel::Lambert)
        return runGlossyPrt(eff, ctx, ps.doc, ps.scene, ps.receiver, tracer, samples, offset, t0, lmaxAuto);
    return runDiffusePrt(eff, ctx, ps, tracer, samples, offset, t0);
}

}  // namespace

void registerPrt(CLI::App& app, Runner& run) {
    auto s = std::make_shared<PrtSettings>();
    CLI::App* cmd = app.add_subcommand("prt", "Per-vertex radiance transfer baked into a copy of a glTF (.gltf/.glb)");
    cmd->add_option("mesh", s->mesh, "Input glTF: .gltf (external or data-URI buffers) or .glb; Draco and quantized meshes");
    cmd->add_option("-o,--output", s->output, "Output glTF, .glb or .gltf (by its extension); required");
    addEnumOption(*cmd, "--transfer", s->transfer,
                  {{"unshadowed", TransferMode::Unshadowed},
                   {"shadowed", TransferMode::Shadowed},
                   {"interreflected", TransferMode::Interreflected},
                   {"auto", TransferMode::Auto}},
                  "unshadowed (closed form, no rays), shadowed, interreflected (RGB) or auto (the cheapest mode that "
                  "changes the result by more than --tolerance)");
    addCountOrAutoOption(*cmd, "--lmax", s->lmax, s->lmaxAuto, 0, kMaxTransferLmax,
                         "Highest SH band; (L+1)^2 coefficients per channel, from 0 to " + std::to_string(kMaxTransferLmax) +
                             "; or auto: bake at " + std::to_string(kMaxTransferLmax) +
                             " and keep the smallest lmax whose dropped bands hold at most --tolerance of the transfer's "
                             "energy (with a glossy --brdf: of the receivers' BRDF exit integrals, lmax at most " +
                             std::to_string(kMaxGlossyLmax) + "). Default: " + std::to_string(kDefaultLmax) + " (25 coefficients)",
                         "L|auto");
    addCountOrAutoOption(*cmd, "--rays", s->rays, s->raysAuto, 1, 1 << 24,
                         "Rays per vertex, or auto: the fewest of 16, 32, 64, ... " + std::to_string(kDefaultRaysAutoMax) +
                             " whose Monte Carlo standard error (from a replicate bake) is at most --tolerance. Default: " +
                             std::to_string(kDefaultRays),
                         "N|auto");
    cmd->add_option("--bounces", s->bounces,
                    "Most interreflection bounces (fewer when the albedo bound on what later bounces add meets --tolerance). "
                    "Default: " +
                        std::to_string(kDefaultBounces))
        ->check(CLI::Range(0, 100000));
    addFractionOption(*cmd, "--tolerance", s->tolerance,
                      "A fraction, 0.001 or 0.1%: the most transfer the bounce limit may drop (of an unoccluded vertex's T_00); "
                      "--transfer auto's threshold; --rays auto's largest relative standard error; --lmax auto's largest share of "
                      "the transfer's energy in the dropped bands. Default: " + fmt("%g", s->tolerance));
    addFractionOption(*cmd, "--max-error", s->maxError,
                      "Quality gate: measure the bake's relative standard error (a replicate bake with an independent seed; "
                      "0 for unshadowed) and exit 3, writing nothing, when it exceeds this (0.02 or 2%). Default: no gate");
    cmd->add_option("--seed", s->seed, "Seed of every vertex's ray directions. Default: " + std::to_string(s->seed));
    addEnumOption(*cmd, "--sequence", s->sequence, {{"sobol", Sequence::Sobol}, {"random", Sequence::Random}},
                  "Ray directions: sobol (Owen-scrambled Sobol, quasi-Monte Carlo) or random (independent)");
    cmd->add_option("--receivers", s->receivers,
                    "Nodes that receive transfer: shell glob(s) on node names, repeatable. Default: " + joinedWords(s->receivers))
        ->take_all()
        ->expected(1, 1 << 20);
    cmd->add_option("--blockers", s->blockers,
                    "Nodes whose triangles occlude (and reflect) light: globs on node names. Default: " + joinedWords(s->blockers))
        ->take_all()
        ->expected(1, 1 << 20);
    addParsedOption<BrdfSpec>(*cmd, "--brdf", s->brdf, parseBrdf,
           "The receivers' BRDF: lambert (diffuse transfer vectors), phong=S (normalised Phong lobe about the mirror "
           "direction, 0 <= S <= 10000), material (the glTF material's metallic-roughness BRDF, Appendix B) or "
           "measured=FILE (an isotropic MERL binary BRDF); the last three bake a glossy transfer matrix per vertex "
           "(per texel with --per-texel), "
           "unshadowed, shadowed, interreflected (a matrix per R, G, B) or auto (unshadowed or shadowed; --rays auto "
           "and --max-error apply), lmax at most " +
               std::to_string(kMaxGlossyLmax) + ". Default: lambert",
        "lambert|phong=S|material|measured=FILE");
    cmd->add_option_function<std::string>(
           "--precision",
           [s](const std::string& text) {
               if (text != "float" && text != "half") throw CLI::ValidationError("--precision", "float or half, not " + text);
               s->halfPrecision = text == "half";
           },
           "Glossy matrices stored as float (32-bit) or half (IEEE 754 binary16). Default: float")
        ->type_name("float|half");
    cmd->add_option_function<std::string>(
           "--quantize",
           [s](const std::string& text) {
               if (text != "none" && text != "short" && text != "byte")
                   throw CLI::ValidationError("--quantize", "none, short or byte, not " + text);
               s->quantize = text == "short" ? 5122 : text == "byte" ? 5120 : 5126;
           },
           "Transfer attributes as VEC4 normalized SHORT or BYTE, with a scale and offset per attribute component in "
           "extras.shbake.quantization (error at most half a step of each component's range), or none (FLOAT). Default: none")
        ->type_name("none|short|byte");
    addEnumOption(*cmd, "--compress", s->compress,
                  {{"none", GltfCompression::None}, {"meshopt", GltfCompression::Meshopt}, {"draco", GltfCompression::Draco}},
                  "Compress the output: meshopt (EXT_meshopt_compression, lossless) or draco (KHR_draco_mesh_compression: "
                  "positions 14 bits, normals 10, texture coordinates 12, _PRT_ and other attributes lossless). Default: none");
    CLI::Option* perTexel = cmd->add_flag("--per-texel", s->perTexel,
                                          "Bake at the texel centres of a UV set (conservative rasterisation) into PNG images "
                                          "the glTF references, and EXR files beside the output; with a glossy --brdf, the matrices per texel in a glTF "
                                          "buffer");
    cmd->add_option("--uv", s->texel.uvSet, "With --per-texel: the TEXCOORD_N set to bake on. Default: the highest each primitive has")
        ->check(CLI::Range(0, 65535))
        ->needs(perTexel);
    cmd->add_option("--texture-size", s->texel.size,
                    "With --per-texel: S x S images per primitive, 1 to " + std::to_string(kMaxTextureSize) +
                        " (bakes needing more than the physical memory are refused). Default: " + std::to_string(kDefaultTextureSize))
        ->check(CLI::Range(1, kMaxTextureSize))
        ->needs(perTexel);
    cmd->add_option("--texel-bits", s->texelBits, "With --per-texel: bits per PNG component of diffuse transfer, 8 or 16. Default: " +
                                                      std::to_string(kDefaultTexelBits))
        ->check(CLI::IsMember({8, 16}))
        ->needs(perTexel);
    CLI::Option* ibl = cmd->add_option("--ibl", s->ibl,
                    "Also write the probe's image-based light as EXT_lights_image_based (Babylon.js): its lmax 2 irradiance "
                    "coefficients and a GGX-prefiltered cube map chain of RGBD PNGs, the default scene's light");
    cmd->add_option("--ibl-size", s->iblSize, "With --ibl: the cube faces of the first mip, a power of two from " +
                                                  std::to_string(kIblMinSize) + " to " + std::to_string(kMaxIblSize) +
                                                  "; mips halve down to " + std::to_string(kIblMinSize) + ". Default: " +
                                                  std::to_string(kDefaultIblSize))
        ->check(CLI::IsMember([] { std::vector<int> v; for (int n = kIblMinSize; n <= kMaxIblSize; n *= 2) v.push_back(n); return v; }()))
        ->needs(ibl);
    addSunOption(*cmd, s->iblLighting, "With --ibl: each light goes into the glTF as a KHR_lights_punctual directional light, "
                                       "and the irradiance coefficients hold the residual");
    addGltfOptions(*cmd, s->gltfOptions);
    addDepfileOption(*cmd, s->depfile);
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runPrt(*s, ctx); }; });
}

}  // namespace shbake::cli
