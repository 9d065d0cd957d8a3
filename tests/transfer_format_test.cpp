// The transfer format (transfer_format.h): names, packing, metadata and the
// reader's checks, with no scene and no rays.
#include "shbake/mesh/transfer_format.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include <gtest/gtest.h>

#include "shbake/core/error.h"

namespace shbake {
namespace {

using nlohmann::json;

TEST(TransferFormat, AttributeNamesRoundTripAndOthersAreNotOurs) {
    for (int i : {0, 1, 9, 10, 74}) EXPECT_EQ(transferAttributeIndex(transferAttributeName(i)), i);
    for (const char* other : {"_PRT_", "_PRT_x", "_PRT_01", "_PRT_-1", "_PRT_+1", "_PRT_1x", "PRT_1", "_prt_1", "NORMAL",
                              "_PRT_1234567890"})
        EXPECT_FALSE(transferAttributeIndex(other).has_value()) << other;
}

TEST(TransferFormat, LayoutCountsAttributes) {
    EXPECT_EQ((TransferLayout{2, 1}.attributesPerChannel()), 3);
    EXPECT_EQ((TransferLayout{4, 1}.attributesPerChannel()), 7);
    EXPECT_EQ((TransferLayout{8, 3}.attributeCount()), 63);
}

// Packing: ⌈(lmax+1)²/4⌉ VEC4 per channel, channel-major, zero padded; the
// decoder puts every value back where it came from.
TEST(TransferFormat, EncodeThenDecodeIsTheIdentity) {
    const TransferLayout layout{2, 3};
    std::vector<float> values;
    for (int s = 0; s < 2; ++s)
        for (int c = 0; c < 3; ++c)
            for (int i = 0; i < 9; ++i) values.push_back(float(100 * s + 10 * c + i));
    const auto attrs = encodeTransferAttributes(layout, values, 1, 1);
    ASSERT_EQ(attrs.size(), 9u);
    EXPECT_EQ(attrs[0].name, "_PRT_0");
    EXPECT_EQ(attrs[8].name, "_PRT_8");
    EXPECT_EQ(attrs[0].values[0], (std::array<float, 4>{100, 101, 102, 103}));
    EXPECT_EQ(attrs[2].values[0], (std::array<float, 4>{108, 0, 0, 0}));
    EXPECT_EQ(attrs[3].values[0], (std::array<float, 4>{110, 111, 112, 113}));
    EXPECT_EQ(attrs[8].values[0], (std::array<float, 4>{128, 0, 0, 0}));

    const auto all = encodeTransferAttributes(layout, values, 0, 2);
    std::vector<float> decoded(values.size(), -1.0f);
    for (int a = 0; a < layout.attributeCount(); ++a)
        for (std::size_t v = 0; v < 2; ++v) decodeTransferAttribute(layout, a, v, all[a].values[v].data(), decoded);
    EXPECT_EQ(decoded, values);
}

TEST(TransferFormat, MetadataStatesTheConventionsAndIsFoundAgain) {
    const json j = transferFormatMetadata({4, 1});
    EXPECT_EQ(j["schema"], kTransferSchema);
    EXPECT_EQ(j["coefficients"], 25);
    EXPECT_EQ(j["includesOneOverPi"], true);
    EXPECT_EQ(j["includesAlbedo"], false);
    EXPECT_EQ(j["channels"], json{"mono"});
    EXPECT_EQ(j["attributes"].size(), 7u);
    const json extras = {{kTransferExtrasKey, j}};
    EXPECT_EQ(findTransferConventions(extras), &extras[kTransferExtrasKey]);
    EXPECT_EQ(findTransferConventions(j), &j);  // the conventions themselves
    EXPECT_EQ(findTransferConventions(json{{"schema", "other/1"}}), nullptr);
    EXPECT_EQ(findTransferConventions(json::array()), nullptr);
    const TransferLayout back = transferLayoutOf(j, 7, "f.glb", "meshes[0].primitives[0]");
    EXPECT_EQ(back.lmax, 4);
    EXPECT_EQ(back.channels, 1);
}

// The reader refuses what it cannot read, naming the file and the primitive.
TEST(TransferFormat, LayoutCheckRefusesNewerSchemasUnknownEncodingsAndWrongCounts) {
    auto message = [](const json& conventions, int attributes) -> std::string {
        try {
            transferLayoutOf(conventions, attributes, "f.glb", "meshes[0].primitives[0]");
        } catch (const Error& e) {
            return e.what();
        }
        return "";
    };
    json j = transferFormatMetadata({2, 3});
    EXPECT_EQ(message(j, 9), "");
    EXPECT_EQ(message(j, 8), "f.glb: meshes[0].primitives[0] has 8 _PRT_ attributes; lmax 2 with 3 channel(s) needs 9");
    json newer = j;
    newer["schema"] = "shbake-prt/2";
    EXPECT_NE(message(newer, 9).find("schema shbake-prt/2; this shbake reads up to shbake-prt/1"), std::string::npos);
    json encoded = j;
    encoded["encoding"] = "clustered-pca";
    EXPECT_NE(message(encoded, 9).find("encoding \"clustered-pca\" is not one this shbake reads"), std::string::npos);
    json noLmax = j;
    noLmax.erase("lmax");
    EXPECT_EQ(message(noLmax, 9), "f.glb: meshes[0].primitives[0]: the transfer conventions have no valid lmax");
    json twoChannels = j;
    twoChannels["channels"] = 2;
    EXPECT_EQ(message(twoChannels, 9), "f.glb: meshes[0].primitives[0]: the transfer conventions name 1 or 3 channels");
}

}  // namespace
}  // namespace shbake

