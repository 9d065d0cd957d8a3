// --sun off|auto|N: compact sources taken out of the probe as directional
// lights (sun.h), for project, matrix and irradiance.
#include <cstdio>

#include "cli.h"
#include "shbake/core/error.h"
#include "shbake/quality/quality.h"
#include "shbake/lighting/sun.h"
#include "shbake/lighting/window.h"

namespace shbake::cli {

namespace {

struct SunArg {
    int count = 0;
    bool automatic = false;
};

SunArg parseSunArg(const std::string& v) {
    if (v == "off") return {0, false};
    if (v == "auto") return {0, true};
    try {
        return {parseInteger(v, 1, kMaxSources), false};
    } catch (const Error&) {
        throw Error("", "takes off, auto or a number of sources from 1 to " + std::to_string(kMaxSources) + ", not '" + v + "'");
    }
}

std::string sunPercent(double fraction) { return fmt("%.3g%%", 100 * fraction); }

std::string describeLight(const DirectionalLight& l) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "direction (%.4f, %.4f, %.4f), irradiance (%.4g, %.4g, %.4g), solid angle %.3g sr",
                  l.direction[0], l.direction[1], l.direction[2], l.irradiance[0], l.irradiance[1], l.irradiance[2], l.solidAngle);
    return buf;
}

}  // namespace

void addSunOption(CLI::App& cmd, LightingSettings& s, const std::string& what) {
    cmd.add_option_function<std::string>(
           "--sun",
           [&s](const std::string& v) {
               const SunArg a = parseSunArg(v);
               s.sun = a.count, s.sunAuto = a.automatic;
           },
           "Take compact bright sources (the sun, lamps) out of the probe as directional lights; the SH hold the rest. "
           "off, N (the N brightest, 1 to " + std::to_string(kMaxSources) + "), or auto (up to " +
               std::to_string(kDefaultAutoSources) +
               ", each only if it lowers the irradiance error at the lmax used; prints the error with and without). " + what +
               ". Default: off")
        ->type_name("off|auto|N")
        ->check(parsedCheck([](const std::string& v) { parseSunArg(v); }));
}

SourceSearch searchSources(const std::string& path, const ProbeOptions& probeOptions, const LightingSettings& settings) {
    SourceOptions options;
    options.count = settings.sunAuto ? kDefaultAutoSources : settings.sun;
    ProbeReader probe(path, probeOptions);
    return findCompactSources(probe, options);
}

SHCoefficients takeOutSources(const Context& ctx, const std::string& path, const ProbeOptions& probeOptions,
                              const LightingSettings& settings, const SHCoefficients& raw, const IrradianceReference* reference) {
    const SourceSearch search = searchSources(path, probeOptions, settings);
    const std::string mode = settings.sunAuto ? "auto" : std::to_string(settings.sun);
    SHCoefficients out;
    if (settings.sunAuto) {
        if (!reference) throw Error("", "--sun auto needs the exact reference");
        if (search.sources.empty()) {
            ctx.note("sun auto: no compact source (" + search.stopped + "); nothing taken out");
            out = raw;
            out.sun = sunJson(mode, search, 0, nullptr, settings.metric);
            return out;
        }
        const ErrorMetric metric = settings.metric;
        const SunChoice c = chooseSources(raw, search, parseWindow(settings.window), *reference, metric,
                                          settings.lmaxAuto ? std::optional(settings.tolerance) : std::nullopt);
        const std::string errors = std::string(errorMetricName(metric)) + " error " + sunPercent(metricValue(c.without.luminance, metric)) +
                                   " without, " + sunPercent(c.tried[c.count == 0 ? 1 : c.count]) + " with " +
                                   (c.count == 0 ? "the brightest" : std::to_string(c.count)) + " (lmax " + std::to_string(c.lmax) + ")";
        if (c.count == 0)
            ctx.note("sun auto: " + std::to_string(search.sources.size()) + " compact sources found, none taken out: it does not lower the " +
                     errors);
        else
            ctx.note("sun auto: took out " + std::to_string(c.count) + " of " + std::to_string(search.sources.size()) +
                     " compact sources: " + errors);
        out = removeSources(raw, search, c.count);
        out.sun = sunJson(mode, search, c.count, &c, metric);
    } else {
        const std::size_t n = search.sources.size();
        if (int(n) < settings.sun)
            ctx.warn(path + ": --sun " + mode + ": found " + std::to_string(n) + " compact source" + (n == 1 ? "" : "s") + " (" +
                     search.stopped + ")");
        out = removeSources(raw, search, n);
        out.sun = sunJson(mode, search, n, nullptr, settings.metric);
        ctx.note("sun: took out " + std::to_string(n) + " compact source" + (n == 1 ? "" : "s"));
    }
    for (const DirectionalLight& l : out.lights) ctx.detail("light: " + describeLight(l));
    return out;
}

}  // namespace shbake::cli
