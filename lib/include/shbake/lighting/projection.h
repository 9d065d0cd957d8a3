// Projection of a lat-long probe onto SH: L_lm = Σ_pixels L(d) Y_lm(d) Δω
// with exact pixel solid angles, accumulated in double.
//
// Separable: in the probe's own frame (polar axis = world +Y) each row has a
// single θ, so its contribution is Q_l^m(cos θ) sin^m θ times the row's
// Fourier sums Σ_c L(c) {cos, sin}(m φ_c). Cost W·H·(2L+1) per channel, plus
// a fixed rotation of the result into the world frame. Rows are read a block
// at a time; memory does not depend on H.
#pragma once
#include "shbake/lighting/coefficients.h"
#include "shbake/probe/probe.h"
#include "shbake/core/rotation.h"

namespace shbake {

struct ProjectionOptions {
    int lmax = 2;
    Rotation rotation;  // turns the probe (rotation.h); yaw alone = --rotate-y
};

// Radiance coefficients; reads every row of `probe` once, in order.
// Deterministic: the result does not depend on the number of threads.
SHCoefficients projectProbe(ProbeReader& probe, const ProjectionOptions& options);

}  // namespace shbake
