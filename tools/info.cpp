// shbake info FILE: what shbake sees in a probe, an SH coefficient file or a glTF.
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "shbake/lighting/coefficients.h"
#include "shbake/mesh/gltf.h"
#include "shbake/core/output.h"
#include "shbake/core/sh.h"

namespace shbake::cli {

namespace {

using ojson = nlohmann::ordered_json;

struct InfoSettings {
    std::string file;
    bool json = false;
    GltfOptions gltfOptions;
    ProbeOptions probeOptions;
};

ojson rgbJson(const std::array<double, 3>& v) { return {v[0], v[1], v[2]}; }

ojson probeInfo(const std::string& path, const ProbeOptions& options) {
    ProbeReader probe(path, options);
    const ProbeHeader& h = probe.header();
    const ProbeSummary s = summarizeProbe(probe);
    ojson j;
    j["kind"] = "probe";
    j["path"] = path;
    j["format"] = h.format;
    j["width"] = h.width;
    j["height"] = h.height;
    j["channels"] = h.channelNames;
    j["pixel_type"] = h.pixelType;
    j["compression"] = h.compression;
    j["layout"] = layoutName(h.layout);
    j["colorspace"] = h.colorspace;
    j["min"] = rgbJson(s.min);
    j["max"] = rgbJson(s.max);
    j["mean"] = rgbJson(s.mean);
    j["power"] = rgbJson(s.power);
    j["nonfinite_values"] = s.stats.nonfiniteReplaced;
    j["negative_pixels"] = s.stats.negativePixels;
    j["negative_values"] = s.stats.negativeSamples;
    return j;
}

ojson coefficientInfo(const std::string& path) {
    const SHCoefficients sh = readCoefficientsJson(path);
    const nlohmann::json raw = nlohmann::json::parse(std::ifstream(path));
    ojson j;
    j["kind"] = "sh-coefficients";
    j["path"] = path;
    j["schema"] = raw["schema"];
    j["quantity"] = quantityName(sh.quantity);
    j["lmax"] = sh.lmax;
    j["count"] = shCount(sh.lmax);
    for (const char* key : {"basis", "phase", "indexing", "frame", "colorspace", "window"})
        if (raw.contains(key)) j[key] = raw[key];
    j["dc"] = rgbJson(sh.rgb[0]);
    return j;
}

// Human-readable: one "key: value" line per field, arrays inline.
void printText(const ojson& j, const std::string& indent = "") {
    for (auto it = j.begin(); it != j.end(); ++it) {
        if (it->is_object()) {
            std::printf("%s%s:\n", indent.c_str(), it.key().c_str());
            printText(*it, indent + "  ");
        } else if (it->is_array() && !it->empty() && it->front().is_object()) {
            for (std::size_t i = 0; i < it->size(); ++i) {
                std::printf("%s%s[%zu]:\n", indent.c_str(), it.key().c_str(), i);
                printText((*it)[i], indent + "  ");
            }
        } else {
            std::printf("%s%s: %s\n", indent.c_str(), it.key().c_str(), it->is_string() ? it->get<std::string>().c_str() : it->dump().c_str());
        }
    }
}

int runInfo(const InfoSettings& s, const Context& ctx) {
    const std::string ext = std::filesystem::path(s.file).extension().string();
    ojson j;
    if (isCoefficientFile(s.file)) j = coefficientInfo(s.file);
    else if (ext == ".gltf" || ext == ".glb") {
        j["kind"] = "gltf";
        const nlohmann::json summary = gltfSummary(s.file, s.gltfOptions);  // outlives the loop
        for (auto& [k, v] : summary.items()) j[k] = v;
        for (const auto& w : summary["warnings"]) ctx.warn(s.file + ": stale transfer metadata: " + w.get<std::string>());
    } else j = probeInfo(probeName(s.file, s.probeOptions), s.probeOptions);
    if (s.json) writeOutput("-", dumpJson(j));
    else printText(j);
    return kExitOk;
}

}  // namespace

void registerInfo(CLI::App& app, Runner& run) {
    auto s = std::make_shared<InfoSettings>();
    CLI::App* cmd = app.add_subcommand("info", "What shbake sees in a probe, an SH coefficient file (.json) or a glTF (.gltf/.glb)");
    cmd->add_option("file", s->file, "Probe (or --faces), SH coefficient file or glTF");
    cmd->add_flag("--json", s->json, "Print the summary as JSON instead of text on stdout");
    addGltfOptions(*cmd, s->gltfOptions, "a glTF");
    s->probeOptions.nonfinite = NonFinite::Zero;  // info counts them unless --nonfinite error
    addProbeOptions(*cmd, s->probeOptions);
    cmd->callback([s, &run] { run = [s](const Context& ctx) { return runInfo(*s, ctx); }; });
}

}  // namespace shbake::cli
