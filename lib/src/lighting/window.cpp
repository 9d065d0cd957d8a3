#include "shbake/lighting/window.h"

#include <cmath>
#include <numbers>

#include "shbake/core/error.h"
#include "shbake/core/sh.h"
#include "core/format.h"

namespace shbake {

WindowSpec parseWindow(const std::string& text) {
    using K = WindowSpec::Kind;
    if (text == "none") return {K::None};
    if (text == "hann") return {K::Hann};
    if (text == "lanczos") return {K::Lanczos};
    if (text == "auto") return {K::Auto};
    if (text == "sloan") return {K::Sloan, -1};
    if (text.rfind("sloan=", 0) == 0) {
        const std::string value = text.substr(6);
        char* end = nullptr;
        const double lambda = std::strtod(value.c_str(), &end);
        if (value.empty() || *end != '\0' || !(lambda >= 0) || !std::isfinite(lambda))
            throw Error("", "sloan=λ needs a number λ ≥ 0, not '" + value + "'");
        return {K::Sloan, lambda};
    }
    throw Error("", "unknown window '" + text + "' (none, hann, lanczos, sloan, sloan=λ, auto)");
}

std::vector<double> windowWeights(const WindowSpec& spec, int lmax) {
    std::vector<double> w(lmax + 1, 1.0);
    for (int l = 1; l <= lmax; ++l) {
        const double x = std::numbers::pi * l / (lmax + 1);
        switch (spec.kind) {
        case WindowSpec::Kind::Hann: w[l] = 0.5 * (1 + std::cos(x)); break;
        case WindowSpec::Kind::Lanczos: w[l] = std::sin(x) / x; break;
        case WindowSpec::Kind::Sloan: w[l] = 1 / (1 + spec.lambda * l * l * (l + 1.0) * (l + 1.0)); break;
        default: break;
        }
    }
    return w;
}

namespace {

std::string windowName(const WindowSpec& spec) {
    switch (spec.kind) {
    case WindowSpec::Kind::None: return "none";
    case WindowSpec::Kind::Hann: return "hann";
    case WindowSpec::Kind::Lanczos: return "lanczos";
    default: return "sloan=" + formatNumber("%.6g", spec.lambda);
    }
}

SHCoefficients windowed(const SHCoefficients& sh, const WindowSpec& spec) {
    SHCoefficients out = sh;
    const std::vector<double> w = windowWeights(spec, sh.lmax);
    for (int l = 0; l <= sh.lmax; ++l)
        for (int m = -l; m <= l; ++m)
            for (double& v : out.rgb[shIndex(l, m)]) v *= w[l];
    out.window = windowName(spec);
    return out;
}

// Smallest λ with min E ≥ 0, by bisection on log λ: w_l falls monotonically
// in λ for every l ≥ 1, and λ → ∞ leaves the DC term alone.
Windowed smallestSloan(const SHCoefficients& sh) {
    auto attempt = [&](double lambda, int samples) {
        Windowed r;
        r.sh = windowed(sh, {WindowSpec::Kind::Sloan, lambda});
        r.minE = minIrradiance(r.sh, samples);
        return r;
    };
    if (Windowed none = attempt(0, 16384); none.minE.value >= 0) return none;  // no ringing: λ = 0
    constexpr double kLargest = 1e8;  // w_1 = 2.5e-9: the DC term alone, in effect
    if (attempt(kLargest, 4096).minE.value < 0) {
        Windowed r = attempt(kLargest, 16384);
        r.nonNegative = false;
        return r;
    }
    double lo = 1e-12, hi = kLargest;
    for (int it = 0; it < 60 && hi / lo > 1.001; ++it) {
        const double mid = std::sqrt(lo * hi);
        (attempt(mid, 4096).minE.value >= 0 ? hi : lo) = mid;
    }
    // The search used a coarser sphere; widen λ until the dense one agrees.
    Windowed r = attempt(hi, 16384);
    while (r.minE.value < 0 && hi < kLargest) r = attempt(hi *= 1.05, 16384);
    return r;
}

}  // namespace

Windowed applyWindow(const SHCoefficients& sh, const WindowSpec& spec) {
    if (sh.quantity != Quantity::Radiance) throw Error("", "windows apply to radiance coefficients");
    const bool search = spec.kind == WindowSpec::Kind::Auto || (spec.kind == WindowSpec::Kind::Sloan && spec.lambda < 0);
    if (search) {
        if (spec.kind == WindowSpec::Kind::Auto) {
            Windowed plain{windowed(sh, {WindowSpec::Kind::None}), {}, true};
            plain.minE = minIrradiance(plain.sh);
            if (plain.minE.value >= 0) return plain;
        }
        return smallestSloan(sh);
    }
    Windowed r{windowed(sh, spec), {}, true};
    r.minE = minIrradiance(r.sh);
    r.nonNegative = r.minE.value >= 0;
    return r;
}

}  // namespace shbake
