// End-to-end tests of the shbake binary: each test runs SHBAKE_BIN in a child
// process with stdout and stderr captured to files, and checks the exit
// status, both streams and the files it leaves behind. Covers the man pages
// against --help (one option table, STYLE.md), SPEC §2 conventions as seen
// from outside, the output formats, and SPEC §4 bad-input behaviour.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenImageIO/imageio.h>

#include "shbake/error.h"
#include "test_util.h"

namespace fs = std::filesystem;
using nlohmann::json;
using shbake::test::samplePath;
using shbake::test::tempDir;

namespace {

// ---------------------------------------------------------------------------
// Running the binary

struct Result {
    int status = -1;  // exit status, or 128 + signal number when killed
    bool signaled = false;
    std::string out, err;
};

std::ostream& operator<<(std::ostream& o, const Result& r) {
    return o << "exit " << r.status << (r.signaled ? " (signal)" : "") << "\n--- stdout ---\n"
             << r.out.substr(0, 2000) << "\n--- stderr ---\n" << r.err.substr(0, 2000);
}

std::string readFile(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void writeFile(const std::string& path, const std::string& data) {
    std::ofstream out(path, std::ios::binary);
    out << data;
    if (!out) throw std::runtime_error("cannot write " + path);
}

struct RunOptions {
    std::string cwd;                                             // "" = the test's own
    std::map<std::string, std::optional<std::string>> env;       // nullopt = unset
};

// Runs `shbake args...`; stdin is /dev/null.
Result runCli(const std::vector<std::string>& args, const RunOptions& options = {}) {
    static int counter = 0;
    const fs::path dir = fs::path(SHBAKE_TEST_TMP) / ("cli_capture-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::string outPath = (dir / (std::to_string(counter) + ".out")).string();
    const std::string errPath = (dir / (std::to_string(counter) + ".err")).string();
    ++counter;

    std::vector<std::string> argvStrings{SHBAKE_BIN};
    argvStrings.insert(argvStrings.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : argvStrings) argv.push_back(a.data());
    argv.push_back(nullptr);

    const pid_t pid = ::fork();
    if (pid < 0) throw std::runtime_error("fork failed");
    if (pid == 0) {
        const int in = ::open("/dev/null", O_RDONLY);
        const int out = ::open(outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int err = ::open(errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (in < 0 || out < 0 || err < 0) ::_exit(126);
        ::dup2(in, 0), ::dup2(out, 1), ::dup2(err, 2);
        if (!options.cwd.empty() && ::chdir(options.cwd.c_str()) != 0) ::_exit(126);
        for (const auto& [name, value] : options.env) {
            if (value) ::setenv(name.c_str(), value->c_str(), 1);
            else ::unsetenv(name.c_str());
        }
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    int ws = 0;
    while (::waitpid(pid, &ws, 0) < 0)
        if (errno != EINTR) throw std::runtime_error("waitpid failed");
    Result r;
    if (WIFEXITED(ws)) r.status = WEXITSTATUS(ws);
    else if (WIFSIGNALED(ws)) r.status = 128 + WTERMSIG(ws), r.signaled = true;
    r.out = readFile(outPath);
    r.err = readFile(errPath);
    return r;
}

// Exactly one complete line.
bool isOneLine(const std::string& s) {
    return !s.empty() && s.back() == '\n' && std::count(s.begin(), s.end(), '\n') == 1;
}

std::vector<std::string> lines(const std::string& s) {
    std::vector<std::string> v;
    std::istringstream in(s);
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
}

std::set<std::string> listDir(const std::string& dir) {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
    return names;
}

std::string studio() { return samplePath("studio.exr"); }

// Removes this process's capture folder (and the other per-process folders)
// after the last test.
class PerProcessCleanup : public ::testing::Environment {
public:
    void TearDown() override {
        const std::string suffix = "-" + std::to_string(::getpid());
        std::error_code ec;
        for (const auto& e : fs::directory_iterator(SHBAKE_TEST_TMP, ec)) {
            const std::string n = e.path().filename().string();
            if (n.size() > suffix.size() && n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0)
                fs::remove_all(e.path(), ec);
        }
    }
};
[[maybe_unused]] ::testing::Environment* const kCleanup = ::testing::AddGlobalTestEnvironment(new PerProcessCleanup);

// ---------------------------------------------------------------------------
// Writing probes, independently of the library's own geometry code: the
// direction of each pixel is computed here from shbake(1)'s formula.

void writeExr(const std::string& path, int w, int h, const std::vector<float>& rgb) {
    auto out = OIIO::ImageOutput::create(path);
    OIIO::ImageSpec spec(w, h, 3, OIIO::TypeFloat);
    spec.attribute("compression", "zip");
    if (!out || !out->open(path, spec) || !out->write_image(OIIO::TypeFloat, rgb.data()) || !out->close())
        throw std::runtime_error("cannot write " + path);
}

// shbake(1) CONVENTIONS: u = (c+½)/W, v = (r+½)/H, θ = πv, φ = 2πu,
// d = (−sinθ cosφ, cosθ, −sinθ sinφ).
template <class Fn>
std::string writeDocumentedLatLong(const std::string& path, int w, int h, Fn radiance) {
    std::vector<float> px(std::size_t(w) * h * 3);
    for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) {
            const double theta = std::numbers::pi * (r + 0.5) / h, phi = 2 * std::numbers::pi * (c + 0.5) / w;
            const double d[3] = {-std::sin(theta) * std::cos(phi), std::cos(theta), -std::sin(theta) * std::sin(phi)};
            radiance(d[0], d[1], d[2], &px[(std::size_t(r) * w + c) * 3]);
        }
    writeExr(path, w, h, px);
    return path;
}

json parseJson(const std::string& text) { return json::parse(text); }

// ---------------------------------------------------------------------------
// Options in --help and in the man pages

const std::vector<std::string> kCommands = {"project", "matrix", "info"};

// Options of CLI11's help text: the first word of each line of the
// "Options:" block that starts with '-', split at commas.
std::set<std::string> helpOptions(const std::string& help) {
    std::set<std::string> opts;
    bool inOptions = false;
    for (const std::string& line : lines(help)) {
        if (line == "Options:") {
            inOptions = true;
            continue;
        }
        if (!inOptions) continue;
        if (line.empty() || line[0] != ' ') {
            inOptions = false;
            continue;
        }
        const auto start = line.find_first_not_of(' ');
        if (start == std::string::npos || line[start] != '-') continue;
        const std::string first = line.substr(start, line.find(' ', start) - start);
        std::stringstream names(first);
        for (std::string n; std::getline(names, n, ',');) opts.insert(n);
    }
    return opts;
}

std::string manPath(const std::string& command) {
    return std::string(SHBAKE_MAN) + "/" + (command.empty() ? "shbake" : "shbake-" + command) + ".1";
}

// Lines of the mdoc section `.Sh name` (up to the next .Sh).
std::string manSection(const std::string& page, const std::string& name) {
    std::string text;
    bool in = false;
    for (const std::string& line : lines(page)) {
        if (line.rfind(".Sh ", 0) == 0) in = line == ".Sh " + name;
        else if (in) text += line + "\n";
    }
    return text;
}

bool isMdocMacro(const std::string& t) { return std::regex_match(t, std::regex("[A-Z][a-z][a-z]?|%[A-Z]")); }

// Flags named by `Fl` in mdoc text: `Fl \-name` and `Fl -name` are --name,
// `Fl o` is -o, `Fl qv` is -q and -v. Every argument of Fl up to the next
// macro counts; delimiters (| , ; .) are skipped.
std::set<std::string> manFlags(const std::string& text) {
    std::set<std::string> flags;
    for (const std::string& line : lines(text)) {
        if (line.empty() || line[0] != '.') continue;
        std::istringstream words(line.substr(1));
        std::vector<std::string> t;
        for (std::string w; words >> w;) t.push_back(w);
        for (std::size_t i = 0; i < t.size(); ++i) {
            if (t[i] != "Fl") continue;
            for (std::size_t j = i + 1; j < t.size() && !isMdocMacro(t[j]); ++j) {
                std::string a = t[j];
                if (a == "|" || a == "," || a == ";" || a == "." || a == ")" || a == "(") continue;
                if (a.rfind("\\-", 0) == 0) flags.insert("--" + a.substr(2));
                else if (a.rfind("-", 0) == 0) flags.insert("--" + a.substr(1));
                else
                    for (char c : a) flags.insert(std::string("-") + c);
            }
        }
    }
    return flags;
}

std::string joined(const std::set<std::string>& s) {
    std::string r;
    for (const auto& x : s) r += (r.empty() ? "" : " ") + x;
    return r;
}

}  // namespace

// ===========================================================================
// Man pages against --help

class ManPage : public ::testing::TestWithParam<std::string> {};

TEST_P(ManPage, OptionsSectionListsExactlyTheOptionsOfHelp) {
    const std::string cmd = GetParam();
    std::vector<std::string> args;
    if (!cmd.empty()) args.push_back(cmd);
    args.push_back("--help");
    const Result help = runCli(args);
    ASSERT_EQ(help.status, 0) << help;
    const std::set<std::string> fromHelp = helpOptions(help.out);
    // The parser must have found something, or the comparison below proves nothing.
    ASSERT_TRUE(fromHelp.count("--help") && fromHelp.size() >= 3) << "parsed: " << joined(fromHelp) << "\n" << help.out;

    const std::string page = readFile(manPath(cmd));
    ASSERT_FALSE(page.empty()) << manPath(cmd);
    const std::set<std::string> fromMan = manFlags(manSection(page, "OPTIONS"));
    EXPECT_EQ(fromMan, fromHelp) << manPath(cmd) << " OPTIONS: " << joined(fromMan) << "\nhelp: " << joined(fromHelp);
}

// A flag mentioned anywhere in a page exists: in the command itself or among
// the global options (shbake(1) may mention any command's options).
TEST_P(ManPage, EveryFlagMentionedExists) {
    const std::string cmd = GetParam();
    std::set<std::string> known = helpOptions(runCli({"--help"}).out);
    for (const std::string& c : kCommands)
        if (cmd.empty() || c == cmd)
            for (const std::string& o : helpOptions(runCli({c, "--help"}).out)) known.insert(o);
    ASSERT_GE(known.size(), 5u) << joined(known);
    const std::set<std::string> mentioned = manFlags(readFile(manPath(cmd)));
    ASSERT_FALSE(mentioned.empty()) << manPath(cmd);
    for (const std::string& f : mentioned) EXPECT_TRUE(known.count(f)) << manPath(cmd) << " mentions " << f << ", which no --help lists";
}

TEST_P(ManPage, HasExitStatusAndExamples) {
    const std::string page = readFile(manPath(GetParam()));
    ASSERT_FALSE(page.empty()) << manPath(GetParam());
    const std::string exit = manSection(page, "EXIT STATUS");
    // The three codes of tools/cli.h (kExitOk, kExitFailure, kExitUsage).
    for (const char* code : {".It 0\n", ".It 1\n", ".It 2\n"}) EXPECT_NE(exit.find(code), std::string::npos) << code;
    const std::string examples = manSection(page, "EXAMPLES");
    EXPECT_NE(examples.find(".Dl $ shbake "), std::string::npos) << "EXAMPLES of " << manPath(GetParam()) << ":\n" << examples;
}

TEST_P(ManPage, HelpCommandPrintsTheSameTextAsDashDashHelp) {
    const std::string cmd = GetParam();
    const Result viaFlag = cmd.empty() ? runCli({"--help"}) : runCli({cmd, "--help"});
    const Result viaHelp = cmd.empty() ? runCli({"help"}) : runCli({"help", cmd});
    ASSERT_EQ(viaFlag.status, 0) << viaFlag;
    ASSERT_EQ(viaHelp.status, 0) << viaHelp;
    EXPECT_FALSE(viaFlag.out.empty());
    EXPECT_EQ(viaHelp.out, viaFlag.out);
    EXPECT_EQ(viaFlag.err, "");
    EXPECT_EQ(viaHelp.err, "");
}

INSTANTIATE_TEST_SUITE_P(Commands, ManPage, ::testing::Values("", "project", "matrix", "info"),
                         [](const auto& info) { return info.param.empty() ? std::string("shbake") : info.param; });

// The commands in shbake(1)'s DESCRIPTION are those of `shbake --help`.
TEST(ManPages, ShbakeListsEveryCommand) {
    const Result help = runCli({"--help"});
    ASSERT_EQ(help.status, 0) << help;
    std::set<std::string> fromHelp;
    bool in = false;
    for (const std::string& line : lines(help.out)) {
        if (line == "Subcommands:") in = true;
        else if (in && line.rfind("  ", 0) == 0 && line.size() > 2 && line[2] != ' ')
            fromHelp.insert(line.substr(2, line.find(' ', 2) - 2));
        else if (in && (line.empty() || line[0] != ' ')) in = false;
    }
    ASSERT_TRUE(fromHelp.count("project")) << help.out;
    std::set<std::string> fromMan;
    std::smatch m;
    const std::string desc = manSection(readFile(manPath("")), "DESCRIPTION");
    for (const std::string& line : lines(desc))
        if (std::regex_match(line, m, std::regex(R"(\.It Cm ([a-z-]+).*)"))) fromMan.insert(m[1]);
    EXPECT_EQ(fromMan, fromHelp) << "man: " << joined(fromMan) << "\nhelp: " << joined(fromHelp);
    // Every command has its page, and the tests above cover it.
    for (const std::string& c : fromHelp) {
        if (c == "help") continue;
        EXPECT_TRUE(fs::exists(manPath(c))) << manPath(c);
        EXPECT_NE(std::find(kCommands.begin(), kCommands.end(), c), kCommands.end()) << c << ": add it to kCommands";
    }
}

// ===========================================================================
// Version and usage errors

TEST(Cli, VersionPrintsNameAndSemver) {
    const Result r = runCli({"--version"});
    EXPECT_EQ(r.status, 0) << r;
    EXPECT_TRUE(std::regex_match(r.out, std::regex("shbake [0-9]+\\.[0-9]+\\.[0-9]+\n"))) << r;
    EXPECT_EQ(r.out, std::string("shbake ") + shbake::version() + "\n");
    EXPECT_EQ(r.err, "");
}

class UsageError : public ::testing::TestWithParam<std::vector<std::string>> {};

TEST_P(UsageError, ExitsTwoWithOneLineOnStderr) {
    const Result r = runCli(GetParam());
    EXPECT_EQ(r.status, 2) << r;
    EXPECT_TRUE(isOneLine(r.err)) << r;
    EXPECT_EQ(r.out, "") << r;
}

INSTANTIATE_TEST_SUITE_P(
    Cli, UsageError,
    ::testing::Values(std::vector<std::string>{"frobnicate"}, std::vector<std::string>{"--frobnicate"},
                      std::vector<std::string>{"project", "--frobnicate", studio()},
                      std::vector<std::string>{"matrix", "--lmax", "2", studio()},  // matrix has no --lmax
                      std::vector<std::string>{"project", "--lmax", "65", studio()},
                      std::vector<std::string>{"project", "--lmax", "-1", studio()},
                      std::vector<std::string>{"project", "--lmax", "two", studio()},
                      std::vector<std::string>{"project", "--lmax", "2.5", studio()},
                      std::vector<std::string>{"project", "--format", "yaml", studio()},
                      std::vector<std::string>{"project", "--nonfinite", "ignore", studio()},
                      std::vector<std::string>{"project", "--max-pixels", "0", studio()},
                      std::vector<std::string>{"--threads", "-1", "project", studio()},
                      std::vector<std::string>{"project"}, std::vector<std::string>{"info"},
                      std::vector<std::string>{"help", "frobnicate"}));

TEST(Cli, NoCommandPrintsHelpOnStderrAndExitsTwo) {
    const Result r = runCli({});
    EXPECT_EQ(r.status, 2) << r;
    EXPECT_EQ(r.out, "");
    EXPECT_NE(r.err.find("Usage:"), std::string::npos) << r;
}

// ===========================================================================
// project

namespace {
const json& studioJson() {
    static const json j = [] {
        const Result r = runCli({"project", studio()});
        if (r.status != 0) throw std::runtime_error("shbake project studio.exr failed");
        return parseJson(r.out);
    }();
    return j;
}
}  // namespace

TEST(Project, StdoutIsOnlyTheJsonDocument) {
    const Result r = runCli({"project", studio()});
    ASSERT_EQ(r.status, 0) << r;
    json j;
    ASSERT_NO_THROW(j = parseJson(r.out)) << r;  // throws on anything but one JSON value
    EXPECT_EQ(j["schema"], "shbake-sh/1");
    EXPECT_EQ(j["quantity"], "radiance");
    EXPECT_EQ(j["lmax"], 2);
    EXPECT_EQ(j["count"], 9);
    EXPECT_EQ(j["phase"], "no Condon-Shortley phase");
    EXPECT_EQ(j["indexing"], "i = l*(l+1)+m");
    EXPECT_EQ(j["frame"], "glTF world: right-handed, +Y up");
    EXPECT_EQ(j["channels"], json({"R", "G", "B"}));
    EXPECT_EQ(j["colorspace"], "lin_rec709");
    EXPECT_EQ(j["window"], "none");
    EXPECT_EQ(j["generator"], std::string("shbake ") + shbake::version());
    ASSERT_TRUE(j["coefficients"].is_array());
    ASSERT_EQ(j["coefficients"].size(), 9u);
    for (const auto& c : j["coefficients"]) EXPECT_EQ(c.size(), 3u) << c;
    for (int ch = 0; ch < 3; ++ch) EXPECT_GT(j["coefficients"][0][ch].get<double>(), 0) << "L00 channel " << ch;
    // samples/README.md: studio.exr is 512×256 with 798 pixels below 0.
    EXPECT_EQ(j["source"]["width"], 512);
    EXPECT_EQ(j["source"]["height"], 256);
    EXPECT_EQ(j["source"]["layout"], "latlong");
    EXPECT_EQ(j["source"]["path"], studio());
    EXPECT_EQ(j["source"]["negative_pixels"], 798);
    EXPECT_EQ(j["source"]["nonfinite_replaced"], 0);
    EXPECT_TRUE(j["min_irradiance"]["value"].is_number());
    // Diagnostics went to stderr: the negative-pixel warning and the summary.
    EXPECT_NE(r.err.find(studio() + ": 798 pixels have negative values"), std::string::npos) << r;
    EXPECT_NE(r.err.find("lmax 2, 9 RGB coefficients"), std::string::npos) << r;
}

TEST(Project, Lmax4Gives25CoefficientsWhoseFirstNineAreTheLmax2Ones) {
    const Result r = runCli({"project", "--lmax", "4", studio()});
    ASSERT_EQ(r.status, 0) << r;
    const json j = parseJson(r.out);
    EXPECT_EQ(j["lmax"], 4);
    EXPECT_EQ(j["count"], 25);
    ASSERT_EQ(j["coefficients"].size(), 25u);
    const json& low = studioJson()["coefficients"];
    for (int i = 0; i < 9; ++i)
        for (int ch = 0; ch < 3; ++ch) {
            const double a = j["coefficients"][i][ch], b = low[i][ch];
            // Bands are projected independently; only the world-frame SH
            // rotation, whose quadrature order depends on lmax, may differ,
            // by round-off (rotation.h: ~1e-15 per entry).
            EXPECT_NEAR(a, b, 1e-12 * (1 + std::abs(b))) << "i " << i << " ch " << ch;
        }
}

TEST(Project, OutputFileEqualsStdoutAndStdoutStaysEmpty) {
    const std::string dir = tempDir("cli_project_o");
    const Result toStdout = runCli({"project", studio()});
    const Result toDash = runCli({"project", "-o", "-", studio()});
    const Result toFile = runCli({"project", "-o", dir + "/out.json", studio()});
    ASSERT_EQ(toStdout.status, 0) << toStdout;
    ASSERT_EQ(toDash.status, 0) << toDash;
    ASSERT_EQ(toFile.status, 0) << toFile;
    EXPECT_EQ(toDash.out, toStdout.out);
    EXPECT_EQ(toFile.out, "");
    EXPECT_EQ(readFile(dir + "/out.json"), toStdout.out);
    EXPECT_EQ(listDir(dir), std::set<std::string>{"out.json"});  // no temporary left behind
    EXPECT_NE(toFile.err.find("-> " + dir + "/out.json"), std::string::npos) << toFile;
    // A relative -o is relative to the working folder.
    const Result relative = runCli({"project", "-o", "rel.json", studio()}, {.cwd = dir, .env = {}});
    ASSERT_EQ(relative.status, 0) << relative;
    EXPECT_EQ(relative.out, "");
    EXPECT_EQ(readFile(dir + "/rel.json"), toStdout.out);
    EXPECT_EQ(listDir(dir), (std::set<std::string>{"out.json", "rel.json"}));
}

TEST(Project, FormatFollowsTheExtensionOrTheFlag) {
    const std::string dir = tempDir("cli_project_formats");
    const json& ref = studioJson();
    struct Case {
        std::vector<std::string> args;
        std::string file;    // "" = stdout
        std::string marker;  // a line only that format has
    };
    const std::vector<Case> cases = {
        {{"--format", "c"}, "", "static const float shbake_sh[SHBAKE_SH_COUNT][3] = {"},
        {{"-o", dir + "/x.h"}, "x.h", "static const float shbake_sh[SHBAKE_SH_COUNT][3] = {"},
        {{"-o", dir + "/x.glsl"}, "x.glsl", "const vec3 SH_COEFFS[9] = vec3[9]("},
        {{"--format", "glsl"}, "", "const vec3 SH_COEFFS[9] = vec3[9]("},
        {{"-o", dir + "/x.txt"}, "x.txt", "# l m R G B"},
        {{"--format", "text"}, "", "# l m R G B"},
        {{"-o", dir + "/x.dat"}, "x.dat", "  \"schema\": \"shbake-sh/1\","},
        {{"--format", "json", "-o", dir + "/y.txt"}, "y.txt", "  \"schema\": \"shbake-sh/1\","},
    };
    for (const Case& c : cases) {
        std::vector<std::string> args{"project"};
        args.insert(args.end(), c.args.begin(), c.args.end());
        args.push_back(studio());
        const Result r = runCli(args);
        ASSERT_EQ(r.status, 0) << r;
        const std::string text = c.file.empty() ? r.out : readFile(dir + "/" + c.file);
        if (!c.file.empty()) {
            EXPECT_EQ(r.out, "") << c.file;
        }
        const auto ls = lines(text);
        EXPECT_NE(std::find(ls.begin(), ls.end(), c.marker), ls.end()) << c.marker << " not in:\n" << text;
    }
    // The text format's 17 significant digits read back to the JSON's doubles exactly.
    int rows = 0;
    for (const std::string& line : lines(readFile(dir + "/x.txt"))) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream in(line);
        int l, m;
        double v[3];
        ASSERT_TRUE(in >> l >> m >> v[0] >> v[1] >> v[2]) << line;
        const int i = l * (l + 1) + m;
        ASSERT_EQ(i, rows) << "text rows are in index order: " << line;
        for (int ch = 0; ch < 3; ++ch) EXPECT_EQ(v[ch], ref["coefficients"][i][ch].get<double>()) << line;
        ++rows;
    }
    EXPECT_EQ(rows, 9);
    // The C header's 9 significant digits agree with the JSON to 9 digits.
    std::smatch m;
    const std::regex triple(R"(\{([-0-9.e+]+)f, ([-0-9.e+]+)f, ([-0-9.e+]+)f\},)");
    int i = 0;
    for (const std::string& line : lines(readFile(dir + "/x.h")))
        if (std::regex_search(line, m, triple)) {
            for (int ch = 0; ch < 3; ++ch) {
                const double want = ref["coefficients"][i][ch];
                // %.9g rounds to 9 significant digits: relative error ≤ 5e-9.
                EXPECT_NEAR(std::stod(m[ch + 1]), want, 5e-9 * std::abs(want) + 1e-300) << line;
            }
            ++i;
        }
    EXPECT_EQ(i, 9);
}

TEST(Project, ResultDoesNotDependOnThreads) {
    const Result one = runCli({"--threads", "1", "project", "--lmax", "6", studio()});
    const Result many = runCli({"--threads", "7", "project", "--lmax", "6", studio()});
    ASSERT_EQ(one.status, 0) << one;
    ASSERT_EQ(many.status, 0) << many;
    EXPECT_EQ(one.out, many.out);  // bit-identical (SPEC §4)
}

TEST(Project, GlobalOptionsWorkBeforeAndAfterTheCommand) {
    // studio.exr always warns (negative pixels); -q silences all but errors.
    for (const auto& args : {std::vector<std::string>{"-q", "project", studio()},
                             std::vector<std::string>{"project", "-q", studio()},
                             std::vector<std::string>{"project", studio(), "--quiet"}}) {
        const Result r = runCli(args);
        EXPECT_EQ(r.status, 0) << r;
        EXPECT_EQ(r.err, "") << r;
        EXPECT_FALSE(r.out.empty());
    }
    const Result verbose = runCli({"project", "-v", studio()});
    EXPECT_EQ(verbose.status, 0) << verbose;
    EXPECT_NE(verbose.err.find("512x256 latlong"), std::string::npos) << verbose;
    const Result normal = runCli({"project", studio()});
    EXPECT_EQ(normal.err.find("512x256 latlong"), std::string::npos) << normal;
}

// SPEC §2 from the outside: a probe written with the man page's direction
// formula, R = 1 + x, G = 1 + y, B = 1 + z, has L00 = 2√π in every channel
// and one band-1 coefficient per channel, √(4π/3), at the index of the
// basis table (i = 3 for x, 1 for y, 2 for z), with a + sign (no
// Condon–Shortley phase); all others vanish.
TEST(Project, ConventionsOfTheManPage) {
    const std::string dir = tempDir("cli_conventions");
    const std::string probe = writeDocumentedLatLong(dir + "/xyz.exr", 256, 128, [](double x, double y, double z, float* rgb) {
        rgb[0] = float(1 + x), rgb[1] = float(1 + y), rgb[2] = float(1 + z);
    });
    const double l00 = 2 * std::sqrt(std::numbers::pi), l1 = std::sqrt(4 * std::numbers::pi / 3);
    // Pixel centres times exact solid angles: in φ the sums are exact, in θ
    // it is the midpoint rule, error ~Δθ²/24 ≈ 3e-5 relative at H = 128;
    // float pixels add ~1e-7. 1e-3 is well above both and far below l1.
    const double tol = 1e-3;
    auto check = [&](const json& c, const std::map<std::pair<int, int>, double>& expected, const std::string& what) {
        for (int i = 0; i < 9; ++i)
            for (int ch = 0; ch < 3; ++ch) {
                auto it = expected.find({i, ch});
                const double want = i == 0 ? l00 : it == expected.end() ? 0.0 : it->second;
                EXPECT_NEAR(c[i][ch].get<double>(), want, tol) << what << ": i " << i << " channel " << ch;
            }
    };
    const Result r = runCli({"project", probe});
    ASSERT_EQ(r.status, 0) << r;
    check(parseJson(r.out)["coefficients"], {{{3, 0}, l1}, {{1, 1}, l1}, {{2, 2}, l1}}, "unrotated");

    // --rotate-y 90 turns +X toward −Z (shbake-project(1)): R = 1 + x becomes
    // 1 − z, B = 1 + z becomes 1 + x, G is unchanged.
    const Result rot = runCli({"project", "--rotate-y", "90", probe});
    ASSERT_EQ(rot.status, 0) << rot;
    const json j = parseJson(rot.out);
    EXPECT_EQ(j["rotation"]["y_degrees"], 90.0);
    check(j["coefficients"], {{{2, 0}, -l1}, {{1, 1}, l1}, {{3, 2}, l1}}, "--rotate-y 90");
}

// ===========================================================================
// matrix

TEST(Matrix, FromProbeAndFromProjectJsonAgree) {
    const std::string dir = tempDir("cli_matrix");
    ASSERT_EQ(runCli({"project", "-o", dir + "/sh.json", studio()}).status, 0);
    const Result fromProbe = runCli({"matrix", studio()});
    const Result fromSh = runCli({"matrix", dir + "/sh.json"});
    ASSERT_EQ(fromProbe.status, 0) << fromProbe;
    ASSERT_EQ(fromSh.status, 0) << fromSh;
    json a = parseJson(fromProbe.out), b = parseJson(fromSh.out);
    EXPECT_EQ(a["schema"], "shbake-matrix/1");
    EXPECT_EQ(a["quantity"], "irradiance");
    EXPECT_EQ(a["from_lmax"], 2);
    ASSERT_TRUE(a["matrices"].is_object());
    EXPECT_EQ(a["matrices"], b["matrices"]);  // JSON numbers round-trip exactly
    // Only a probe has a source.
    EXPECT_EQ(a["source"]["path"], studio());
    EXPECT_FALSE(b.contains("source"));
    a.erase("source");
    EXPECT_EQ(a, b);
}

// The matrices follow shbake-matrix(1)'s formula, with c1..c5 computed from
// the man page's expressions, and agree with the paper's printed constants.
TEST(Matrix, FollowsTheFormulaOfTheManPage) {
    const Result r = runCli({"matrix", studio()});
    ASSERT_EQ(r.status, 0) << r;
    const json j = parseJson(r.out);
    const json& L = studioJson()["coefficients"];
    const double pi = std::numbers::pi;
    const double a0 = pi, a1 = 2 * pi / 3, a2 = pi / 4;
    const double k0 = 1 / (2 * std::sqrt(pi)), k1 = std::sqrt(3 / (4 * pi));
    const double k20 = std::sqrt(5 / (16 * pi)), k22 = std::sqrt(15 / (16 * pi));
    const double c[6] = {0, a2 * k22, a1 * k1 / 2, 3 * a2 * k20, a0 * k0, a2 * k20};
    // Ramamoorthi & Hanrahan print them to 6 decimals, computed from 6-digit
    // basis constants: they differ from the exact values by up to 1.2e-6 (c3).
    const double paper[6] = {0, 0.429043, 0.511664, 0.743125, 0.886227, 0.247708};
    for (int i = 1; i <= 5; ++i) EXPECT_NEAR(c[i], paper[i], 1.5e-6) << "c" << i;
    const char* names[3] = {"R", "G", "B"};
    for (int ch = 0; ch < 3; ++ch) {
        auto l = [&](int band, int m) { return L[band * (band + 1) + m][ch].get<double>(); };
        // Each entry: {constant, coefficient} terms.
        using Terms = std::vector<std::pair<double, double>>;
        const Terms want[4][4] = {
            {{{c[1], l(2, 2)}}, {{c[1], l(2, -2)}}, {{c[1], l(2, 1)}}, {{c[2], l(1, 1)}}},
            {{{c[1], l(2, -2)}}, {{-c[1], l(2, 2)}}, {{c[1], l(2, -1)}}, {{c[2], l(1, -1)}}},
            {{{c[1], l(2, 1)}}, {{c[1], l(2, -1)}}, {{c[3], l(2, 0)}}, {{c[2], l(1, 0)}}},
            {{{c[2], l(1, 1)}}, {{c[2], l(1, -1)}}, {{c[2], l(1, 0)}}, {{c[4], l(0, 0)}, {-c[5], l(2, 0)}}}};
        const json& m = j["matrices"][names[ch]];
        ASSERT_EQ(m.size(), 4u);
        for (int row = 0; row < 4; ++row) {
            ASSERT_EQ(m[row].size(), 4u);
            for (int col = 0; col < 4; ++col) {
                double e = 0, scale = 0;
                for (auto [k, v] : want[row][col]) e += k * v, scale += std::abs(k * v);
                // The same expressions evaluated in another order: round-off only.
                EXPECT_NEAR(m[row][col].get<double>(), e, 1e-13 * scale) << names[ch] << " M[" << row << "][" << col << "]";
            }
        }
    }
}

TEST(Matrix, ShaderFormats) {
    const std::string dir = tempDir("cli_matrix_formats");
    struct Case {
        std::vector<std::string> args;
        std::string file, marker;
    };
    const std::vector<Case> cases = {
        {{"--format", "glsl"}, "", "const mat4 SH_IRRADIANCE_R = mat4("},
        {{"-o", dir + "/m.glsl"}, "m.glsl", "const mat4 SH_IRRADIANCE_B = mat4("},
        {{"--format", "hlsl"}, "", "static const float4x4 SH_IRRADIANCE_R = float4x4("},
        {{"-o", dir + "/m.hlsl"}, "m.hlsl", "static const float4x4 SH_IRRADIANCE_G = float4x4("},
        {{"--format", "text"}, "", "R"},
        {{"-o", dir + "/m.json"}, "m.json", "  \"schema\": \"shbake-matrix/1\","},
    };
    for (const Case& c : cases) {
        std::vector<std::string> args{"matrix"};
        args.insert(args.end(), c.args.begin(), c.args.end());
        args.push_back(studio());
        const Result r = runCli(args);
        ASSERT_EQ(r.status, 0) << r;
        const std::string text = c.file.empty() ? r.out : readFile(dir + "/" + c.file);
        if (!c.file.empty()) {
            EXPECT_EQ(r.out, "") << c.file;
        }
        const auto ls = lines(text);
        EXPECT_NE(std::find(ls.begin(), ls.end(), c.marker), ls.end()) << c.marker << " not in:\n" << text;
    }
    EXPECT_EQ(listDir(dir), (std::set<std::string>{"m.glsl", "m.hlsl", "m.json"}));
}

TEST(Matrix, RotateYIsRefusedForAnShFile) {
    const std::string dir = tempDir("cli_matrix_rotate");
    ASSERT_EQ(runCli({"project", "-o", dir + "/sh.json", studio()}).status, 0);
    const Result r = runCli({"matrix", "--rotate-y", "10", dir + "/sh.json"});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(isOneLine(r.err)) << r;
    EXPECT_NE(r.err.find(dir + "/sh.json"), std::string::npos) << r;
    EXPECT_EQ(r.out, "");
}

TEST(Matrix, IrradianceCoefficientsAreRefused) {
    const std::string dir = tempDir("cli_matrix_irradiance");
    json j = studioJson();
    j["quantity"] = "irradiance";
    writeFile(dir + "/e.json", j.dump(2));
    const Result r = runCli({"matrix", dir + "/e.json"});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(isOneLine(r.err)) << r;
    EXPECT_NE(r.err.find(dir + "/e.json"), std::string::npos) << r;
    EXPECT_EQ(r.out, "");
}

// ===========================================================================
// info

TEST(Info, ProbeAsTextAndJson) {
    const Result text = runCli({"info", studio()});
    const Result js = runCli({"info", "--json", studio()});
    ASSERT_EQ(text.status, 0) << text;
    ASSERT_EQ(js.status, 0) << js;
    const json j = parseJson(js.out);
    EXPECT_EQ(j["kind"], "probe");
    EXPECT_EQ(j["width"], 512);
    EXPECT_EQ(j["height"], 256);
    EXPECT_EQ(j["layout"], "latlong");
    EXPECT_EQ(j["compression"], "dwab");
    EXPECT_EQ(j["pixel_type"], "half");
    EXPECT_EQ(j["format"], "openexr");
    EXPECT_EQ(j["nonfinite_values"], 0);
    // samples/README.md: 798 pixels below 0; project counts the same pixels.
    EXPECT_GT(j["negative_pixels"].get<long long>(), 0);
    EXPECT_EQ(j["negative_pixels"], 798);
    EXPECT_EQ(j["negative_pixels"], studioJson()["source"]["negative_pixels"]);
    EXPECT_GE(j["negative_values"].get<long long>(), j["negative_pixels"].get<long long>());
    for (int ch = 0; ch < 3; ++ch) EXPECT_LT(j["min"][ch].get<double>(), 0) << ch;
    // power = ∫ L dω and L00 = ∫ L Y00 dω with constant Y00 = 1/(2√π), so
    // L00 = power / (2√π); both are sums over the same float pixels in
    // double, in different orders: 1e-9 relative covers the round-off.
    for (int ch = 0; ch < 3; ++ch) {
        const double power = j["power"][ch], l00 = studioJson()["coefficients"][0][ch];
        EXPECT_NEAR(l00, power / (2 * std::sqrt(std::numbers::pi)), 1e-9 * std::abs(l00)) << ch;
    }
    // The text form has every scalar member as "key: value".
    const auto ls = lines(text.out);
    for (const char* want : {"kind: probe", "width: 512", "height: 256", "layout: latlong", "compression: dwab",
                             "negative_pixels: 798", "nonfinite_values: 0"})
        EXPECT_NE(std::find(ls.begin(), ls.end(), want), ls.end()) << want << " not in:\n" << text.out;
    EXPECT_EQ(text.err, "");
    EXPECT_EQ(js.err, "");
}

TEST(Info, ShCoefficientFile) {
    const std::string dir = tempDir("cli_info_sh");
    ASSERT_EQ(runCli({"project", "-o", dir + "/sh.json", studio()}).status, 0);
    const Result text = runCli({"info", dir + "/sh.json"});
    const Result js = runCli({"info", "--json", dir + "/sh.json"});
    ASSERT_EQ(text.status, 0) << text;
    ASSERT_EQ(js.status, 0) << js;
    const json j = parseJson(js.out);
    EXPECT_EQ(j["kind"], "sh-coefficients");
    EXPECT_EQ(j["schema"], "shbake-sh/1");
    EXPECT_EQ(j["quantity"], "radiance");
    EXPECT_EQ(j["lmax"], 2);
    EXPECT_EQ(j["count"], 9);
    EXPECT_EQ(j["phase"], "no Condon-Shortley phase");
    EXPECT_EQ(j["dc"], studioJson()["coefficients"][0]);
    const auto ls = lines(text.out);
    for (const char* want : {"kind: sh-coefficients", "lmax: 2", "count: 9", "phase: no Condon-Shortley phase"})
        EXPECT_NE(std::find(ls.begin(), ls.end(), want), ls.end()) << want << " not in:\n" << text.out;
}

TEST(Info, Gltf) {
    const Result r = runCli({"info", "--json", samplePath("suzanne-draco.glb")});
    ASSERT_EQ(r.status, 0) << r;
    const json j = parseJson(r.out);
    EXPECT_EQ(j["kind"], "gltf");
    // samples/README.md: 7503 vertices, 14842 triangles, Draco-compressed.
    EXPECT_EQ(j["totals"]["vertices"], 7503) << j.dump(2);
    EXPECT_EQ(j["totals"]["triangles"], 14842) << j.dump(2);
    EXPECT_NE(j["extensionsUsed"].dump().find("KHR_draco_mesh_compression"), std::string::npos) << j.dump(2);
}

// ===========================================================================
// Colour configuration

TEST(Colour, BundledConfigLoadsWithoutOcio) {
    const Result r = runCli({"project", studio()}, {.cwd = "", .env = {{"OCIO", std::nullopt}}});
    EXPECT_EQ(r.status, 0) << r;
}

TEST(Colour, OcioEnvironmentIsHonoured) {
    const std::string missing = "/nonexistent-shbake-test/config.ocio";
    const Result r = runCli({"project", studio()}, {.cwd = "", .env = {{"OCIO", missing}}});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(isOneLine(r.err)) << r;
    EXPECT_NE(r.err.find(missing), std::string::npos) << r;
    EXPECT_EQ(r.out, "");
}

TEST(Colour, UnknownColourSpaceIsAnError) {
    const Result r = runCli({"project", "--colorspace", "no_such_space", studio()});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(isOneLine(r.err)) << r;
    EXPECT_NE(r.err.find("no_such_space"), std::string::npos) << r;
    EXPECT_EQ(r.out, "");
}

TEST(Colour, ColorspaceChangesTheCoefficients) {
    const Result lin = runCli({"project", "--colorspace", "lin_rec709", studio()});
    const Result ap1 = runCli({"project", "--colorspace", "acescg", studio()});
    ASSERT_EQ(lin.status, 0) << lin;
    ASSERT_EQ(ap1.status, 0) << ap1;
    EXPECT_EQ(parseJson(lin.out)["coefficients"], studioJson()["coefficients"]);  // the EXR default
    EXPECT_NE(parseJson(ap1.out)["coefficients"], studioJson()["coefficients"]);
    EXPECT_EQ(parseJson(ap1.out)["source"]["colorspace"], "acescg");
}

// ===========================================================================
// Bad input (SPEC §4): one line naming the file, exit 1, nothing on stdout,
// no output file, no temporary left behind, inputs unchanged.

namespace {

struct BadInput {
    std::string name;       // test name and file name
    std::vector<std::string> commands;
};

// ctest runs each test in its own process, several at once: folders shared
// by the tests of one suite are per process.
std::string perProcess(const std::string& name) { return name + "-" + std::to_string(::getpid()); }

std::string badDir() { return std::string(SHBAKE_TEST_TMP) + "/" + perProcess("cli_bad_inputs"); }

// The corpus, written once.
void writeBadInputs() {
    static bool done = false;
    if (done) return;
    const std::string dir = tempDir(perProcess("cli_bad_inputs"));
    const std::string bytes = readFile(studio());
    if (bytes.size() < 5000) throw std::runtime_error("studio.exr is too small");
    writeFile(dir + "/truncated-100.exr", bytes.substr(0, 100));
    writeFile(dir + "/truncated-5000.exr", bytes.substr(0, 5000));
    writeFile(dir + "/text.exr", "This is a text file, not an OpenEXR image.\n");
    writeExr(dir + "/wide-3to1.exr", 96, 32, std::vector<float>(96 * 32 * 3, 1.0f));
    std::vector<float> px(64 * 32 * 3, 1.0f);
    px[(3 * 64 + 5) * 3 + 1] = std::numeric_limits<float>::quiet_NaN();  // pixel (5, 3), G
    writeExr(dir + "/nan.exr", 64, 32, px);
    px[(3 * 64 + 5) * 3 + 1] = 0.0f;
    writeExr(dir + "/nan-as-zero.exr", 64, 32, px);
    px[(7 * 64 + 9) * 3 + 2] = std::numeric_limits<float>::infinity();  // pixel (9, 7), B
    writeExr(dir + "/inf.exr", 64, 32, px);

    const Result sh = runCli({"project", studio()});
    if (sh.status != 0) throw std::runtime_error("cannot project studio.exr");
    json j = parseJson(sh.out);
    json fewer = j;
    fewer["coefficients"].erase(fewer["coefficients"].size() - 1);
    writeFile(dir + "/eight-coefficients.json", fewer.dump(2));
    json phase = j;
    phase["phase"] = "Condon-Shortley phase";
    writeFile(dir + "/condon-shortley.json", phase.dump(2));
    writeFile(dir + "/not-json.json", "{\"schema\": \"shbake-sh/1\", \"coefficients\": [[1, 2, 3]");
    done = true;
}

using BadCase = std::tuple<std::string, std::string, bool>;  // file, command, with -o

std::vector<BadCase> badCases() {
    const std::vector<BadInput> inputs = {
        {"truncated-100.exr", {"project", "matrix", "info"}},
        {"truncated-5000.exr", {"project", "matrix", "info"}},
        {"text.exr", {"project", "matrix", "info"}},
        {"wide-3to1.exr", {"project", "matrix", "info"}},
        {"nan.exr", {"project", "matrix"}},  // info counts non-finite values instead
        {"inf.exr", {"project", "matrix"}},
        {"missing.exr", {"project", "matrix", "info"}},
        {"eight-coefficients.json", {"matrix", "info"}},
        {"condon-shortley.json", {"matrix", "info"}},
        {"not-json.json", {"matrix", "info"}},
        {"missing.json", {"matrix", "info"}},
    };
    std::vector<BadCase> cases;
    for (const auto& in : inputs)
        for (const auto& cmd : in.commands) {
            cases.emplace_back(in.name, cmd, false);
            if (cmd != "info") cases.emplace_back(in.name, cmd, true);  // info has no -o
        }
    return cases;
}

std::string badCaseName(const ::testing::TestParamInfo<BadCase>& info) {
    std::string n = std::get<1>(info.param) + "_" + std::get<0>(info.param) + (std::get<2>(info.param) ? "_o" : "");
    for (char& c : n)
        if (!std::isalnum((unsigned char)c)) c = '_';
    return n;
}

}  // namespace

class BadInputTest : public ::testing::TestWithParam<BadCase> {
protected:
    static void SetUpTestSuite() { writeBadInputs(); }
};

TEST_P(BadInputTest, OneLineExitOneNoOutput) {
    const auto& [name, command, withOutput] = GetParam();
    const std::string input = badDir() + "/" + name;
    const std::set<std::string> corpusBefore = listDir(badDir());
    const std::string before = fs::exists(input) ? readFile(input) : "";
    const std::string outDir = tempDir(perProcess("cli_bad_out"));
    std::vector<std::string> args{command, input};
    if (withOutput) args.insert(args.end(), {"-o", outDir + "/out.json"});

    const Result r = runCli(args);
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(isOneLine(r.err)) << r;
    EXPECT_NE(r.err.find(input), std::string::npos) << "stderr does not name " << input << "\n" << r;
    EXPECT_NE(r.err.find("error"), std::string::npos) << r;
    EXPECT_EQ(r.out, "") << r;
    EXPECT_TRUE(listDir(outDir).empty()) << "left in the output folder: " << joined(listDir(outDir));
    EXPECT_EQ(listDir(badDir()), corpusBefore) << "files appeared beside the input";
    if (fs::exists(input)) {
        EXPECT_EQ(readFile(input), before) << "input modified";
    }
}

INSTANTIATE_TEST_SUITE_P(Cli, BadInputTest, ::testing::ValuesIn(badCases()), badCaseName);

TEST(BadInput, FailedRunLeavesAnExistingOutputAsItWas) {
    writeBadInputs();
    const std::string dir = tempDir("cli_bad_keep");
    writeFile(dir + "/out.json", "previous\n");
    const Result r = runCli({"project", badDir() + "/truncated-5000.exr", "-o", dir + "/out.json"});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_EQ(readFile(dir + "/out.json"), "previous\n");
    EXPECT_EQ(listDir(dir), std::set<std::string>{"out.json"});
}

TEST(BadInput, NonFiniteErrorNamesThePixel) {
    writeBadInputs();
    const Result nan = runCli({"project", badDir() + "/nan.exr"});
    EXPECT_EQ(nan.status, 1) << nan;
    EXPECT_NE(nan.err.find("pixel (5, 3) G is NaN"), std::string::npos) << nan;
    const Result inf = runCli({"project", badDir() + "/inf.exr"});
    EXPECT_EQ(inf.status, 1) << inf;
    EXPECT_NE(inf.err.find("pixel (9, 7) B is Inf"), std::string::npos) << inf;
}

TEST(BadInput, NonFiniteZeroSucceedsAndWarnsWithTheCount) {
    writeBadInputs();
    const std::string nanPath = badDir() + "/nan.exr";
    const Result r = runCli({"project", "--nonfinite", "zero", nanPath});
    ASSERT_EQ(r.status, 0) << r;
    const json j = parseJson(r.out);
    EXPECT_EQ(j["source"]["nonfinite_replaced"], 1);
    bool warned = false;
    for (const std::string& line : lines(r.err))
        warned |= line.find("warning") != std::string::npos && line.find(nanPath) != std::string::npos &&
                   line.find("replaced 1 non-finite") != std::string::npos;
    EXPECT_TRUE(warned) << r;
    // Replacing by 0 is the same as a 0 in the file.
    const Result zero = runCli({"project", badDir() + "/nan-as-zero.exr"});
    ASSERT_EQ(zero.status, 0) << zero;
    EXPECT_EQ(j["coefficients"], parseJson(zero.out)["coefficients"]);

    const Result inf = runCli({"project", "--nonfinite", "zero", badDir() + "/inf.exr"});
    ASSERT_EQ(inf.status, 0) << inf;
    EXPECT_EQ(parseJson(inf.out)["source"]["nonfinite_replaced"], 1);
    EXPECT_NE(inf.err.find("replaced 1 non-finite"), std::string::npos) << inf;

    const Result m = runCli({"matrix", "--nonfinite", "zero", nanPath});
    EXPECT_EQ(m.status, 0) << m;
    EXPECT_NE(m.err.find("replaced 1 non-finite"), std::string::npos) << m;

    // info always counts them (shbake-info(1)).
    const Result info = runCli({"info", "--json", nanPath});
    ASSERT_EQ(info.status, 0) << info;
    EXPECT_EQ(parseJson(info.out)["nonfinite_values"], 1);
}

TEST(BadInput, MaxPixelsIsCheckedBeforeReading) {
    const Result r = runCli({"project", "--max-pixels", "1000", studio()});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(isOneLine(r.err)) << r;
    EXPECT_NE(r.err.find(studio()), std::string::npos) << r;
    EXPECT_NE(r.err.find("--max-pixels"), std::string::npos) << r;
    EXPECT_EQ(r.out, "");
}

TEST(BadInput, UnwritableOutputIsAnError) {
    const std::string dir = tempDir("cli_bad_output");
    fs::create_directories(dir + "/folder");
    for (const std::string& out : {dir + "/no-such-folder/x.json", dir + "/folder"}) {
        const Result r = runCli({"project", studio(), "-o", out});
        EXPECT_EQ(r.status, 1) << r;
        ASSERT_FALSE(lines(r.err).empty()) << r;
        const std::string last = lines(r.err).back();
        EXPECT_NE(last.find("error: " + out + ": "), std::string::npos) << r;
        EXPECT_EQ(r.out, "");
        // An unusable output is found before the probe is read: studio.exr's
        // warnings (negative pixels) would mean the work was done for nothing.
        EXPECT_TRUE(isOneLine(r.err)) << "the output was checked only after projecting\n" << r;
    }
    EXPECT_EQ(listDir(dir), std::set<std::string>{"folder"});
    EXPECT_TRUE(listDir(dir + "/folder").empty());
}

TEST(BadInput, WritingOverTheInputIsRefused) {
    const std::string dir = tempDir("cli_overwrite");
    fs::copy_file(studio(), dir + "/probe.exr");
    ASSERT_EQ(runCli({"project", "-o", dir + "/sh.json", studio()}).status, 0);
    fs::create_symlink("sh.json", dir + "/link.json");
    const std::string probeBytes = readFile(dir + "/probe.exr"), shBytes = readFile(dir + "/sh.json");
    const std::vector<std::vector<std::string>> cases = {
        {"project", dir + "/probe.exr", "-o", dir + "/probe.exr"},
        {"project", dir + "/probe.exr", "-o", dir + "/../" + fs::path(dir).filename().string() + "/probe.exr"},
        {"matrix", dir + "/probe.exr", "-o", dir + "/probe.exr"},
        {"matrix", dir + "/sh.json", "-o", dir + "/sh.json"},
        {"matrix", dir + "/sh.json", "-o", dir + "/link.json"},  // the same file by another name
    };
    for (const auto& args : cases) {
        const Result r = runCli(args);
        EXPECT_EQ(r.status, 1) << args[3] << "\n" << r;
        EXPECT_TRUE(isOneLine(r.err)) << r;
        EXPECT_NE(r.err.find(args[3]), std::string::npos) << r;
        EXPECT_EQ(r.out, "");
    }
    EXPECT_EQ(readFile(dir + "/probe.exr"), probeBytes);
    EXPECT_EQ(readFile(dir + "/sh.json"), shBytes);
    EXPECT_TRUE(fs::is_symlink(dir + "/link.json"));
    EXPECT_EQ(listDir(dir), (std::set<std::string>{"probe.exr", "sh.json", "link.json"}));
}
