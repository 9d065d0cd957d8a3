#include "shbake/core/output.h"

#include <clocale>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include "shbake/lighting/coefficients.h"
#include "shbake/core/error.h"
#include "shbake/quality/svg.h"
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

// A SIGKILLed run leaves ".NAME.shbake-PID-RANDOM.tmp"; the next write of
// NAME removes those whose PID no longer runs, and nothing else.
TEST(Output, NextWriteRemovesTheTemporariesOfDeadWriters) {
    const std::string dir = test::tempDir("output-stale");
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) ::_exit(0);
    ASSERT_EQ(::waitpid(child, nullptr, 0), child);  // reaped: the pid names no process now
    const std::string dead = std::to_string(child), live = std::to_string(::getpid());
    const std::vector<std::string> stale{".a.txt.shbake-" + dead + "-123.tmp", ".a.txt.shbake-" + dead + "-7.tmp"};
    const std::vector<std::string> kept{".a.txt.shbake-" + live + "-123.tmp",   // a live writer (this process)
                                        ".b.txt.shbake-" + dead + "-123.tmp",   // another output's
                                        ".a.txt.shbake-x-1.tmp", "a.txt.shbake-" + dead + "-1.tmp",
                                        ".a.txt.shbake-" + dead + "-1.tmp.bak"};
    for (const std::string& f : stale) std::ofstream(dir + "/" + f) << "partial";
    for (const std::string& f : kept) std::ofstream(dir + "/" + f) << "other";
    writeOutput(dir + "/a.txt", "complete");
    EXPECT_EQ(slurp(dir + "/a.txt"), "complete");
    for (const std::string& f : stale) EXPECT_FALSE(fs::exists(dir + "/" + f)) << f;
    for (const std::string& f : kept) EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
    EXPECT_EQ(removeStaleTemporaries(dir + "/a.txt"), 0);  // nothing stale is left
    std::ofstream(dir + "/" + stale[0]) << "partial";
    EXPECT_EQ(removeStaleTemporaries(dir + "/a.txt"), 1);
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

// Library output does not depend on the C locale: a program linking
// libshbake that sets a comma-decimal locale must still get "0.5" in JSON
// and SVG (snprintf would write "0,5"). The locale is compiled here from
// Debian's `locales` data (scripts/install-deps.sh installs it), into a
// private folder, so the test needs no root and no locale generated on the
// machine; it fails, and does not skip, when it cannot make one.
TEST(Output, NumbersIgnoreACommaDecimalLocale) {
    const std::string dir = test::tempDir("output-locale");
    // ISO-8859-1: a small charmap compiles in a fifth of UTF-8's time; the numbers are ASCII either way.
    const std::string command = "localedef -i de_DE -f ISO-8859-1 " + dir + "/de_DE.ISO-8859-1 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0) << command << " (is Debian's locales package installed?)";
    ASSERT_EQ(::setenv("LOCPATH", dir.c_str(), 1), 0);
    const std::string before = std::setlocale(LC_ALL, nullptr);
    ASSERT_NE(std::setlocale(LC_ALL, "de_DE.ISO-8859-1"), nullptr) << "LOCPATH=" << dir;
    // The negative control: C's own formatting now writes a comma.
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", 0.5);
    const std::string cFormatted = buf;

    const std::string json = dumpJson({{"half", 0.5}, {"list", {1.25, -3e-7}}, {"whole", 2.0}});
    SHCoefficients sh;
    sh.lmax = 0;
    sh.rgb = {{0.5, 0.25, 0.125}};
    const std::string coefficients = toJson(sh, minIrradiance(sh));
    Plot plot;
    plot.series = {{"a", {{0.5, 0.25, "x"}, {1.5, 0.125, "y"}}}};
    plot.tolerance = 0.2;
    const std::string svg = svgPlots({plot});
    std::setlocale(LC_ALL, before.c_str());
    ::unsetenv("LOCPATH");

    ASSERT_EQ(cFormatted, "0,5") << "the locale did not take effect, so the test proves nothing";
    EXPECT_EQ(json, "{\n  \"half\": 0.5,\n  \"list\": [1.25, -2.9999999999999999e-07],\n  \"whole\": 2.0\n}\n");
    EXPECT_NE(coefficients.find("[0.5, 0.25, 0.125]"), std::string::npos) << coefficients;
    EXPECT_NE(svg.find("tolerance 20%"), std::string::npos) << svg;
    EXPECT_NE(svg.find("width=\"800.00\""), std::string::npos) << svg;
}
