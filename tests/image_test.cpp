// Tests of lib/src/probe/image.cpp and the readers and writers it chooses between
// (image_source.h: OpenEXR through OpenEXR, Radiance RGBE by shbake's own
// code, PNG through libpng, other formats through the OpenImageIO plugin).
// OpenImageIO, linked into this test, is the independent reader and writer
// every result is checked against.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include "probe/image_source.h"
#include "shbake/probe/colour.h"
#include "shbake/core/error.h"
#include "shbake/probe/image.h"
#include "test_util.h"

using namespace shbake;
using shbake::test::tempDir;
namespace fs = std::filesystem;

namespace {

struct Read {
    int width = 0, height = 0, channels = 0;
    std::vector<float> px;
    OIIO::ImageSpec spec;
};

// The whole first subimage as float, through OpenImageIO.
Read readWithOiio(const std::string& path) {
    Read r;
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);  // alpha as stored, as shbake reads it
    auto in = OIIO::ImageInput::open(path, &config);
    EXPECT_TRUE(in) << path << ": " << OIIO::geterror();
    if (!in) return r;
    r.spec = in->spec();
    r.width = r.spec.width, r.height = r.spec.height, r.channels = r.spec.nchannels;
    r.px.resize(std::size_t(r.width) * r.height * r.channels);
    EXPECT_TRUE(in->read_image(0, 0, 0, r.channels, OIIO::TypeFloat, r.px.data())) << in->geterror();
    return r;
}

// The same through shbake's reader (image_source.h), in blocks of `block` rows.
Read readWithShbake(const std::string& path, int block = 5) {
    Read r;
    auto in = detail::openImage(path, std::int64_t(1) << 30);
    r.width = in->info().width, r.height = in->info().height, r.channels = in->info().channels;
    std::vector<float> rows;
    for (int y = 0; y < r.height; y += block) {
        in->readRows(y, std::min(r.height, y + block), rows);
        r.px.insert(r.px.end(), rows.begin(), rows.end());
    }
    return r;
}

// Pixels of every kind a bake writes: smooth, negative (lossy inputs), zero,
// huge (a sun), tiny.
std::vector<float> testPixels(int w, int h, int channels) {
    std::vector<float> px(std::size_t(w) * h * channels);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < channels; ++c)
                px[(std::size_t(y) * w + x) * channels + c] = float(0.1 + 0.8 * std::sin(0.3 * x + 0.7 * y + c) * std::sin(0.3 * x + 0.7 * y + c));
    px[0] = -0.25f, px[1] = 0, px[2] = 6.5e4f;
    px[channels] = 1e-20f;
    return px;
}

void writeBytes(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }

std::string readBytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
}

std::string causeOf(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.cause();
    }
    return "(no error)";
}

}  // namespace

TEST(WriteExr, FloatPixelsAndMetadataReadBackExactly) {
    const std::string dir = tempDir("image_exr");
    const int w = 37, h = 21;  // odd sizes: no chunk or tile lines up
    for (int channels : {3, 4}) {
        const std::vector<float> px = testPixels(w, h, channels);
        const std::string path = dir + "/out" + std::to_string(channels) + ".exr";
        writeImage(path, w, h, channels, px, {{"shbake:lmax", "4"}, {"shbake:frame", "glTF world"}});
        const Read oiio = readWithOiio(path), own = readWithShbake(path);
        EXPECT_EQ(oiio.px, px);  // 32-bit float: exact
        EXPECT_EQ(own.px, px);
        EXPECT_EQ(oiio.spec.get_string_attribute("compression"), "zip");
        EXPECT_EQ(oiio.spec.get_string_attribute("shbake:lmax"), "4");
        EXPECT_EQ(oiio.spec.get_string_attribute("shbake:frame"), "glTF world");
        EXPECT_EQ(oiio.spec.get_string_attribute("DateTime"), "");  // no clock in the bytes
        const std::vector<std::string> names = {"R", "G", "B", "A"};
        EXPECT_EQ(oiio.spec.channelnames, std::vector<std::string>(names.begin(), names.begin() + channels));
        EXPECT_EQ(detail::openImage(path, 1 << 20)->info().channelNames, oiio.spec.channelnames);  // R G B (A), not B G R
    }
}

