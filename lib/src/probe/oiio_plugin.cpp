// libshbake-oiio.so: OpenImageIO behind the plugin interface (oiio_plugin.h).
#include "probe/oiio_plugin.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "shbake/core/error.h"

namespace shbake::detail {

namespace {

// OpenImageIO's messages can span lines; keep the first, which says what failed.
std::string firstLine(std::string s) {
    if (auto nl = s.find('\n'); nl != std::string::npos) s.resize(nl);
    return s.empty() ? "unreadable image" : s;
}

bool isFloating(OIIO::TypeDesc t) { return t.basetype == OIIO::TypeDesc::HALF || t.basetype == OIIO::TypeDesc::FLOAT || t.basetype == OIIO::TypeDesc::DOUBLE; }

class OiioSource final : public ImageSource {
public:
    OiioSource(const std::string& path, const unsigned char* data, std::size_t size) : path_(path) {
        OIIO::ImageSpec config;
        config.attribute("oiio:UnassociatedAlpha", 1);  // alpha is ignored: never premultiply colour by it
        if (data) {
            memory_ = std::make_unique<OIIO::Filesystem::IOMemReader>(const_cast<unsigned char*>(data), size);
            // With a config, OpenImageIO 2.4 finds the proxy only in it.
            void* proxy = memory_.get();
            config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
            in_ = OIIO::ImageInput::open(path, &config, memory_.get());
        } else {
            in_ = OIIO::ImageInput::open(path, &config);
        }
        if (!in_) throw Error(path, firstLine(OIIO::geterror()));
        spec_ = in_->spec();
        ImageInfo& i = info_;
        i.format = in_->format_name();
        i.width = spec_.width, i.height = spec_.height, i.channels = spec_.nchannels;
        i.channelNames = spec_.channelnames;
        OIIO::TypeDesc widest = spec_.format;
        for (const OIIO::TypeDesc& t : spec_.channelformats)
            if (t.size() > widest.size()) widest = t;
        i.pixelType = widest.c_str();
        i.floating = isFloating(widest);
        i.compression = spec_.get_string_attribute("compression");
        i.colourSpace = spec_.get_string_attribute("oiio:ColorSpace");
        i.orientation = spec_.get_int_attribute("Orientation", 1);
        i.rowsPerBlock = spec_.tile_width > 0 ? std::max(1, spec_.tile_height) : 16;
        i.deep = spec_.deep;
        i.volume = spec_.depth > 1;
    }

    void readRows(int y0, int y1, std::vector<float>& raw) override {
        const std::size_t rowValues = std::size_t(spec_.width) * spec_.nchannels;
        bool ok;
        if (spec_.tile_width > 0) {
            // Tiles are read whole: read the tile rows covering [y0, y1).
            const int th = spec_.tile_height;
            const int t0 = y0 / th * th, t1 = std::min(spec_.height, (y1 + th - 1) / th * th);
            std::vector<float> tiles(rowValues * (t1 - t0));
            ok = in_->read_tiles(0, 0, spec_.x, spec_.x + spec_.width, spec_.y + t0, spec_.y + t1, spec_.z, spec_.z + 1,
                                 0, spec_.nchannels, OIIO::TypeFloat, tiles.data());
            raw.assign(tiles.begin() + std::ptrdiff_t(rowValues) * (y0 - t0),
                       tiles.begin() + std::ptrdiff_t(rowValues) * (y1 - t0));
        } else if (spec_.channelformats.empty()) {
            // In the file's type (TypeUnknown: even asked for its own type,
            // OpenImageIO 2.4 goes through a 64 MB buffer per call), then
            // converted as it would.
            const std::size_t rows = std::size_t(y1 - y0), rowBytes = spec_.scanline_bytes(true);
            native_.resize(rowBytes * rows);
            raw.resize(rowValues * rows);
            ok = in_->read_scanlines(0, 0, spec_.y + y0, spec_.y + y1, spec_.z, 0, spec_.nchannels, OIIO::TypeUnknown,
                                     native_.data());
            for (std::size_t r = 0; ok && r < rows; ++r)
                ok = OIIO::convert_pixel_values(spec_.format, native_.data() + r * rowBytes, OIIO::TypeFloat,
                                                raw.data() + r * rowValues, int(rowValues));
        } else {  // channels of several types
            raw.resize(rowValues * (y1 - y0));
            ok = in_->read_scanlines(0, 0, spec_.y + y0, spec_.y + y1, spec_.z, 0, spec_.nchannels, OIIO::TypeFloat,
                                     raw.data());
        }
        if (!ok) {
            std::string msg = in_->geterror();
            if (msg.empty()) msg = OIIO::geterror();
            throw Error(path_, "rows " + std::to_string(y0) + "-" + std::to_string(y1 - 1) + ": " + firstLine(msg));
        }
    }

private:
    std::string path_;
    std::unique_ptr<OIIO::Filesystem::IOMemReader> memory_;
    std::unique_ptr<OIIO::ImageInput> in_;
    OIIO::ImageSpec spec_;
    std::vector<unsigned char> native_;  // a block of rows in the file's type
};

std::unique_ptr<ImageSource> open(const std::string& path, const unsigned char* data, std::size_t size) {
    return std::make_unique<OiioSource>(path, data, size);
}

void write(const std::string& path, const std::string& tempPath, int w, int h, int channels, const float* pixels,
           const ImageMetadata& metadata) {
    auto writer = OIIO::ImageOutput::create(path);  // the format from the real name
    if (!writer) throw Error(path, firstLine(OIIO::geterror()));
    OIIO::ImageSpec spec(w, h, channels, OIIO::TypeUInt8);
    if (channels == 4) spec.alpha_channel = 3;
    for (const auto& [key, value] : metadata) spec.attribute(key, value);
    if (!writer->open(tempPath, spec) || !writer->write_image(OIIO::TypeFloat, pixels) || !writer->close())
        throw Error(path, "cannot write: " + firstLine(writer->geterror()));
}

}  // namespace

}  // namespace shbake::detail

extern "C" const shbake::detail::OiioPlugin* shbake_oiio_plugin() {
    static const shbake::detail::OiioPlugin plugin{&shbake::detail::open, &shbake::detail::write};
    return &plugin;
}
