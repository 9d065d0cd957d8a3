// Private to the library: the interface of libshbake-oiio.so (plugin.h),
// OpenImageIO for the image formats that have no reader or writer in
// libshbake itself (image_source.h): JPEG, TIFF and the rest.
#pragma once
#include <cstddef>
#include <memory>
#include <string>

#include "probe/image_source.h"

namespace shbake::detail {

struct OiioPlugin {
    // Opens `path`, or with `data` non-null the `size` bytes there (`path`
    // then names them). Throws Error(path, OpenImageIO's first line).
    std::unique_ptr<ImageSource> (*open)(const std::string& path, const unsigned char* data, std::size_t size);
    // Writes an image in the format of `path`'s extension (JPEG, ...) to
    // `tempPath`: `pixels` are display values in [0, 1], written as 8-bit.
    void (*write)(const std::string& path, const std::string& tempPath, int width, int height, int channels,
                  const float* pixels, const ImageMetadata& metadata);
};

// The plugin, loaded on first use.
const OiioPlugin& oiioPlugin();

}  // namespace shbake::detail

// The plugin's entry point.
extern "C" const shbake::detail::OiioPlugin* shbake_oiio_plugin();