namespace shbake {
namespace {

// Quantization (prt --quantize): every coefficient comes back within half a
// step of its attribute component's range, scale / 32767 (SHORT) or / 127
// (BYTE) per unit of n, and the extremes exactly (to float rounding); the
// metadata member is what the reader needs.
TEST(TransferFormat, QuantizedAttributesComeBackWithinHalfAStep) {
    const TransferLayout layout{2, 3};
    std::vector<float> values;
    for (int s = 0; s < 50; ++s)
        for (int c = 0; c < 3; ++c)
            for (int i = 0; i < 9; ++i) values.push_back(float(0.3 * std::sin(0.7 * s + 1.3 * i + c) + 0.01 * i));
    for (const int type : {5122, 5120}) {
        std::vector<AddedAttribute> attrs = encodeTransferAttributes(layout, values, 0, 50);
        const json member = quantizeTransferAttributes(attrs, type);
        const json conventions = {{"quantization", member}};
        const TransferQuantization q = transferQuantizationOf(conventions, layout.attributeCount(), "f.glb", "p");
        ASSERT_EQ(q.componentType, type);
        const double steps = type == 5122 ? 32767.0 : 127.0;
        std::vector<float> decoded(values.size(), -1.0f);
        for (int a = 0; a < layout.attributeCount(); ++a) {
            EXPECT_EQ(attrs[a].componentType, type);
            const TransferElementReader reader = transferElementReader(q, a, type, true, "f.glb", "p");
            for (std::size_t v = 0; v < 50; ++v) {
                unsigned char element[8];
                for (int e = 0; e < 4; ++e) {
                    const float stored = attrs[a].values[v][e];
                    ASSERT_EQ(stored, std::round(stored));
                    ASSERT_LE(std::abs(stored), steps);
                    if (type == 5122) {
                        const std::int16_t i16 = std::int16_t(stored);
                        std::memcpy(element + 2 * e, &i16, 2);
                    } else {
                        element[e] = static_cast<unsigned char>(std::int8_t(stored));
                    }
                }
                float f[4];
                reader.read(element, f);
                decodeTransferAttribute(layout, a, v, f, decoded);
            }
        }
        double worst = 0;  // in units of the half step of each component
        for (std::size_t k = 0; k < values.size(); ++k) {
            const std::size_t c = k / 9 % 3, i = k % 9;
            const std::size_t a = c * 3 + i / 4, e = i % 4;
            const double halfStep = q.scale[a][e] / steps / 2;
            // 1e-6 relative: the float rounding of the decoded value.
            worst = std::max(worst, std::abs(double(decoded[k]) - values[k]) / (halfStep + 1e-6 * std::abs(values[k])));
        }
        std::printf("%s: worst error %.3f half steps\n", type == 5122 ? "SHORT" : "BYTE", worst);
        EXPECT_LE(worst, 1.0) << type;
    }
}

// The reader refuses what quantization cannot be: FLOAT marked normalized,
// a non-normalized integer, and an attribute whose type is not the one the
// metadata's scale and offset were made for (an optimiser re-encoded it).
TEST(TransferFormat, QuantizedReaderRefusesChangedAttributes) {
    std::vector<AddedAttribute> attrs(1);
    attrs[0].name = "_PRT_0";
    attrs[0].values = {{0.1f, 0.2f, 0.3f, 0.4f}, {0.5f, 0.6f, 0.7f, 0.8f}};
    const json conventions = {{"quantization", quantizeTransferAttributes(attrs, 5122)}};
    const TransferQuantization q = transferQuantizationOf(conventions, 1, "f.glb", "p");
    auto message = [&](const TransferQuantization& qq, int type, bool normalized) -> std::string {
        try {
            transferElementReader(qq, 0, type, normalized, "f.glb", "p._PRT_0");
        } catch (const Error& e) {
            return e.what();
        }
        return "";
    };
    EXPECT_EQ(message(q, 5122, true), "");
    EXPECT_NE(message(q, 5126, false).find("was changed after the bake"), std::string::npos) << message(q, 5126, false);
    EXPECT_NE(message(q, 5120, true).find("was changed after the bake"), std::string::npos);
    EXPECT_NE(message(TransferQuantization{}, 5126, true).find("must be VEC4 FLOAT or"), std::string::npos);
    EXPECT_NE(message(TransferQuantization{}, 5122, false).find("must be VEC4 FLOAT or"), std::string::npos);
    EXPECT_EQ(message(TransferQuantization{}, 5123, true), "");  // glTF-Transform's normalized types read as n
    EXPECT_THROW(transferQuantizationOf(conventions, 2, "f.glb", "p"), Error);  // one scale per attribute
    EXPECT_THROW(transferQuantizationOf(json{{"quantization", {{"componentType", 5126}}}}, 1, "f.glb", "p"), Error);
}

}  // namespace
}  // namespace shbake
