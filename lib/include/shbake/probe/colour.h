// Colour conversion through OpenColorIO. shbake works in scene-linear
// Rec.709 ("lin_rec709" in the bundled config). The config is $OCIO when set,
// else the one shbake installs (share/shbake/ocio/config.ocio), since Debian's
// OCIO 2.1 has no built-in configs.
#pragma once
#include <memory>
#include <string>

namespace shbake {

constexpr const char* kWorkingSpace = "lin_rec709";

// Path of the OCIO config in use ($OCIO, else the bundled one).
std::string ocioConfigPath();

// Converts RGB float pixels from `from` to `to` (colour space names of the
// config, or their aliases). An unknown name throws Error naming the config.
class ColourConverter {
public:
    ColourConverter(const std::string& from, const std::string& to);
    // From the working space to a display through one of the config's views
    // (the bundled config: display "sRGB", view "Standard").
    static ColourConverter toDisplay(const std::string& display = "sRGB", const std::string& view = "Standard");
    ~ColourConverter();
    ColourConverter(ColourConverter&&) noexcept;
    ColourConverter& operator=(ColourConverter&&) noexcept;
    bool isNoOp() const;
    // In place, `count` interleaved RGB triples.
    void apply(float* rgb, long long count) const;

private:
    ColourConverter();
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// The colour space a file's pixels are in when the user does not say: the
// one the file declares when it is sRGB ("sRGB": a PNG's sRGB chunk, what
// OpenImageIO reports for a JPEG) or linear ("Linear", "scene_linear",
// "lin_srgb", "lin_rec709"); else linear Rec.709 for floating-point pixels
// (OpenEXR, Radiance, float or half TIFF) and sRGB for 8- and 16-bit codes.
std::string defaultColourSpace(bool floatingPoint, const std::string& declared = "");

}  // namespace shbake
