// Windowing SH coefficients against ringing: L'_lm = w_l L_lm, w_0 = 1.
//
//   none          w_l = 1
//   hann          w_l = ½ (1 + cos(π l / (lmax + 1)))
//   lanczos       w_l = sinc(π l / (lmax + 1)) = sin x / x
//   sloan=λ       w_l = 1 / (1 + λ l² (l + 1)²), the Laplacian (Tikhonov)
//                 window of Sloan, "Deringing Spherical Harmonics" (2017)
//   sloan         the Sloan window with the smallest λ keeping E ≥ 0
//   auto          none if the reconstructed irradiance is ≥ 0 everywhere,
//                 else the smallest-λ Sloan window that makes it so: the
//                 mildest window in a family that ends at the DC term alone
// "E ≥ 0" is checked on the dense Fibonacci sphere of minIrradiance().
#pragma once
#include <string>
#include <vector>

#include "shbake/lighting/coefficients.h"

namespace shbake {

struct WindowSpec {
    enum class Kind { None, Hann, Lanczos, Sloan, Auto } kind = Kind::None;
    double lambda = -1;  // Sloan's λ; < 0 = search the smallest that keeps E ≥ 0
};

// "none", "hann", "lanczos", "sloan", "sloan=0.05", "auto"; throws Error("", ...).
WindowSpec parseWindow(const std::string& text);

// w_l for l = 0..lmax.
std::vector<double> windowWeights(const WindowSpec& spec, int lmax);

// The outcome of windowing: the windowed coefficients (their `window` field
// names the window and λ, e.g. "sloan=0.0123"), and the minimum irradiance
// they reconstruct. `nonNegative` is false when no window in the family
// reaches E ≥ 0 (a probe whose mean radiance is ≤ 0).
struct Windowed {
    SHCoefficients sh;
    MinIrradiance minE;
    bool nonNegative = true;
};
Windowed applyWindow(const SHCoefficients& radiance, const WindowSpec& spec);

}  // namespace shbake
