#include "shbake/probe/depfile.h"

#include <algorithm>
#include <functional>

#include <OpenColorIO/OpenColorIO.h>

#include "shbake/probe/colour.h"
#include "shbake/core/error.h"

namespace OCIO = OCIO_NAMESPACE;

namespace shbake {

std::vector<std::string> ocioConfigFiles() {
    const std::string path = ocioConfigPath();
    std::vector<std::string> out{path};
    OCIO::ConstConfigRcPtr config;
    try {
        config = OCIO::Config::CreateFromFile(path.c_str());
    } catch (const OCIO::Exception& e) {
        throw Error(path, std::string("cannot load OpenColorIO config: ") + e.what());
    }
    const OCIO::ConstContextRcPtr context = config->getCurrentContext();
    std::function<void(const OCIO::ConstTransformRcPtr&)> walk = [&](const OCIO::ConstTransformRcPtr& t) {
        if (!t) return;
        if (auto group = OCIO::DynamicPtrCast<const OCIO::GroupTransform>(t)) {
            for (int i = 0; i < group->getNumTransforms(); ++i) walk(group->getTransform(i));
        } else if (auto file = OCIO::DynamicPtrCast<const OCIO::FileTransform>(t)) {
            try {
                out.push_back(context->resolveFileLocation(file->getSrc()));
            } catch (const OCIO::Exception&) {
                // A LUT that does not resolve is the conversion's error, not a dependency.
            }
        }
    };
    for (int i = 0; i < config->getNumColorSpaces(OCIO::SEARCH_REFERENCE_SPACE_ALL, OCIO::COLORSPACE_ALL); ++i) {
        const OCIO::ConstColorSpaceRcPtr cs =
            config->getColorSpace(config->getColorSpaceNameByIndex(OCIO::SEARCH_REFERENCE_SPACE_ALL, OCIO::COLORSPACE_ALL, i));
        walk(cs->getTransform(OCIO::COLORSPACE_DIR_TO_REFERENCE));
        walk(cs->getTransform(OCIO::COLORSPACE_DIR_FROM_REFERENCE));
    }
    for (int i = 0; i < config->getNumLooks(); ++i) {
        const OCIO::ConstLookRcPtr look = config->getLook(config->getLookNameByIndex(i));
        walk(look->getTransform());
        walk(look->getInverseTransform());
    }
    for (int i = 0; i < config->getNumViewTransforms(); ++i) {
        const OCIO::ConstViewTransformRcPtr v = config->getViewTransform(config->getViewTransformNameByIndex(i));
        walk(v->getTransform(OCIO::VIEWTRANSFORM_DIR_TO_REFERENCE));
        walk(v->getTransform(OCIO::VIEWTRANSFORM_DIR_FROM_REFERENCE));
    }
    return out;
}

std::string depfileText(const std::string& target, const std::vector<std::string>& inputs) {
    auto escape = [&](const std::string& p) {
        if (p.find('\n') != std::string::npos) throw Error(target, "a path with a newline cannot be written to a depfile: " + p);
        std::string e;
        for (std::size_t i = 0; i < p.size(); ++i) {
            const char c = p[i];
            if (c == ' ' || c == '#') {
                // Backslashes before a space are doubled (GNU make, Ninja).
                for (std::size_t k = i; k > 0 && p[k - 1] == '\\'; --k) e += '\\';
                e += '\\';
            }
            if (c == '$') e += '$';
            e += c;
        }
        return e;
    };
    std::string s = escape(target) + ":";
    std::vector<std::string> seen;
    for (const std::string& in : inputs) {
        if (std::find(seen.begin(), seen.end(), in) != seen.end()) continue;
        seen.push_back(in);
        s += " \\\n  " + escape(in);
    }
    return s + "\n";
}

}  // namespace shbake
