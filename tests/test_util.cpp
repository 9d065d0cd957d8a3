#include "test_util.h"

#include <cmath>
#include <filesystem>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "shbake/core/sh.h"
#include "shbake/probe/probe.h"
#include "fixtures.h"

namespace shbake::test {

std::string tempDir(const std::string& name) {
    // ctest runs tests in parallel processes: one folder per test and name.
    std::string owner = "no-test";
    if (const auto* info = ::testing::UnitTest::GetInstance()->current_test_info()) {
        owner = std::string(info->test_suite_name()) + "." + info->name();
        for (char& c : owner)
            if (c == '/') c = '_';
    }
    const std::filesystem::path dir = std::filesystem::path(SHBAKE_TEST_TMP) / owner / name;
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir.string();
}

std::string writeLatLongExr(const std::string& path, int width, int height, const RadianceFn& radiance) {
    std::vector<float> px(std::size_t(width) * height * 3);
    for (int r = 0; r < height; ++r)
        for (int c = 0; c < width; ++c) {
            const auto d = latlongDirection((c + 0.5) / width, (r + 0.5) / height);
            radiance(d[0], d[1], d[2], &px[(std::size_t(r) * width + c) * 3]);
        }
    return writeExrPixels(path, width, height, px);
}

std::string writeExrPixels(const std::string& path, int width, int height, const std::vector<float>& px, bool half,
                           const std::string& compression) {
    fixtures::writeFloatImage(path, width, height, 3, px.data(), compression, half ? OIIO::TypeHalf : OIIO::TypeFloat);
    return path;
}

std::string samplePath(const std::string& name) { return std::string(SHBAKE_SAMPLES) + "/" + name; }

ScenePrimitive sphere(double cx, double cy, double cz, double r, int stacks, int slices) {
    fixtures::SphereMesh m = fixtures::uvSphere(cx, cy, cz, r, stacks, slices);
    ScenePrimitive p;
    p.nodeName = "sphere";
    p.positions = std::move(m.positions);
    p.normals = std::move(m.normals);
    p.triangles = std::move(m.triangles);
    return p;
}

ScenePrimitive seamSphere(int rings, int segments, double r, const Vec3& c) {
    constexpr double kPi = std::numbers::pi;
    ScenePrimitive p;
    for (int i = 0; i <= rings; ++i)
        for (int j = 0; j <= segments; ++j) {
            const double theta = kPi * i / rings, phi = 2 * kPi * j / segments;
            const double n[3] = {std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi)};
            p.positions.push_back({float(c[0] + r * n[0]), float(c[1] + r * n[1]), float(c[2] + r * n[2])});
            p.normals.push_back({float(n[0]), float(n[1]), float(n[2])});
            p.uv0.push_back({float(double(j) / segments), float(double(i) / rings)});
        }
    auto at = [&](int i, int j) { return std::uint32_t(i * (segments + 1) + j); };
    for (int i = 0; i < rings; ++i)
        for (int j = 0; j < segments; ++j) {
            if (i > 0) p.triangles.insert(p.triangles.end(), {at(i, j), at(i, j + 1), at(i + 1, j)});
            if (i < rings - 1) p.triangles.insert(p.triangles.end(), {at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)});
        }
    return p;
}

SHCoefficients testLighting(int lmax) {
    SHCoefficients sh;
    sh.lmax = lmax;
    sh.rgb.resize(shCount(lmax));
    for (int i = 0; i < shCount(lmax); ++i)
        for (int c = 0; c < 3; ++c) sh.rgb[i][c] = i == 0 ? 1.5 + 0.3 * c : 0.35 * std::sin(1.7 * i + 2.1 * c + 0.4) / (1 + 0.3 * i);
    return sh;
}

ScenePrimitive plane(double h, int n) {
    ScenePrimitive p;
    p.nodeName = "plane";
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
            p.positions.push_back({float(-h + 2 * h * j / n), 0.0f, float(-h + 2 * h * i / n)});
            p.normals.push_back({0, 1, 0});
        }
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            const std::uint32_t a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
            p.triangles.insert(p.triangles.end(), {a, c, b, b, c, d});
        }
    return p;
}

}  // namespace shbake::test
