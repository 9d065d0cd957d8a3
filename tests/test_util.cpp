#include "test_util.h"

#include <filesystem>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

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
