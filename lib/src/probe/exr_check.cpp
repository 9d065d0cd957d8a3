#include "probe/exr_check.h"

#include <map>

namespace shbake {

namespace {

// Bytes OpenEXR 3.1 reads for each attribute type of a fixed size, whatever
// size the file states (TypedAttribute<T>::readValueFrom).
int fixedSize(const std::string& type) {
    static const std::map<std::string, int> kSizes = {
        {"box2i", 16},       {"box2f", 16},    {"chromaticities", 32}, {"compression", 1}, {"deepImageState", 1},
        {"double", 8},       {"envmap", 1},    {"float", 4},           {"int", 4},         {"keycode", 28},
        {"lineOrder", 1},    {"m33d", 72},     {"m33f", 36},           {"m44d", 128},      {"m44f", 64},
        {"rational", 8},     {"tiledesc", 9},  {"timecode", 8},        {"v2d", 16},        {"v2f", 8},
        {"v2i", 8},          {"v3d", 24},      {"v3f", 12},            {"v3i", 12},
    };
    const auto it = kSizes.find(type);
    return it == kSizes.end() ? -1 : it->second;
}

std::int64_t i32(const unsigned char* p) {  // little-endian, as EXR stores it
    return std::int32_t(p[0] | p[1] << 8 | p[2] << 16 | std::uint32_t(p[3]) << 24);
}
std::int64_t u32(const unsigned char* p) { return std::uint32_t(i32(p)); }

class HeaderReader {
public:
    explicit HeaderReader(std::FILE* f) : f_(f) {
        std::fseek(f_, 0, SEEK_END);
        size_ = std::ftell(f_);
        std::fseek(f_, 0, SEEK_SET);
    }
    std::int64_t left() const { return size_ - std::ftell(f_); }
    bool read(unsigned char* p, std::size_t n) { return std::fread(p, 1, n, f_) == n; }
    void skip(std::int64_t n) { std::fseek(f_, long(n), SEEK_CUR); }
    // As OpenEXR's Xdr::read of a Name: up to 255 bytes of anything but NUL,
    // then NUL.
    bool name(std::string& s) {
        s.clear();
        for (int c; (c = std::fgetc(f_)) != EOF;) {
            if (c == 0) return true;
            if (s.size() == 255) return false;
            s.push_back(char(c));
        }
        return false;
    }

private:
    std::FILE* f_;
    std::int64_t size_ = 0;
};

// The bytes a channel list reads: entries of a name and 16 bytes (type,
// linearity, reserved, x and y sampling) up to an empty name. -1 if it runs
// past `limit` bytes or the end of the file.
std::int64_t channelListBytes(HeaderReader& in, std::int64_t limit) {
    std::string channel;
    std::int64_t used = 0;
    unsigned char fields[16];
    while (used < limit && in.name(channel)) {
        used += std::int64_t(channel.size()) + 1;
        if (channel.empty()) return used;
        if (!in.read(fields, 16)) return -1;
        used += 16;
    }
    return -1;
}

// The bytes a string vector reads: int length + bytes, until `limit`. -1 if
// a length is negative or runs past `limit` (OpenEXR allocates by it).
std::int64_t stringVectorBytes(HeaderReader& in, std::int64_t limit) {
    std::int64_t used = 0;
    unsigned char length[4];
    while (used < limit) {
        if (limit - used < 4 || !in.read(length, 4)) return -1;
        const std::int64_t n = i32(length);
        used += 4;
        if (n < 0 || n > limit - used) return -1;
        in.skip(n);
        used += n;
    }
    return used;
}

}  // namespace

ExrCheck checkExrHeader(std::FILE* file, std::int64_t maxPixels) {
    ExrCheck check;
    HeaderReader in(file);
    unsigned char version[8];
    if (!in.read(version, 8)) return check;
    // Version 2 with only the flags OpenEXR knows (tiled, long names, deep,
    // multi-part); other files are OpenEXR's to refuse.
    if (version[4] != 2 || (version[5] & ~0x1e) || version[6] || version[7]) return check;
    const bool multiPart = version[5] & 0x10;  // bit 12 of the version field
    auto damaged = [&](const std::string& why) {
        check.error = "OpenEXR header damaged: " + why;
        return check;
    };

    // Attributes up to an empty name; a multi-part file has one such header
    // per part and an empty one after the last.
    std::string name, type;
    bool headerEmpty = true;
    while (in.name(name)) {
        if (name.empty()) {
            if (!multiPart || headerEmpty) return check;
            headerEmpty = true;
            continue;
        }
        headerEmpty = false;
        unsigned char sizeField[4];
        if (!in.name(type) || !in.read(sizeField, 4)) return check;
        const std::int64_t claimed = i32(sizeField);
        const std::int64_t left = in.left();
        const std::string attribute = "attribute '" + name + "' (" + type + ")";
        if (claimed < 0 || claimed > left) {
            check.error = "OpenEXR header cut short: " + attribute + " claims " + std::to_string(claimed) +
                          " bytes, the file has " + std::to_string(left) + " after it";
            return check;
        }
        // OpenEXR would read the rest of the header out of step.
        const auto endsElsewhere = [&] {
            return damaged(attribute + " does not end at its stated " + std::to_string(claimed) + " bytes");
        };

        if (const int fixed = fixedSize(type); fixed >= 0) {
            if (claimed != fixed) return endsElsewhere();
            unsigned char value[16];
            const bool window = name == "dataWindow" && type == "box2i";
            const bool tiles = name == "tiles" && type == "tiledesc";
            if (!window && !tiles) {
                in.skip(claimed);
                continue;
            }
            if (!in.read(value, std::size_t(claimed))) return check;
            const std::int64_t w = window ? i32(value + 8) - i32(value) + 1 : u32(value);
            const std::int64_t h = window ? i32(value + 12) - i32(value + 4) + 1 : u32(value + 4);
            if (w > 0 && h > 0 && w > maxPixels / h) {  // w × h > maxPixels, without overflowing 2^63
                check.tooLarge = true, check.tile = tiles, check.width = w, check.height = h;
                return check;
            }
        } else if (type == "chlist") {
            if (channelListBytes(in, claimed) != claimed) return endsElsewhere();
        } else if (type == "stringvector") {
            if (stringVectorBytes(in, claimed) != claimed) return endsElsewhere();
        } else if (type == "preview") {
            // Width, height, then RGBA8 pixels.
            unsigned char size[8];
            if (claimed < 8 || !in.read(size, 8)) return endsElsewhere();
            const std::uint64_t pixels = std::uint64_t(u32(size)) * std::uint64_t(u32(size + 4));
            if (pixels > std::uint64_t(claimed) / 4 || 8 + 4 * pixels != std::uint64_t(claimed)) return endsElsewhere();
            in.skip(claimed - 8);
        } else {
            in.skip(claimed);  // read at the stated size: strings, float vectors, unknown types
        }
    }
    return check;
}

}  // namespace shbake