TEST(WriteExr, SourceDateEpochIsTheOnlyTimeAndBytesRepeat) {
    const std::string dir = tempDir("image_exr_date");
    const std::vector<float> px = testPixels(8, 4, 3);
    ::setenv("SOURCE_DATE_EPOCH", "1000", 1);
    writeImage(dir + "/a.exr", 8, 4, 3, px, {});
    ::unsetenv("SOURCE_DATE_EPOCH");
    EXPECT_EQ(readWithOiio(dir + "/a.exr").spec.get_string_attribute("DateTime"), "1970:01:01 00:16:40");
    writeImage(dir + "/b.exr", 8, 4, 3, px, {});
    writeImage(dir + "/c.exr", 8, 4, 3, px, {});
    EXPECT_EQ(readBytes(dir + "/b.exr"), readBytes(dir + "/c.exr"));
}

TEST(WriteHdr, OpenImageIOAndShbakeDecodeTheSameRgbe) {
    // Widths: flat scanlines (< 8), run-length ones, and one long enough for
    // runs of 127 and literals of 128 to be split.
    const std::string dir = tempDir("image_hdr");
    for (int w : {5, 64, 300}) {
        const int h = 7;
        std::vector<float> px = testPixels(w, h, 3);
        px[0] = 0;  // RGBE has no negatives: written as 0
        for (int x = 0; x < w; ++x)  // a constant row: one run per component
            for (int c = 0; c < 3; ++c) px[(std::size_t(3) * w + x) * 3 + c] = 0.75f;
        const std::string path = dir + "/out" + std::to_string(w) + ".hdr";
        writeImage(path, w, h, 3, px, {});
        const Read oiio = readWithOiio(path), own = readWithShbake(path, 3);
        SCOPED_TRACE(path);
        ASSERT_EQ(oiio.px.size(), px.size());
        EXPECT_EQ(own.px, oiio.px);  // two decoders of the same bytes agree exactly
        // RGBE keeps 8-bit mantissas under the largest channel's exponent e
        // (max in [2^(e-1), 2^e)) and truncates: each value is below the
        // original by less than one step 2^(e-8) ≤ max/128.
        for (std::size_t p = 0; p < px.size() / 3; ++p) {
            const float m = std::max({px[3 * p], px[3 * p + 1], px[3 * p + 2]});
            for (int c = 0; c < 3; ++c) {
                EXPECT_LE(own.px[3 * p + c], px[3 * p + c]) << "pixel " << p;
                EXPECT_GT(own.px[3 * p + c], px[3 * p + c] - m / 128 - 1e-30f) << "pixel " << p;
            }
        }
    }
}

TEST(ReadHdr, FilesWrittenByOpenImageIODecodeAsItDecodesThem) {
    const std::string dir = tempDir("image_hdr_oiio");
    for (int w : {6, 96, 1000}) {
        const int h = 5;
        const std::vector<float> px = testPixels(w, h, 3);
        const std::string path = dir + "/oiio" + std::to_string(w) + ".hdr";
        auto out = OIIO::ImageOutput::create(path);
        ASSERT_TRUE(out->open(path, OIIO::ImageSpec(w, h, 3, OIIO::TypeFloat)));
        ASSERT_TRUE(out->write_image(OIIO::TypeFloat, px.data()));
        ASSERT_TRUE(out->close());
        EXPECT_EQ(readWithShbake(path, 2).px, readWithOiio(path).px) << path;
    }
}

