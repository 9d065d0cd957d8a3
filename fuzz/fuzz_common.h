// What the three harnesses share: a private folder per fuzzing process (the
// readers take paths, as the CLI gives them), and quiet, single-threaded
// OpenImageIO so that a run is fast and reproducible.
#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <OpenImageIO/imageio.h>

namespace shbake::fuzz {

// A folder of this process's own (libFuzzer's -jobs runs several).
inline const std::filesystem::path& folder() {
    static const std::filesystem::path dir = [] {
        auto d = std::filesystem::temp_directory_path() / ("shbake-fuzz-" + std::to_string(::getpid()));
        std::filesystem::create_directories(d);
        return d;
    }();
    return dir;
}

// Writes the input to folder()/name and returns the path.
inline std::string writeInput(const std::string& name, const uint8_t* data, size_t size) {
    const std::string path = (folder() / name).string();
    std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), std::streamsize(size));
    return path;
}

// One thread, and only the reader the file name implies: shbake reads EXR,
// HDR, PNG and JPEG, which the harnesses name by magic number. OpenImageIO
// otherwise tries each of its ~30 readers (TIFF, PSD, RAW, video...) on a
// file its extension's reader refuses, which costs most of an execution on
// mutated input and fuzzes code shbake should not be reaching at all (see
// the report on restricting the probe reader to its four formats).
inline void quietOpenImageIO() {
    OIIO::attribute("threads", 1);
    OIIO::attribute("exr_threads", 1);
    OIIO::attribute("try_all_readers", 0);
}

}  // namespace shbake::fuzz
