// OpenEXR files through OpenEXR itself (image_source.h): the first part's
// data window, every channel as float, a block of scanlines or tile rows at
// a time. The header walk of exr_check.h runs first.
#include <algorithm>
#include <cstdio>
#include <memory>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfPartType.h>
#include <ImfStandardAttributes.h>
#include <ImfStringAttribute.h>
#include <Iex.h>

#include "probe/exr_check.h"
#include "probe/image_source.h"
#include "shbake/core/error.h"

namespace shbake::detail {

namespace {

// OpenEXR's message without the path, which Error puts first already:
// "Cannot read image file "P". Why" and "Error reading pixel data from
// image file "P". Why" become "Why". Messages can span lines; the first
// says what failed.
std::string cause(std::string s, const std::string& path) {
    if (auto nl = s.find('\n'); nl != std::string::npos) s.resize(nl);
    for (const char* lead : {"Cannot read image file \"", "Error reading pixel data from image file \""})
        if (const std::string prefix = lead + path + "\". "; s.starts_with(prefix)) s.erase(0, prefix.size());
    for (std::size_t at; (at = s.find('"' + path + '"')) != std::string::npos;) s.replace(at, path.size() + 2, "the file");
    return s.empty() ? "unreadable OpenEXR file" : s;
}

const char* compressionName(Imf::Compression c) {
    switch (c) {
        case Imf::NO_COMPRESSION: return "none";
        case Imf::RLE_COMPRESSION: return "rle";
        case Imf::ZIPS_COMPRESSION: return "zips";
        case Imf::ZIP_COMPRESSION: return "zip";
        case Imf::PIZ_COMPRESSION: return "piz";
        case Imf::PXR24_COMPRESSION: return "pxr24";
        case Imf::B44_COMPRESSION: return "b44";
        case Imf::B44A_COMPRESSION: return "b44a";
        case Imf::DWAA_COMPRESSION: return "dwaa";
        case Imf::DWAB_COMPRESSION: return "dwab";
        default: return "unknown";
    }
}

// Scanlines per compressed chunk of an OpenEXR file (the decoder's unit).
int linesPerChunk(Imf::Compression c) {
    switch (c) {
        case Imf::ZIP_COMPRESSION: case Imf::PXR24_COMPRESSION: return 16;
        case Imf::PIZ_COMPRESSION: case Imf::B44_COMPRESSION: case Imf::B44A_COMPRESSION: case Imf::DWAA_COMPRESSION: return 32;
        case Imf::DWAB_COMPRESSION: return 256;
        default: return 1;
    }
}

// Where a channel goes in the order shbake reports: colour and alpha first
// within each layer (R, G, B, A), then the others by name, as OpenImageIO
// orders them (OpenEXR stores channels sorted by name: B, G, R).
int channelRank(const std::string& name) {
    std::string base = name.substr(name.rfind('.') + 1);
    std::transform(base.begin(), base.end(), base.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    for (int i = 0; const char* n : {"r", "red", "g", "green", "b", "blue", "a", "alpha"}) {
        if (base == n) return i / 2;
        ++i;
    }
    return 4;
}

// The file as OpenEXR reads it: a read past its end says so in these words
// (OpenEXR's own stream says "Early end of file: read 0 out of 1 requested
// bytes"), and the path is not repeated inside the message.
class FileStream final : public Imf::IStream {
public:
    FileStream(const std::string& path, std::FILE* f) : Imf::IStream(path.c_str()), f_(f) {}
    bool read(char c[], int n) override {
        if (std::fread(c, 1, std::size_t(n), f_) != std::size_t(n))
            throw Iex::InputExc("Unexpected end of file (the file is shorter than its header and offsets say)");
        return true;
    }
    std::uint64_t tellg() override { return std::uint64_t(ftello(f_)); }
    void seekg(std::uint64_t pos) override { fseeko(f_, off_t(pos), SEEK_SET); }
    void clear() override { std::clearerr(f_); }

private:
    std::FILE* f_;
};

class ExrSource final : public ImageSource {
public:
    ExrSource(const std::string& path, std::int64_t maxPixels) : path_(path) {
        file_.reset(std::fopen(path.c_str(), "rb"));
        if (!file_) throw Error(path, "cannot open the file");
        const ExrCheck check = checkExrHeader(file_.get(), maxPixels);
        if (check.tooLarge) tooManyPixels(path, check.width, check.height, maxPixels, check.tile ? "a tile size of " : "");
        if (!check.ok()) throw Error(path, check.error);
        std::fseek(file_.get(), 0, SEEK_SET);
        stream_ = std::make_unique<FileStream>(path, file_.get());
        try {
            exr_ = std::make_unique<Imf::InputFile>(*stream_);
        } catch (const std::exception& e) {
            throw Error(path, cause(e.what(), path));
        }
        const Imf::Header& h = exr_->header();
        const Imath::Box2i dw = h.dataWindow();
        x0_ = dw.min.x, y0_ = dw.min.y;
        ImageInfo& i = info_;
        i.format = "openexr";
        i.width = dw.max.x - dw.min.x + 1;
        i.height = dw.max.y - dw.min.y + 1;
        i.deep = h.hasType() && Imf::isDeepData(h.type());
        std::vector<std::pair<std::string, Imf::PixelType>> channels;
        for (auto c = h.channels().begin(); c != h.channels().end(); ++c) channels.emplace_back(c.name(), c.channel().type);
        std::stable_sort(channels.begin(), channels.end(), [](const auto& a, const auto& b) {
            const std::string la = a.first.substr(0, a.first.rfind('.') + 1), lb = b.first.substr(0, b.first.rfind('.') + 1);
            return la != lb ? la < lb : channelRank(a.first) < channelRank(b.first);
        });
        Imf::PixelType widest = Imf::HALF;
        for (const auto& [name, type] : channels) {
            i.channelNames.push_back(name);
            if (type != Imf::HALF) widest = type;  // float and uint both take 4 bytes; float wins a tie
        }
        for (const auto& [name, type] : channels)
            if (type == Imf::FLOAT) widest = Imf::FLOAT;
        i.channels = int(channels.size());
        i.pixelType = widest == Imf::HALF ? "half" : widest == Imf::FLOAT ? "float" : "uint";
        i.floating = widest != Imf::UINT;
        i.compression = compressionName(h.compression());
        i.rowsPerBlock = h.hasTileDescription() ? std::max(1, int(h.tileDescription().ySize))
                                                : std::max(16, linesPerChunk(h.compression()));
    }

    void readRows(int y0, int y1, std::vector<float>& out) override {
        const int nch = info_.channels;
        const std::size_t xStride = sizeof(float) * nch, yStride = xStride * info_.width;
        out.resize(std::size_t(info_.width) * nch * (y1 - y0));
        // OpenEXR addresses pixel (x, y) of the data window at base + x·xStride
        // + y·yStride; `base` is placed so that row y0 lands at out[0].
        char* base = reinterpret_cast<char*>(out.data()) - std::ptrdiff_t(x0_) * std::ptrdiff_t(xStride) -
                     std::ptrdiff_t(y0_ + y0) * std::ptrdiff_t(yStride);
        Imf::FrameBuffer frame;
        for (int c = 0; c < nch; ++c)
            frame.insert(info_.channelNames[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xStride, yStride));
        try {
            exr_->setFrameBuffer(frame);
            exr_->readPixels(y0_ + y0, y0_ + y1 - 1);
        } catch (const std::exception& e) {
            throw Error(path_, "rows " + std::to_string(y0) + "-" + std::to_string(y1 - 1) + ": " + cause(e.what(), path_));
        }
    }

private:
    std::string path_;
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> file_{nullptr, &std::fclose};
    std::unique_ptr<FileStream> stream_;
    std::unique_ptr<Imf::InputFile> exr_;  // destroyed first: it reads through stream_
    int x0_ = 0, y0_ = 0;
};

}  // namespace

std::unique_ptr<ImageSource> openExr(const std::string& path, std::int64_t maxPixels) {
    return std::make_unique<ExrSource>(path, maxPixels);
}

void writeExr(const std::string& path, const std::string& tempPath, int w, int h, int channels, const float* pixels,
              const ImageMetadata& metadata) {
    try {
        Imf::Header header(w, h);
        header.compression() = Imf::ZIP_COMPRESSION;
        static const char* names[4] = {"R", "G", "B", "A"};
        for (int c = 0; c < channels; ++c) header.channels().insert(names[c], Imf::Channel(Imf::FLOAT));
        for (const auto& [key, value] : metadata) {
            // "DateTime" (TIFF's name, image.cpp) is OpenEXR's standard
            // capDate, written empty when there is no time (as OpenImageIO
            // wrote it: the same bytes as before).
            if (key == "DateTime") {
                Imf::addCapDate(header, value);
            } else {
                header.insert(key, Imf::StringAttribute(value));
            }
        }
        Imf::OutputFile file(tempPath.c_str(), header);
        const std::size_t xStride = sizeof(float) * channels, yStride = xStride * w;
        Imf::FrameBuffer frame;
        char* base = reinterpret_cast<char*>(const_cast<float*>(pixels));
        for (int c = 0; c < channels; ++c)
            frame.insert(names[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xStride, yStride));
        file.setFrameBuffer(frame);
        file.writePixels(h);
    } catch (const std::exception& e) {
        throw Error(path, "cannot write: " + cause(e.what(), tempPath));
    }
}

}  // namespace shbake::detail