TEST(WritePng, DisplayCodesAndTextReadBack) {
    const std::string dir = tempDir("image_png");
    const int w = 19, h = 6;
    for (int channels : {3, 4}) {
        std::vector<float> px = testPixels(w, h, channels);
        const std::string path = dir + "/out" + std::to_string(channels) + ".png";
        writeImage(path, w, h, channels, px, {{"shbake:layout", "latlong"}});
        const Read oiio = readWithOiio(path), own = readWithShbake(path);
        EXPECT_EQ(own.px, oiio.px);  // libpng's codes, scaled by 1/255 by both
        EXPECT_EQ(oiio.spec.get_string_attribute("shbake:layout"), "latlong");
        // Colour through the display transform (colour.h), alpha as it is,
        // clamped to [0, 1] and rounded to the nearest code.
        std::vector<float> rgb;
        for (std::size_t i = 0; i < px.size() / channels; ++i)
            for (int c = 0; c < 3; ++c) rgb.push_back(px[i * channels + c]);
        ColourConverter::toDisplay().apply(rgb.data(), (long long)rgb.size() / 3);
        for (std::size_t i = 0; i < px.size() / channels; ++i)
            for (int c = 0; c < channels; ++c) {
                const float v = c < 3 ? rgb[i * 3 + c] : px[i * channels + c];
                const float code = std::round(std::clamp(v, 0.0f, 1.0f) * 255);
                EXPECT_EQ(own.px[i * channels + c], code * (1.0f / 255.0f)) << "pixel " << i << " channel " << c;
            }
    }
}

TEST(ReadImage, EachFormatHasOneReaderChosenBySignature) {
    const std::string dir = tempDir("image_dispatch");
    const std::vector<float> px = testPixels(8, 4, 3);
    writeImage(dir + "/a.exr", 8, 4, 3, px, {});
    writeImage(dir + "/a.png", 8, 4, 3, px, {});
    writeImage(dir + "/a.jpg", 8, 4, 3, px, {});
    fs::copy_file(dir + "/a.exr", dir + "/exr-named.hdr", fs::copy_options::overwrite_existing);
    fs::copy_file(dir + "/a.png", dir + "/png-named.jpg", fs::copy_options::overwrite_existing);
    EXPECT_EQ(detail::openImage(dir + "/exr-named.hdr", 1 << 20)->info().format, "openexr");
    EXPECT_EQ(detail::openImage(dir + "/png-named.jpg", 1 << 20)->info().format, "png");
    EXPECT_EQ(detail::openImage(dir + "/a.jpg", 1 << 20)->info().format, "jpeg");  // the OpenImageIO plugin
    // A file that is not what its extension says is refused by that
    // format's reader, not handed to another one.
    writeBytes(dir + "/text.exr", "not an image");
    writeBytes(dir + "/text.png", "not an image");
    writeBytes(dir + "/text.hdr", "not an image");
    EXPECT_NE(causeOf([&] { detail::openImage(dir + "/text.exr", 1 << 20); }).find("not an OpenEXR file"), std::string::npos);
    EXPECT_NE(causeOf([&] { detail::openImage(dir + "/text.png", 1 << 20); }).find("Not a PNG file"), std::string::npos);
    EXPECT_NE(causeOf([&] { detail::openImage(dir + "/text.hdr", 1 << 20); }).find("not a Radiance file"), std::string::npos);
}

TEST(ReadImage, TexturesInMemory) {
    const std::string dir = tempDir("image_memory");
    const std::vector<float> px = testPixels(8, 4, 3);
    writeImage(dir + "/t.png", 8, 4, 3, px, {});
    writeImage(dir + "/t.jpg", 8, 4, 3, px, {});
    writeImage(dir + "/t.exr", 8, 4, 3, px, {});
    for (const char* name : {"t.png", "t.jpg"}) {
        const std::string bytes = readBytes(dir + "/" + name);
        auto in = detail::openImage(name, reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), 1 << 20);
        std::vector<float> got;
        in->readRows(0, 4, got);
        EXPECT_EQ(got, readWithOiio(dir + "/" + name).px) << name;
    }
    const std::string exr = readBytes(dir + "/t.exr");
    EXPECT_NE(causeOf([&] { detail::openImage("t.exr", reinterpret_cast<const unsigned char*>(exr.data()), exr.size(), 1 << 20); })
                  .find("not glTF textures"),
              std::string::npos);
}

TEST(WriteImage, RefusedWritesLeaveNothing) {
    const std::string dir = tempDir("image_refused");
    const std::vector<float> px = testPixels(8, 4, 4);
    EXPECT_NE(causeOf([&] { writeImage(dir + "/a.bmp", 8, 4, 4, px, {}); }).find("unknown image extension"), std::string::npos);
    EXPECT_NE(causeOf([&] { writeImage(dir + "/a.hdr", 8, 4, 4, px, {}); }).find("no alpha"), std::string::npos);
    EXPECT_TRUE(fs::is_empty(dir));
}
