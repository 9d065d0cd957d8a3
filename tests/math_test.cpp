// The basic types: the 4×4 convention (row-major, column vectors), inverse,
// glTF's column-major matrices, luminance and the Fibonacci sphere.
#include "shbake/core/math.h"

#include <gtest/gtest.h>

#include <cmath>

namespace shbake {
namespace {

// A rigid motion times a non-uniform scale, with a translation: affine and
// invertible, entries of order 1.
Mat4 someAffine() {
    const double c = std::cos(0.7), s = std::sin(0.7);
    return {{{2 * c, 0, 3 * s, 1.5}, {0, 0.5, 0, -2}, {-2 * s, 0, 3 * c, 4}, {0, 0, 0, 1}}};
}

TEST(Math, Mat4ActsOnColumnVectorsAndMultiplyAppliesTheRightFactorFirst) {
    Mat4 t = identityMat4(), s = identityMat4();
    t[0][3] = 5;  // translate x by 5
    s[0][0] = 2;  // scale x by 2
    // Exact: small integers.
    EXPECT_EQ(transformPoint(multiply(t, s), {1, 0, 0})[0], 7.0);  // scale, then translate
    EXPECT_EQ(transformPoint(multiply(s, t), {1, 0, 0})[0], 12.0);
    EXPECT_EQ(transformDirection(t, {1, 0, 0})[0], 1.0);  // directions ignore translation
}

TEST(Math, InverseTimesMatrixIsIdentity) {
    Mat4 inv;
    ASSERT_TRUE(inverse(someAffine(), inv));
    const Mat4 p = multiply(inv, someAffine());
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) EXPECT_NEAR(p[i][j], i == j ? 1.0 : 0.0, 1e-14);  // a few ulps of order-1 entries
}

TEST(Math, InverseRefusesSingularMatrices) {
    Mat4 m = someAffine(), r = identityMat4();
    for (int j = 0; j < 4; ++j) m[1][j] = 2 * m[0][j];  // two dependent rows
    EXPECT_FALSE(inverse(m, r));
    EXPECT_EQ(r, identityMat4());  // untouched
    m[0][0] = NAN;
    EXPECT_FALSE(inverse(m, r));
}

TEST(Math, ColumnMajorIsGltfOrder) {
    // glTF's translation sits in elements 12..14.
    const Mat4 m = fromColumnMajor({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 7, 8, 9, 1});
    EXPECT_EQ(transformPoint(m, {0, 0, 0}), (Vec3{7, 8, 9}));
    EXPECT_EQ(m[0][3], 7.0);
}

TEST(Math, LinearDeterminantSignsMirrors) {
    Mat4 m = identityMat4();
    EXPECT_EQ(linearDeterminant(m), 1.0);
    m[2][2] = -3;
    EXPECT_EQ(linearDeterminant(m), -3.0);
    EXPECT_NEAR(linearDeterminant(someAffine()), 3.0, 1e-14);  // 2·0.5·3, rotation has det 1; rounding only
}

TEST(Math, VectorOperations) {
    EXPECT_EQ(cross(Vec3{1, 0, 0}, Vec3{0, 1, 0}), (Vec3{0, 0, 1}));  // right-handed
    EXPECT_EQ(dot(Vec3{1, 2, 3}, Vec3{4, 5, 6}), 32.0);
    EXPECT_EQ(normalized(Vec3{0, 0, 0}), (Vec3{0, 0, 0}));
    EXPECT_NEAR(length(normalized(Vec3{3, -4, 12})), 1.0, 1e-15);  // one rounding per operation
}

TEST(Math, LuminanceIsRec709) {
    EXPECT_NEAR(luminance({1, 1, 1}), 1.0, 1e-15);  // the weights sum to 1, up to rounding
    EXPECT_EQ(luminance({0, 1, 0}), 0.7152);
}

TEST(Math, FibonacciSphereIsUnitAndBalanced) {
    for (int count : {1, 2, 7, 1000}) {
        const std::vector<Vec3> n = fibonacciSphere(count);
        ASSERT_EQ(int(n.size()), count);
        Vec3 mean{0, 0, 0};
        for (const Vec3& v : n) {
            EXPECT_NEAR(length(v), 1.0, 1e-15);  // sqrt and cos/sin rounding
            for (int c = 0; c < 3; ++c) mean[c] += v[c] / count;
        }
        // z is exactly balanced (symmetric about 0); x, y to the lattice's
        // O(1/count) imbalance.
        EXPECT_NEAR(mean[2], 0.0, 1e-12);
        if (count >= 1000) {
            EXPECT_LT(length(mean), 2.0 / count);
        }
    }
    EXPECT_TRUE(fibonacciSphere(0).empty());
    EXPECT_TRUE(fibonacciSphere(-3).empty());
}

}  // namespace
}  // namespace shbake
