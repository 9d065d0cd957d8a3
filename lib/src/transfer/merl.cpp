#include "shbake/transfer/merl.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>

#include "shbake/core/error.h"

namespace shbake {

namespace {

constexpr double kHalfPi = std::numbers::pi / 2;

// v turned about +z by angle a.
Vec3 turnZ(const Vec3& v, double a) {
    const double c = std::cos(a), s = std::sin(a);
    return {c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]};
}
// v turned about +y by angle a.
Vec3 turnY(const Vec3& v, double a) {
    const double c = std::cos(a), s = std::sin(a);
    return {c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]};
}

int clampIndex(double x, int size) { return std::clamp(int(std::floor(x)), 0, size - 1); }

}  // namespace

std::array<double, 3> halfDifferenceAngles(const Vec3& wi, const Vec3& wo) {
    const Vec3 h = normalized(add(wi, wo));
    const double thetaH = std::acos(std::clamp(h[2], -1.0, 1.0)), phiH = std::atan2(h[1], h[0]);
    // wi in the frame where h is +z: undo φ_h about n, then θ_h about the binormal.
    const Vec3 d = turnY(turnZ(normalized(wi), -phiH), -thetaH);
    const double thetaD = std::acos(std::clamp(d[2], -1.0, 1.0));
    double phiD = std::atan2(d[1], d[0]);
    if (phiD < 0) phiD += std::numbers::pi;  // reciprocity: φ_d and φ_d + π are the same cell
    return {thetaH, thetaD, phiD};
}

std::size_t merlCell(double thetaH, double thetaD, double phiD) {
    const int ih = thetaH <= 0 ? 0 : clampIndex(std::sqrt(thetaH / kHalfPi) * kMerlThetaH, kMerlThetaH);
    const int id = clampIndex(thetaD / kHalfPi * kMerlThetaD, kMerlThetaD);
    const int ip = clampIndex(phiD / std::numbers::pi * kMerlPhiD, kMerlPhiD);
    return (std::size_t(ih) * kMerlThetaD + std::size_t(id)) * kMerlPhiD + std::size_t(ip);
}

double MerlBrdf::eval(int channel, const Vec3& wi, const Vec3& wo) const {
    if (!(wi[2] > 0) || !(wo[2] > 0)) return 0;
    const auto a = halfDifferenceAngles(wi, wo);
    return table[std::size_t(channel) * kMerlCells + merlCell(a[0], a[1], a[2])];
}

MerlBrdf readMerl(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path, "cannot open the measured BRDF (" + std::string(std::strerror(errno)) + ")");
    std::int32_t dims[3];
    if (!in.read(reinterpret_cast<char*>(dims), sizeof dims))
        throw Error(path, "not a MERL BRDF: shorter than its 12-byte header");
    if (dims[0] != kMerlThetaH || dims[1] != kMerlThetaD || dims[2] != kMerlPhiD)
        throw Error(path, "not a MERL BRDF: dimensions " + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" +
                              std::to_string(dims[2]) + ", not 90x90x180");
    MerlBrdf m;
    m.path = path;
    m.table.resize(3 * kMerlCells);
    in.read(reinterpret_cast<char*>(m.table.data()), std::streamsize(m.table.size() * sizeof(double)));
    const std::size_t got = std::size_t(in.gcount());
    if (got != m.table.size() * sizeof(double))
        throw Error(path, "MERL BRDF truncated: " + std::to_string(12 + got) + " bytes, the 90x90x180 header needs " +
                              std::to_string(12 + m.table.size() * sizeof(double)));
    if (in.peek() != std::char_traits<char>::eof()) throw Error(path, "MERL BRDF: bytes after the 3 x 90x90x180 values");
    for (std::size_t k = 0; k < m.table.size(); ++k) {
        double& v = m.table[k];
        if (!std::isfinite(v))
            throw Error(path, "MERL BRDF: value " + std::to_string(k % kMerlCells) + " of channel " + "RGB"[k / kMerlCells] +
                                  " is not finite");
        v = std::max(0.0, v) * kMerlScale[k / kMerlCells];
    }
    return m;
}

}  // namespace shbake
