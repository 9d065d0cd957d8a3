// Test fixtures that several test programs, the fuzzers' seed writer and the
// benchmarks build alike: base64 for glTF data URIs, float EXR files, and a
// UV sphere. Header-only and independent of libshbake (OpenImageIO writes
// the images), so that a fixture never shares a bug with the code it tests.
#pragma once
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <OpenImageIO/imageio.h>

namespace shbake::fixtures {

// RFC 4648 base64 with '=' padding (glTF data URIs: "data:...;base64,").
inline std::string base64(std::string_view bytes) {
    static constexpr const char* kDigits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    for (std::size_t i = 0; i < bytes.size(); i += 3) {
        auto byte = [&](std::size_t k) { return k < bytes.size() ? std::uint32_t(std::uint8_t(bytes[k])) : 0u; };
        const std::uint32_t v = byte(i) << 16 | byte(i + 1) << 8 | byte(i + 2);
        for (std::size_t k = 0; k < 4; ++k) out += i + k <= bytes.size() ? kDigits[(v >> (18 - 6 * k)) & 63] : '=';
    }
    return out;
}
inline std::string base64(const std::vector<unsigned char>& bytes) {
    return base64(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

// The bytes of base64 `text`, up to its padding or the first character
// that is not a base64 digit.
inline std::string base64Decode(std::string_view text) {
    static constexpr const char* kDigits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    std::uint32_t v = 0;
    int bits = 0;
    for (char c : text) {
        const char* at = c ? std::strchr(kDigits, c) : nullptr;
        if (!at) break;
        v = v << 6 | std::uint32_t(at - kDigits);
        bits += 6;
        if (bits >= 8) bits -= 8, out += char(v >> bits & 0xff);
    }
    return out;
}

// A W×H EXR (or any file OpenImageIO writes by its extension) of `channels`
// interleaved float channels, stored as `stored` (float, or half);
// `compression` "" keeps the writer's default. Throws std::runtime_error
// when it cannot be written.
inline void writeFloatImage(const std::string& path, int width, int height, int channels, const float* pixels,
                            const std::string& compression = "zip", OIIO::TypeDesc stored = OIIO::TypeFloat) {
    auto out = OIIO::ImageOutput::create(path);
    OIIO::ImageSpec spec(width, height, channels, stored);
    if (!compression.empty()) spec.attribute("compression", compression);
    if (!out || !out->open(path, spec) || !out->write_image(OIIO::TypeFloat, pixels) || !out->close())
        throw std::runtime_error("cannot write " + path);
}

// A UV sphere of radius r about c: `stacks` bands from +Y to −Y, `slices`
// around it, one vertex at each pole; normals point outward; triangles are
// counter-clockwise seen from outside.
struct SphereMesh {
    std::vector<std::array<float, 3>> positions, normals;
    std::vector<std::uint32_t> triangles;  // three indices each
};
inline SphereMesh uvSphere(double cx, double cy, double cz, double r, int stacks, int slices) {
    constexpr double kPi = std::numbers::pi;
    SphereMesh m;
    for (int i = 0; i <= stacks; ++i) {
        const double theta = kPi * i / stacks;
        const int ring = (i == 0 || i == stacks) ? 1 : slices;
        for (int j = 0; j < ring; ++j) {
            const double phi = 2 * kPi * j / slices;
            const double n[3] = {std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi)};
            m.positions.push_back({float(cx + r * n[0]), float(cy + r * n[1]), float(cz + r * n[2])});
            m.normals.push_back({float(n[0]), float(n[1]), float(n[2])});
        }
    }
    auto index = [&](int i, int j) -> std::uint32_t {
        if (i == 0) return 0;
        if (i == stacks) return std::uint32_t(1 + (stacks - 1) * slices);
        return std::uint32_t(1 + (i - 1) * slices + (j % slices));
    };
    for (int i = 0; i < stacks; ++i)
        for (int j = 0; j < slices; ++j) {
            const std::uint32_t a = index(i, j), b = index(i, j + 1), c = index(i + 1, j), d = index(i + 1, j + 1);
            if (i != 0) m.triangles.insert(m.triangles.end(), {a, b, c});
            if (i != stacks - 1) m.triangles.insert(m.triangles.end(), {b, d, c});
        }
    return m;
}

}  // namespace shbake::fixtures
