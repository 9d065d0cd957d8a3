#include "shbake/output.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "shbake/error.h"
#include "test_util.h"

using namespace shbake;
namespace fs = std::filesystem;

namespace {
std::string slurp(const std::string& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}
}  // namespace

TEST(Output, WritesAtomicallyAndLeavesNoTemporaries) {
    const std::string dir = test::tempDir("output");
    writeOutput(dir + "/a.txt", "first");
    writeOutput(dir + "/a.txt", "second");
    EXPECT_EQ(slurp(dir + "/a.txt"), "second");
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(Output, UncommittedTemporaryIsRemoved) {
    const std::string dir = test::tempDir("output-abort");
    {
        AtomicOutput out(dir + "/b.bin");
        std::ofstream(out.tempPath()) << "partial";
    }
    EXPECT_TRUE(fs::is_empty(dir));
}

TEST(Output, RefusesMissingFolderAndInputOverwrite) {
    const std::string dir = test::tempDir("output-refuse");
    EXPECT_THROW(writeOutput(dir + "/no/such/folder/x.txt", "x"), Error);
    std::ofstream(dir + "/in.exr") << "input";
    EXPECT_THROW(refuseOverwritingInputs(dir + "/in.exr", {dir + "/in.exr"}), Error);
    EXPECT_THROW(refuseOverwritingInputs(dir + "/./in.exr", {dir + "/in.exr"}), Error);  // same file, other spelling
    EXPECT_NO_THROW(refuseOverwritingInputs(dir + "/out.json", {dir + "/in.exr"}));
    EXPECT_EQ(slurp(dir + "/in.exr"), "input");
}
