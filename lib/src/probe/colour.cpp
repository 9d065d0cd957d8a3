#include "shbake/probe/colour.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include <OpenColorIO/OpenColorIO.h>

#include "shbake/core/error.h"

namespace OCIO = OCIO_NAMESPACE;

namespace shbake {

std::string ocioConfigPath() {
    if (const char* env = std::getenv("OCIO"); env && *env) return env;
    // Installed tree first, then the source tree (running from a build folder).
    for (const char* p : {SHBAKE_OCIO_INSTALL_CONFIG, SHBAKE_OCIO_BUILD_CONFIG})
        if (std::filesystem::exists(p)) return p;
    return SHBAKE_OCIO_INSTALL_CONFIG;
}

namespace {
OCIO::ConstConfigRcPtr loadConfig() {
    static const OCIO::ConstConfigRcPtr config = [] {
        const std::string path = ocioConfigPath();
        try {
            return OCIO::Config::CreateFromFile(path.c_str());
        } catch (const OCIO::Exception& e) {
            throw Error(path, std::string("cannot load OpenColorIO config: ") + e.what());
        }
    }();
    return config;
}
}  // namespace

struct ColourConverter::Impl {
    OCIO::ConstCPUProcessorRcPtr cpu;
    bool noOp = true;
};

ColourConverter::ColourConverter(const std::string& from, const std::string& to) : impl_(std::make_unique<Impl>()) {
    const auto config = loadConfig();
    for (const std::string& name : {from, to})
        if (!config->getColorSpace(name.c_str()))
            throw Error(ocioConfigPath(), "unknown colour space '" + name + "'");
    try {
        const auto processor = config->getProcessor(from.c_str(), to.c_str());
        impl_->noOp = processor->isNoOp();
        impl_->cpu = processor->getOptimizedCPUProcessor(OCIO::BIT_DEPTH_F32, OCIO::BIT_DEPTH_F32,
                                                         OCIO::OPTIMIZATION_DEFAULT);
    } catch (const OCIO::Exception& e) {
        throw Error(ocioConfigPath(), std::string("cannot convert '") + from + "' to '" + to + "': " + e.what());
    }
}

ColourConverter::ColourConverter() : impl_(std::make_unique<Impl>()) {}

ColourConverter ColourConverter::toDisplay(const std::string& display, const std::string& view) {
    const auto config = loadConfig();
    ColourConverter c;
    try {
        auto t = OCIO::DisplayViewTransform::Create();
        t->setSrc(kWorkingSpace);
        t->setDisplay(display.c_str());
        t->setView(view.c_str());
        const auto processor = config->getProcessor(t);
        c.impl_->noOp = processor->isNoOp();
        c.impl_->cpu = processor->getOptimizedCPUProcessor(OCIO::BIT_DEPTH_F32, OCIO::BIT_DEPTH_F32, OCIO::OPTIMIZATION_DEFAULT);
    } catch (const OCIO::Exception& e) {
        throw Error(ocioConfigPath(), "no display '" + display + "' view '" + view + "': " + e.what());
    }
    return c;
}

ColourConverter::~ColourConverter() = default;
ColourConverter::ColourConverter(ColourConverter&&) noexcept = default;
ColourConverter& ColourConverter::operator=(ColourConverter&&) noexcept = default;

bool ColourConverter::isNoOp() const { return impl_->noOp; }

void ColourConverter::apply(float* rgb, long long count) const {
    if (impl_->noOp || count == 0) return;
    OCIO::PackedImageDesc desc(rgb, long(count), 1, 3);
    impl_->cpu->apply(desc);
}

std::string defaultColourSpace(bool floatingPoint, const std::string& declared) {
    std::string name = declared;
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (name == "srgb" || name == "srgb_texture") return "srgb_texture";
    if (name == "linear" || name == "scene_linear" || name == "lin_srgb" || name == kWorkingSpace) return kWorkingSpace;
    return floatingPoint ? kWorkingSpace : "srgb_texture";
}

}  // namespace shbake
