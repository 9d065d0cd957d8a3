// Tests of lib/src/probe/colour.cpp: conversions through OpenColorIO with the
// bundled config (share/ocio/config.ocio) against the closed forms of the
// transforms it names, and the choice of a file's default colour space.
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include "shbake/probe/colour.h"
#include "shbake/core/error.h"
#include "shbake/probe/probe.h"
#include "test_util.h"

using namespace shbake;
using shbake::test::tempDir;

namespace {

// IEC 61966-2-1, the sRGB transfer function: code value → linear.
double srgbToLinear(double v) { return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4); }

// OCIO evaluates the ExponentWithLinear transform in float: a few float
// ulps of values ≤ 1.
constexpr double kOcioTolerance = 1e-6;

std::vector<float> ramp() {  // code values 0, 1/64, ..., 1 as grey RGB triples
    std::vector<float> v;
    for (int i = 0; i <= 64; ++i) v.insert(v.end(), 3, float(i) / 64);
    return v;
}

}  // namespace

TEST(Colour, SrgbTextureDecodesByTheClosedForm) {
    std::vector<float> px = ramp();
    const std::vector<float> codes = px;
    const ColourConverter c("srgb_texture", kWorkingSpace);
    EXPECT_FALSE(c.isNoOp());
    c.apply(px.data(), (long long)px.size() / 3);
    for (std::size_t i = 0; i < px.size(); ++i)
        EXPECT_NEAR(px[i], srgbToLinear(codes[i]), kOcioTolerance) << "code " << codes[i];
    // Below the 0.04045 knee the curve is the straight line v / 12.92.
    EXPECT_NEAR(px[3 * 2], (2.0 / 64) / 12.92, kOcioTolerance);
}

TEST(Colour, DisplayTransformInvertsTheDecode) {
    std::vector<float> px = ramp();
    const std::vector<float> codes = px;
    ColourConverter("srgb_texture", kWorkingSpace).apply(px.data(), (long long)px.size() / 3);
    ColourConverter::toDisplay().apply(px.data(), (long long)px.size() / 3);
    // Decode then encode in float: the round trip keeps codes to a few ulps.
    for (std::size_t i = 0; i < px.size(); ++i) EXPECT_NEAR(px[i], codes[i], 4 * kOcioTolerance) << "code " << codes[i];
}

TEST(Colour, SameSpaceAndAliasesAreNoOps) {
    EXPECT_TRUE(ColourConverter(kWorkingSpace, kWorkingSpace).isNoOp());
    EXPECT_TRUE(ColourConverter("Linear", kWorkingSpace).isNoOp());  // an alias in the bundled config
    std::vector<float> px = {0.25f, -1.0f, 1e6f};
    ColourConverter(kWorkingSpace, kWorkingSpace).apply(px.data(), 1);
    EXPECT_EQ(px, (std::vector<float>{0.25f, -1.0f, 1e6f}));  // negatives and large values kept exactly
}

TEST(Colour, UnknownNameNamesTheConfig) {
    try {
        ColourConverter c("no_such_space", kWorkingSpace);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.file(), ocioConfigPath());
        EXPECT_NE(e.cause().find("no_such_space"), std::string::npos) << e.what();
    }
}

TEST(Colour, DefaultSpaceFollowsTheFileThenThePixelType) {
    // Nothing declared: floating-point pixels are linear, codes are sRGB.
    EXPECT_EQ(defaultColourSpace(true), kWorkingSpace);
    EXPECT_EQ(defaultColourSpace(false), "srgb_texture");
    // A declaration wins, in OpenImageIO's or the config's spelling.
    EXPECT_EQ(defaultColourSpace(false, "Linear"), kWorkingSpace);
    EXPECT_EQ(defaultColourSpace(false, "lin_rec709"), kWorkingSpace);
    EXPECT_EQ(defaultColourSpace(true, "sRGB"), "srgb_texture");
    // An unknown declaration is ignored.
    EXPECT_EQ(defaultColourSpace(true, "GammaCorrected2.2"), kWorkingSpace);
    EXPECT_EQ(defaultColourSpace(false, "GammaCorrected2.2"), "srgb_texture");
}

// Issue 12 item 11: a float TIFF probe was read as sRGB (the default was
// chosen by format name, and only "openexr" and "hdr" were linear).
TEST(Colour, FloatTiffProbeIsLinearAndByteTiffIsSrgb) {
    const std::string dir = tempDir("colour_tiff");
    const int w = 8, h = 4;
    std::vector<float> px(std::size_t(w) * h * 3, 0.5f);
    for (const OIIO::TypeDesc& type : {OIIO::TypeFloat, OIIO::TypeHalf, OIIO::TypeUInt8}) {
        const std::string path = dir + "/probe_" + type.c_str() + ".tif";
        auto out = OIIO::ImageOutput::create(path);
        ASSERT_TRUE(out);
        ASSERT_TRUE(out->open(path, OIIO::ImageSpec(w, h, 3, type)));
        ASSERT_TRUE(out->write_image(OIIO::TypeFloat, px.data()));
        ASSERT_TRUE(out->close());
        ProbeReader r(path, {});
        std::vector<float> rgb;
        r.readRows(0, h, rgb);
        const bool floating = type != OIIO::TypeUInt8;
        SCOPED_TRACE(path);
        EXPECT_EQ(r.header().format, "tiff");
        EXPECT_EQ(r.header().colorspace, floating ? kWorkingSpace : "srgb_texture");
        // 0.5 is exact in half and float; as a byte it is code 128 (OIIO rounds).
        const double expected = floating ? 0.5 : srgbToLinear(128.0 / 255);
        EXPECT_NEAR(rgb[0], expected, kOcioTolerance);
    }
}
