// libFuzzer harness for the SH coefficient reader (coefficients.h): JSON
// text through parseCoefficientsJson, then what `matrix` and `irradiance`
// do with an accepted file (rotation, the minimum irradiance search, every
// output format). Every failure must be a shbake::Error.
#include <string>

#include "shbake/lighting/coefficients.h"
#include "shbake/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        shbake::SHCoefficients sh = shbake::parseCoefficientsJson(text, "fuzz.json");
        shbake::rotateCoefficients(sh, sh.rotation);
        (void)shbake::irradianceAt(sh, 0, 1, 0);
        const shbake::MinIrradiance minE = shbake::minIrradiance(sh, 64);
        (void)shbake::toJson(sh, minE);
        (void)shbake::toC(sh);
        (void)shbake::toGlsl(sh);
        (void)shbake::toText(sh, minE);
    } catch (const shbake::Error&) {
    }
    return 0;
}
