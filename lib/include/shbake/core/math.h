// The basic types every stage shares, and the few operations on them.
//
//  - Vec3: a point or direction in double; Float3/Float2: the float storage
//    of mesh data (glTF's FLOAT), converted to Vec3 for arithmetic.
//  - Mat3, Mat4: row-major, m[row][col], acting on column vectors: y = M x,
//    so multiply(A, B) applies B first. glTF stores node matrices
//    column-major: fromColumnMajor() reads them.
//  - RGB: linear Rec.709 in double.
#pragma once
#include <array>
#include <cmath>
#include <vector>

namespace shbake {

using Vec3 = std::array<double, 3>;
using Float3 = std::array<float, 3>;
using Float2 = std::array<float, 2>;
using RGB = std::array<double, 3>;
using Mat3 = std::array<std::array<double, 3>, 3>;
using Mat4 = std::array<std::array<double, 4>, 4>;

inline Vec3 toVec3(const Float3& f) { return {f[0], f[1], f[2]}; }
inline Float3 toFloat3(const Vec3& v) { return {float(v[0]), float(v[1]), float(v[2])}; }
inline Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double length(const Vec3& v) { return std::sqrt(dot(v, v)); }
// v / |v|, or (0, 0, 0) for a zero (or non-finite-length) vector.
inline Vec3 normalized(const Vec3& v) {
    const double l = length(v);
    return l > 0 ? Vec3{v[0] / l, v[1] / l, v[2] / l} : Vec3{0, 0, 0};
}

Mat3 identityMat3();
Mat3 multiply(const Mat3& a, const Mat3& b);
Vec3 multiply(const Mat3& m, const Vec3& v);
Mat3 transpose(const Mat3& m);

Mat4 identityMat4();
Mat4 multiply(const Mat4& a, const Mat4& b);
// The inverse by cofactors; false (and r untouched) when the determinant is
// zero or not finite.
bool inverse(const Mat4& m, Mat4& r);
// glTF's 16 numbers (column-major) as a Mat4.
Mat4 fromColumnMajor(const std::array<double, 16>& c);
Vec3 transformPoint(const Mat4& m, const Vec3& p);      // (M (p, 1)).xyz
Vec3 transformDirection(const Mat4& m, const Vec3& d);  // upper 3×3 times d
// The determinant of the upper 3×3 (negative: the transform mirrors, and
// triangle winding flips).
double linearDeterminant(const Mat4& m);
// The spacing of floats at |x| (ray-origin offsets that must move a float).
double ulpAt(double x);

// Rec.709 relative luminance Y of linear RGB.
inline double luminance(const RGB& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

// The n-point Gauss–Legendre rule on [−1, 1] (exact for polynomials of
// degree 2n − 1): nodes x (descending) and weights w, by Newton's method on
// P_n and w = 2 / ((1 − x²) P'_n(x)²).
void gaussLegendre(int n, std::vector<double>& x, std::vector<double>& w);

// `count` unit vectors spread evenly over the sphere (the Fibonacci
// lattice: z = 1 − (2i+1)/count, longitude advancing by the golden angle).
std::vector<Vec3> fibonacciSphere(int count);

}  // namespace shbake
