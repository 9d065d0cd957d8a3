// End-to-end tests of the shbake binary: each test runs shbake in a child
// process with stdout and stderr captured to files, and checks the exit
// status, both streams and the files it leaves behind. Covers the man pages
// against --help (one option table, STYLE.md), SPEC §2 conventions as seen
// from outside, the output formats, and SPEC §4 bad-input behaviour.
#include <algorithm>
#include <cstring>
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

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenImageIO/imageio.h>

#include "shbake/core/error.h"
#include "fixtures.h"
#include "process.h"
#include "test_util.h"

namespace fs = std::filesystem;
using nlohmann::json;
using shbake::test::samplePath;
namespace fixtures = shbake::fixtures;
using shbake::test::tempDir;

namespace {

// ---------------------------------------------------------------------------
// Running the binary (process.h)

using Result = shbake::test::RunResult;
using shbake::test::readFile;
using shbake::test::RunOptions;
using shbake::test::writeFile;

// Runs `shbake args...`; stdin is /dev/null.
Result runCli(const std::vector<std::string>& args, const RunOptions& options = {}) {
    return shbake::test::runShbake(args, options);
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
    fixtures::writeFloatImage(path, w, h, 3, rgb.data());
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

// The commands, as `shbake --help` lists them under "Subcommands:" (all but
// help); read when the tests are registered, so that a new command gets the
// man page tests below without editing this file.
std::vector<std::string> subcommandsOf(const std::string& help) {
    std::vector<std::string> names;
    bool in = false;
    for (const std::string& line : lines(help)) {
        if (line == "Subcommands:") in = true;
        else if (in && line.rfind("  ", 0) == 0 && line.size() > 2 && line[2] != ' ')
            names.push_back(line.substr(2, line.find(' ', 2) - 2));
        else if (in && (line.empty() || line[0] != ' ')) in = false;
    }
    return names;
}

std::vector<std::string> commands() {
    static const std::vector<std::string> c = [] {
        std::vector<std::string> v;
        for (const std::string& n : subcommandsOf(runCli({"--help"}).out))
            if (n != "help") v.push_back(n);
        return v;
    }();
    return c;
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
                if (a.find_first_not_of(".,;:?!()[]|") == std::string::npos) continue;  // mdoc delimiters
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

// Each option's description in CLI11's help: the text after the option's
// names on its line, or on the next lines when the names are long.
std::map<std::string, std::string> helpDescriptions(const std::string& help) {
    std::map<std::string, std::string> out;
    std::vector<std::string> current;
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
        if (start == 2 && line[start] == '-') {  // a new option: names, type, description
            current.clear();
            const std::string first = line.substr(start, line.find(' ', start) - start);
            std::stringstream names(first);
            for (std::string n; std::getline(names, n, ',');) current.push_back(n);
            const auto gap = line.find("  ", start);
            const std::string rest = gap == std::string::npos ? "" : line.substr(line.find_first_not_of(' ', gap));
            for (const std::string& n : current) out[n] = rest;
        } else {
            for (const std::string& n : current) out[n] += (out[n].empty() ? "" : " ") + line.substr(start);
        }
    }
    return out;
}

// Options of CLI11's help text: the first word of each line of the
// "Options:" block that starts with '-', split at commas.
std::set<std::string> helpOptions(const std::string& help) {
    std::set<std::string> opts;
    for (const auto& [name, description] : helpDescriptions(help)) opts.insert(name);
    return opts;
}

// mdoc text as it reads: macros dropped, `Fl \-x` as --x, `\-` as -.
std::string manText(const std::string& mdoc) {
    std::string out;
    for (const std::string& line : lines(mdoc)) {
        std::string l;
        if (!line.empty() && line[0] == '.') {
            std::istringstream words(line.substr(1));
            bool flag = false;
            for (std::string w; words >> w;) {
                if (isMdocMacro(w)) {
                    flag = w == "Fl";
                    continue;
                }
                l += (l.empty() ? "" : " ") + std::string(flag ? "-" : "") + w;
                flag = false;
            }
        } else {
            l = line;
        }
        out += (out.empty() ? "" : " ") + l;
    }
    return std::regex_replace(out, std::regex(R"(\\-)"), "-");
}

// The items of an mdoc list in `section`: the text of each `.It` whose head
// starts with `head` (e.g. "Fl \\-lmax" or "0"), up to the next `.It` of
// the same list (nested lists stay inside).
std::map<std::string, std::string> manItems(const std::string& section) {
    std::map<std::string, std::string> items;
    std::string key;
    int depth = 0;
    for (const std::string& line : lines(section)) {
        if (line.rfind(".Bl", 0) == 0) ++depth;
        if (line.rfind(".El", 0) == 0) --depth;
        if (depth == 1 && line.rfind(".It ", 0) == 0) {
            key = line.substr(4);
            items[key] = "";
            continue;
        }
        if (!key.empty()) items[key] += line + "\n";
    }
    return items;
}

// The first word of a default: "1%" of "1% (the 2001 paper's figure)".
std::string firstWord(std::string text) {
    const auto start = text.find_first_not_of(' ');
    if (start == std::string::npos) return "";
    text = text.substr(start);
    std::string w = text.substr(0, text.find_first_of(" ;("));
    while (!w.empty() && (w.back() == '.' || w.back() == ',')) w.pop_back();
    return w;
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
    // The options a page documents are the heads of its OPTIONS list.
    std::string heads;
    for (const std::string& line : lines(manSection(page, "OPTIONS")))
        if (line.rfind(".It ", 0) == 0) heads += line + "\n";
    const std::set<std::string> fromMan = manFlags(heads);
    EXPECT_EQ(fromMan, fromHelp) << manPath(cmd) << " OPTIONS: " << joined(fromMan) << "\nhelp: " << joined(fromHelp);
}

// A flag mentioned anywhere in a page exists: in the command itself or among
// the global options (shbake(1) may mention any command's options).
TEST_P(ManPage, EveryFlagMentionedExists) {
    const std::string cmd = GetParam();
    std::set<std::string> known = helpOptions(runCli({"--help"}).out);
    for (const std::string& c : commands())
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

// Every default the help prints (from the code's constants) is the default
// the man page states for that option: the first word of each must agree
// ("Default: 1%" and "Default: 1% (the 2001 paper's figure ...)").
TEST_P(ManPage, DefaultsAreTheCodes) {
    const std::string cmd = GetParam();
    std::vector<std::string> args;
    if (!cmd.empty()) args.push_back(cmd);
    args.push_back("--help");
    const std::map<std::string, std::string> help = helpDescriptions(runCli(args).out);
    const std::map<std::string, std::string> items = manItems(manSection(readFile(manPath(cmd)), "OPTIONS"));
    int compared = 0;
    for (const auto& [head, body] : items) {
        const std::set<std::string> flags = manFlags("." + std::string("It ") + head);
        for (const std::string& flag : flags) {
            const auto h = help.find(flag);
            if (h == help.end()) continue;
            const auto at = h->second.find("Default: ");
            if (at == std::string::npos) continue;
            const std::string fromHelp = firstWord(h->second.substr(at + 9));
            const std::string text = manText(body);
            const auto mat = text.find("Default:");
            ASSERT_NE(mat, std::string::npos) << manPath(cmd) << ": " << flag << " has no Default:, --help says " << fromHelp;
            EXPECT_EQ(firstWord(text.substr(mat + 8)), fromHelp) << manPath(cmd) << ": " << flag << "\nman: " << text << "\nhelp: " << h->second;
            ++compared;
        }
    }
    if (!cmd.empty()) {
        EXPECT_GE(compared, 1) << "no default compared for " << cmd;
    }
}

// EXIT STATUS against the code: the page lists 0, 1, 2, and 3 exactly when
// the command has a quality gate (--max-error or --tolerance), and each case
// below exits with the status under whose item the page names it.
struct ExitCase {
    std::string command;
    std::vector<std::string> args;
    int status;
    std::string phrase;  // in the page's item for `status` (manText)
};

TEST(ManPages, ExitStatusIsTheCodes) {
    const std::string dir = tempDir("cli_exit_status");
    const std::string studioPath = samplePath("studio.exr"), mesh = samplePath("suzanne-draco.glb");
    const std::string missing = dir + "/missing.exr";
    const std::vector<ExitCase> cases = {
        {"project", {studioPath, "--max-error", "two"}, 2, "bad option value"},
        {"project", {missing}, 1, "missing"},
        {"project", {dir + "/x.json"}, 2, "an SH coefficient file as probe"},
        {"project", {studioPath, "--preset", "threejs", "--format", "json"}, 2, "--preset with --format"},
        {"project", {studioPath, "--rotate", "1,2,3", "--rotate-y", "4"}, 2, "--rotate with --rotate-y"},
        {"matrix", {studioPath, "--preset", "threejs", "--format", "json"}, 2, "--preset with --format"},
        {"matrix", {missing}, 1, "missing"},
        {"irradiance", {studioPath, "--size", "3x", "-o", dir + "/e.exr"}, 2, "a malformed --size"},
        {"irradiance", {studioPath, "--output-layout", "hcross", "--size", "10x10", "-o", dir + "/e.exr"}, 2,
         "an output size that does not fit the output layout"},
        {"irradiance", {studioPath}, 2, "no -o"},
        {"irradiance", {missing, "-o", dir + "/e.exr"}, 1, "missing"},
        {"info", {studioPath, "--faces", "a,b,c,d,e,f"}, 2, "not exactly one of file and --faces"},
        {"info", {missing}, 1, "missing"},
        {"prt", {mesh, "-o", dir + "/out.obj"}, 2, "an output that does not end in .glb or .gltf"},
        {"prt", {dir + "/missing.glb", "-o", dir + "/out.glb"}, 1, "missing"},
        {"report", {studioPath, "--rotate", "1,2,3", "--rotate-y", "4"}, 2, "--rotate with --rotate-y"},
        {"report", {studioPath, "--windows", "bogus"}, 2, "a malformed window"},
        {"report", {missing}, 1, "missing"},
    };
    std::set<std::string> covered;
    for (const ExitCase& c : cases) {
        std::vector<std::string> args{c.command};
        args.insert(args.end(), c.args.begin(), c.args.end());
        const Result r = runCli(args);
        EXPECT_EQ(r.status, c.status) << r;
        const std::map<std::string, std::string> items = manItems(manSection(readFile(manPath(c.command)), "EXIT STATUS"));
        const auto item = items.find(std::to_string(c.status));
        ASSERT_NE(item, items.end()) << manPath(c.command) << " has no item " << c.status;
        EXPECT_NE(manText(item->second).find(c.phrase), std::string::npos)
            << manPath(c.command) << " EXIT STATUS " << c.status << " does not say '" << c.phrase << "':\n" << manText(item->second);
        covered.insert(c.command);
    }
    for (const std::string& cmd : commands()) {
        const std::string help = runCli({cmd, "--help"}).out;
        const bool gate = help.find("--max-error") != std::string::npos || help.find("  --tolerance") != std::string::npos;
        std::set<std::string> codes;
        for (const auto& [head, body] : manItems(manSection(readFile(manPath(cmd)), "EXIT STATUS"))) codes.insert(head);
        std::set<std::string> expected{"0", "1", "2"};
        if (gate) expected.insert("3");
        EXPECT_EQ(codes, expected) << manPath(cmd) << " EXIT STATUS lists " << joined(codes);
    }
    for (const char* cmd : {"project", "matrix", "irradiance", "info", "prt", "report"}) EXPECT_TRUE(covered.count(cmd)) << cmd;
}

std::vector<std::string> manPageParams() {
    std::vector<std::string> p{""};  // shbake(1) itself
    for (const std::string& c : commands()) p.push_back(c);
    return p;
}

INSTANTIATE_TEST_SUITE_P(Commands, ManPage, ::testing::ValuesIn(manPageParams()),
                         [](const auto& info) { return info.param.empty() ? std::string("shbake") : info.param; });

// The commands in shbake(1)'s DESCRIPTION are those of `shbake --help`, and
// each has its page.
TEST(ManPages, ShbakeListsEveryCommand) {
    const Result help = runCli({"--help"});
    ASSERT_EQ(help.status, 0) << help;
    const std::vector<std::string> listed = subcommandsOf(help.out);
    const std::set<std::string> fromHelp(listed.begin(), listed.end());
    ASSERT_TRUE(fromHelp.count("project") && fromHelp.count("help")) << help.out;
    std::set<std::string> fromMan;
    std::smatch m;
    const std::string desc = manSection(readFile(manPath("")), "DESCRIPTION");
    for (const std::string& line : lines(desc))
        if (std::regex_match(line, m, std::regex(R"(\.It Cm ([a-z-]+).*)"))) fromMan.insert(m[1]);
    EXPECT_EQ(fromMan, fromHelp) << "man: " << joined(fromMan) << "\nhelp: " << joined(fromHelp);
    for (const std::string& c : fromHelp)
        if (c != "help") {
            EXPECT_TRUE(fs::exists(manPath(c))) << manPath(c);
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
                      std::vector<std::string>{"matrix", "--lmax", "3", studio()},  // the 4x4 form holds bands 0..2 only
                      std::vector<std::string>{"project", "--lmax", "65", studio()},
                      std::vector<std::string>{"project", "--lmax", "-1", studio()},
                      std::vector<std::string>{"project", "--lmax", "two", studio()},
                      std::vector<std::string>{"project", "--lmax", "2.5", studio()},
                      std::vector<std::string>{"project", "--format", "yaml", studio()},
                      std::vector<std::string>{"project", "--nonfinite", "ignore", studio()},
                      std::vector<std::string>{"project", "--max-pixels", "0", studio()},
                      std::vector<std::string>{"--threads", "-1", "project", studio()},
                      std::vector<std::string>{"project"}, std::vector<std::string>{"info"},
                      std::vector<std::string>{"help", "frobnicate"},
                      std::vector<std::string>{"project", "--rotate", "1,2,3", "--rotate-y", "4", studio()},
                      std::vector<std::string>{"project", "--rotate", "1,2", studio()},
                      std::vector<std::string>{"project", "--window", "gauss", studio()},
                      std::vector<std::string>{"project", "--preset", "godot", studio()},
                      std::vector<std::string>{"project", "--preset", "threejs", "--format", "json", studio()},
                      std::vector<std::string>{"project", "/nonexistent-shbake-test/sh.json"},  // not a probe
                      std::vector<std::string>{"project", "--faces", "a.exr,b.exr", studio()},
                      std::vector<std::string>{"project", "--faces", "/nonexistent-shbake-test/{face}.exr", studio()},
                      std::vector<std::string>{"project", "--layout", "sphere", studio()},
                      std::vector<std::string>{"irradiance", studio()},  // -o is required
                      std::vector<std::string>{"irradiance", "--size", "big", "-o", "/nonexistent-shbake-test/e.exr", studio()},
                      std::vector<std::string>{"irradiance", "--method", "exact", "--window", "hann", "-o",
                                               "/nonexistent-shbake-test/e.exr", studio()},
                      std::vector<std::string>{"prt", samplePath("suzanne-draco.glb")},  // -o is required
                      std::vector<std::string>{"prt", "-o", "/nonexistent-shbake-test/x.obj", samplePath("suzanne-draco.glb")}));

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
    // The recorded rotation is Ry(90°) (rows act on column vectors): +X -> -Z.
    EXPECT_EQ(j["rotation"]["matrix"], json::parse("[[0, 0, 1], [0, 1, 0], [-1, 0, 0]]")) << j["rotation"];
    check(j["coefficients"], {{{2, 0}, -l1}, {{1, 1}, l1}, {{3, 2}, l1}}, "--rotate-y 90");

    // --rotate-y DEG is --rotate DEG,0,0, to the bit.
    const Result yaw = runCli({"project", probe, "--rotate", "90,0,0"});
    ASSERT_EQ(yaw.status, 0) << yaw;
    EXPECT_EQ(yaw.out, rot.out);
    // Pitch 90 (about +X) turns +Y toward +Z: G = 1 + y becomes 1 + z,
    // B = 1 + z becomes 1 − y.
    const Result pitch = runCli({"project", probe, "--rotate", "0,90,0"});
    ASSERT_EQ(pitch.status, 0) << pitch;
    check(parseJson(pitch.out)["coefficients"], {{{3, 0}, l1}, {{2, 1}, l1}, {{1, 2}, -l1}}, "--rotate 0,90,0");
    // Roll 90 (about +Z) turns +X toward +Y: R = 1 + x becomes 1 + y,
    // G = 1 + y becomes 1 − x.
    const Result roll = runCli({"project", probe, "--rotate", "0,0,90"});
    ASSERT_EQ(roll.status, 0) << roll;
    check(parseJson(roll.out)["coefficients"], {{{1, 0}, l1}, {{3, 1}, -l1}, {{2, 2}, l1}}, "--rotate 0,0,90");
    // Yaw first, then pitch: +X -> -Z -> +Y, so R = 1 + x becomes 1 + y.
    // (Pitch first would give 1 − z.) G: +Y stays under yaw, then -> +Z.
    // B: +Z -> +X under yaw, stays under pitch.
    const Result both = runCli({"project", probe, "--rotate", "90,90,0"});
    ASSERT_EQ(both.status, 0) << both;
    check(parseJson(both.out)["coefficients"], {{{1, 0}, l1}, {{2, 1}, l1}, {{3, 2}, l1}}, "--rotate 90,90,0");
}

// The spellings of shbake-project(1)'s SYNOPSIS: --rotate YAW,PITCH,ROLL is
// one argument, wherever it stands (the other tests put it last).
TEST(Project, RotateTakesOneCommaSeparatedArgument) {
    const Result last = runCli({"project", "-q", studio(), "--rotate", "10,20,30"});
    ASSERT_EQ(last.status, 0) << last;
    for (const auto& args : {std::vector<std::string>{"project", "-q", "--rotate", "10,20,30", studio()},
                             std::vector<std::string>{"project", "-q", "--rotate=10,20,30", studio()}}) {
        const Result r = runCli(args);
        EXPECT_EQ(r.status, 0) << args[2] << " " << args[3] << "\n" << r;
        if (r.status == 0) {
            EXPECT_EQ(r.out, last.out);
        }
    }
}

// The windows of shbake-project(1): L'_lm = w_l L_lm.
TEST(Project, WindowsFollowTheManPage) {
    const json& raw = studioJson();
    auto checkWeights = [&](const json& j, const std::function<double(int)>& w, double tol, const std::string& what) {
        for (int l = 0; l <= 2; ++l)
            for (int m = -l; m <= l; ++m)
                for (int ch = 0; ch < 3; ++ch) {
                    const double want = w(l) * raw["coefficients"][l * (l + 1) + m][ch].get<double>();
                    EXPECT_NEAR(j["coefficients"][l * (l + 1) + m][ch].get<double>(), want, tol * std::abs(want))
                        << what << " l " << l << " m " << m << " ch " << ch;
                }
    };
    const Result hann = runCli({"project", "--window", "hann", studio()});
    ASSERT_EQ(hann.status, 0) << hann;
    const json h = parseJson(hann.out);
    EXPECT_EQ(h["window"], "hann");
    // The same closed form evaluated twice: round-off only.
    checkWeights(h, [](int l) { return (1 + std::cos(std::numbers::pi * l / 3)) / 2; }, 1e-13, "hann");

    const Result lanczos = runCli({"project", "--window", "lanczos", studio()});
    ASSERT_EQ(lanczos.status, 0) << lanczos;
    checkWeights(parseJson(lanczos.out), [](int l) {
        const double x = std::numbers::pi * l / 3;
        return l == 0 ? 1.0 : std::sin(x) / x;
    }, 1e-13, "lanczos");

    // studio.exr's nine coefficients ring (their minimum irradiance is
    // negative): auto picks the Sloan window with the smallest λ that makes
    // E ≥ 0, and names it.
    ASSERT_LT(raw["min_irradiance"]["value"].get<double>(), 0);
    const Result autoW = runCli({"project", "--window", "auto", studio()});
    ASSERT_EQ(autoW.status, 0) << autoW;
    const json a = parseJson(autoW.out);
    const std::string name = a["window"];
    ASSERT_EQ(name.rfind("sloan=", 0), 0u) << name;
    const double lambda = std::stod(name.substr(6));
    EXPECT_GT(lambda, 0);
    EXPECT_GE(a["min_irradiance"]["value"].get<double>(), 0);
    EXPECT_EQ(autoW.err.find("min reconstructed irradiance"), std::string::npos) << "no ringing left to warn about\n" << autoW;
    // λ is printed with 6 significant digits: w_l from it is within ~1e-6.
    checkWeights(a, [&](int l) { return 1 / (1 + lambda * l * l * (l + 1) * (l + 1)); }, 1e-5, "auto");
    // And λ is the smallest such: a tenth of it leaves the ringing.
    const Result weaker = runCli({"project", "--window", "sloan=" + std::to_string(lambda / 10), studio()});
    ASSERT_EQ(weaker.status, 0) << weaker;
    EXPECT_LT(parseJson(weaker.out)["min_irradiance"]["value"].get<double>(), 0);

    // Without a window, the warning points at the remedy that works.
    const Result none = runCli({"project", studio()});
    bool hint = false;
    for (const std::string& line : lines(none.err))
        hint |= line.find("min reconstructed irradiance") != std::string::npos &&
                line.find("--window auto removes the ringing") != std::string::npos;
    EXPECT_TRUE(hint) << "studio.exr's ringing is removable (--window auto just did), but stderr says:\n" << none.err;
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

// Turning an SH file is turning the probe it came from.
TEST(Matrix, RotatingAnShFileEqualsRotatingTheProbe) {
    const std::string dir = tempDir("cli_matrix_rotate");
    ASSERT_EQ(runCli({"project", "-o", dir + "/sh.json", studio()}).status, 0);
    const Result fromSh = runCli({"matrix", dir + "/sh.json", "--rotate", "30,40,50"});
    const Result fromProbe = runCli({"matrix", studio(), "--rotate", "30,40,50"});
    ASSERT_EQ(fromSh.status, 0) << fromSh;
    ASSERT_EQ(fromProbe.status, 0) << fromProbe;
    const json a = parseJson(fromSh.out), b = parseJson(fromProbe.out);
    // One SH rotation or two composed (the probe's frame, then R):
    // round-off of ~1e-15 per entry (rotation.h), on entries of order 5.
    for (const char* ch : {"R", "G", "B"})
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c)
                EXPECT_NEAR(a["matrices"][ch][r][c].get<double>(), b["matrices"][ch][r][c].get<double>(), 1e-12)
                    << ch << " M[" << r << "][" << c << "]";
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(a["rotation"]["matrix"][r][c].get<double>(), b["rotation"]["matrix"][r][c].get<double>(), 1e-15);
    // And the rotation is not a no-op.
    EXPECT_NE(a["matrices"], parseJson(runCli({"matrix", studio()}).out)["matrices"]);
}

// PROBE (here an SH file) and --faces together is a usage error, found
// before anything is written.
TEST(Matrix, ShFileWithFacesIsAUsageErrorAndWritesNothing) {
    const std::string dir = tempDir("cli_matrix_faces");
    ASSERT_EQ(runCli({"project", "-o", dir + "/sh.json", studio()}).status, 0);
    const Result r = runCli({"matrix", dir + "/sh.json", "--faces", dir + "/cube_{face}.exr", "-o", dir + "/m.json"});
    EXPECT_EQ(r.status, 2) << r;
    EXPECT_TRUE(isOneLine(r.err)) << r;
    EXPECT_EQ(listDir(dir), std::set<std::string>{"sh.json"}) << "the output was written before the usage error";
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
// presets (shbake-project(1) PRESETS)

namespace {
// Numbers of a text, in order (C-style literals with an f suffix included).
std::vector<double> numbersIn(const std::string& text) {
    std::vector<double> v;
    const std::regex number(R"([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)");
    for (auto it = std::sregex_iterator(text.begin(), text.end(), number); it != std::sregex_iterator(); ++it)
        v.push_back(std::stod(it->str()));
    return v;
}

// Â_l k_i / π for i = 0..8 (the Filament pre-scaling).
double filamentScale(int i) {
    const double pi = std::numbers::pi;
    const double k[9] = {0.5 / std::sqrt(pi),         std::sqrt(3 / (4 * pi)),     std::sqrt(3 / (4 * pi)),
                         std::sqrt(3 / (4 * pi)),     std::sqrt(15 / (4 * pi)),    std::sqrt(15 / (4 * pi)),
                         std::sqrt(5 / (16 * pi)),    std::sqrt(15 / (4 * pi)),    std::sqrt(15 / (16 * pi))};
    const double a = i == 0 ? pi : i < 4 ? 2 * pi / 3 : pi / 4;
    return a * k[i] / pi;
}
}  // namespace

TEST(Presets, ThreejsIsTheCoefficientsAsTheyAre) {
    const Result r = runCli({"project", "--preset", "threejs", studio()});
    ASSERT_EQ(r.status, 0) << r;
    const json a = parseJson(r.out)["object"]["sh"];  // plain JSON: three's Object format
    ASSERT_EQ(a.size(), 27u);
    for (int i = 0; i < 9; ++i)
        for (int ch = 0; ch < 3; ++ch)
            EXPECT_DOUBLE_EQ(a[i * 3 + ch].get<double>(), studioJson()["coefficients"][i][ch].get<double>()) << i << " " << ch;
}

TEST(Presets, FilamentCmgenUnityPrefilterFollowTheMapping) {
    const json& L = studioJson()["coefficients"];
    auto run = [](const std::string& preset) {
        const Result r = runCli({"project", "-q", "--preset", preset, studio()});
        EXPECT_EQ(r.status, 0) << r;
        return r.out;
    };
    // filament: F_i = (Â_l/π) k_i L_i, no flips; 9 significant digits,
    // one "{ r, g, b }," line per coefficient.
    std::vector<double> fil;
    {
        std::smatch m;
        const std::regex triple(R"(\{ *([-0-9.e+]+)f, *([-0-9.e+]+)f, *([-0-9.e+]+)f *\})");
        for (const std::string& line : lines(run("filament")))
            if (std::regex_search(line, m, triple))
                for (int k = 1; k <= 3; ++k) fil.push_back(std::stod(m[k]));
    }
    ASSERT_EQ(fil.size(), 27u);
    for (int i = 0; i < 9; ++i)
        for (int ch = 0; ch < 3; ++ch) {
            const double want = filamentScale(i) * L[i][ch].get<double>();
            EXPECT_NEAR(fil[i * 3 + ch], want, 1e-8 * std::abs(want)) << "filament " << i << " " << ch;  // %.9g
        }
    // The man page's rounded factors.
    const double printed[9] = {0.282095, 0.325735, 0.325735, 0.325735, 0.273137, 0.273137, 0.078848, 0.273137, 0.136569};
    for (int i = 0; i < 9; ++i) EXPECT_NEAR(filamentScale(i), printed[i], 5e-7) << i;

    // cmgen: the same numbers, nine "(r, g, b); // ..." lines first, 15 decimals.
    const auto cm = lines(run("cmgen"));
    ASSERT_GE(cm.size(), 10u);
    for (int i = 0; i < 9; ++i) {
        ASSERT_EQ(cm[i].rfind("(", 0), 0u) << cm[i];
        const std::vector<double> v = numbersIn(cm[i].substr(0, cm[i].find(')')));
        ASSERT_EQ(v.size(), 3u) << cm[i];
        for (int ch = 0; ch < 3; ++ch) {
            const double want = filamentScale(i) * L[i][ch].get<double>();
            EXPECT_NEAR(v[ch], want, 1e-14 + 1e-13 * std::abs(want)) << cm[i];  // %18.15f
        }
    }
    EXPECT_EQ(cm[9].rfind("//", 0), 0u) << "the provenance comment follows the nine lines";

    // unity: U[c][i] = σ_i F_i[c], σ = −1 for i = 3, 4, 7.
    std::map<std::pair<int, int>, double> U;
    {
        std::smatch m;
        const std::regex entry(R"(sh\[([0-2]), ([0-8])\] = ([-0-9.e+]+)f)");
        for (const std::string& line : lines(run("unity")))
            for (auto it = std::sregex_iterator(line.begin(), line.end(), entry); it != std::sregex_iterator(); ++it)
                U[{std::stoi((*it)[1]), std::stoi((*it)[2])}] = std::stod((*it)[3]);
    }
    ASSERT_EQ(U.size(), 27u);
    for (int i = 0; i < 9; ++i)
        for (int ch = 0; ch < 3; ++ch) {
            const double sigma = (i == 3 || i == 4 || i == 7) ? -1 : 1;
            const std::pair<int, int> key{ch, i};
            EXPECT_EQ(U[key], sigma * fil[i * 3 + ch]) << "unity sh[" << ch << ", " << i << "]";  // same digits
        }

    // prefilter: P_i = σ_i L_i, σ = −1 for i = 2, 5, 7; "%9.6f".
    std::vector<double> P;
    for (const std::string& line : lines(run("prefilter")))
        if (line.rfind("L_{", 0) == 0) {
            const std::vector<double> v = numbersIn(line.substr(line.find('}') + 1));
            ASSERT_EQ(v.size(), 3u) << line;
            P.insert(P.end(), v.begin(), v.end());
        }
    ASSERT_EQ(P.size(), 27u);
    for (int i = 0; i < 9; ++i)
        for (int ch = 0; ch < 3; ++ch) {
            const double sigma = (i == 2 || i == 5 || i == 7) ? -1 : 1;
            EXPECT_NEAR(P[i * 3 + ch], sigma * L[i][ch].get<double>(), 5e-7) << "prefilter " << i << " " << ch;  // 6 decimals
        }
}

TEST(Presets, MatrixPresetIsProjectPresetAndLmaxBelowTwoIsRefused) {
    const Result a = runCli({"project", "-q", "--preset", "unity", studio()});
    const Result b = runCli({"matrix", "-q", "--preset", "unity", studio()});
    ASSERT_EQ(a.status, 0) << a;
    EXPECT_EQ(b.out, a.out);
    const Result low = runCli({"project", "-q", "--lmax", "1", "--preset", "threejs", studio()});
    EXPECT_EQ(low.status, 1) << low;
    EXPECT_TRUE(isOneLine(low.err)) << low;
    EXPECT_EQ(low.out, "");
}

// ===========================================================================
// irradiance

namespace {
struct Image {
    int width = 0, height = 0, channels = 0;
    std::vector<float> pixels;
    std::map<std::string, std::string> attributes;
};

Image readImage(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) throw std::runtime_error("cannot read " + path);
    const OIIO::ImageSpec& spec = in->spec();
    Image im{spec.width, spec.height, spec.nchannels, std::vector<float>(std::size_t(spec.width) * spec.height * spec.nchannels), {}};
    for (const auto& a : spec.extra_attribs) im.attributes[a.name().string()] = a.get_string();
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeFloat, im.pixels.data())) throw std::runtime_error("cannot read " + path);
    return im;
}

std::string constantProbe(const std::string& dir, float value) {
    const std::string path = dir + "/constant.exr";
    writeExr(path, 256, 128, std::vector<float>(256 * 128 * 3, value));
    return path;
}
}  // namespace

// A constant environment L = 1 has E(n) = π for every normal (SPEC §4's
// first closed form).
TEST(Irradiance, ConstantEnvironmentGivesPi) {
    const std::string dir = tempDir("cli_irradiance_constant");
    const std::string probe = constantProbe(dir, 1.0f);
    const Result sh = runCli({"irradiance", "-o", dir + "/sh.exr", probe});
    ASSERT_EQ(sh.status, 0) << sh;
    EXPECT_EQ(sh.out, "");
    Image a = readImage(dir + "/sh.exr");
    EXPECT_EQ(a.width, 128);
    EXPECT_EQ(a.height, 64);
    // L00 is exact for a constant (solid angles sum to 4π), but Y_20 is
    // sampled at row centres (midpoint rule in θ), so the constant's L_20
    // is ~0.05 Δθ² ≈ 3e-5 of L00 at H = 128 instead of 0: 1e-4 relative.
    for (float v : a.pixels) ASSERT_NEAR(v, std::numbers::pi, 1e-4 * std::numbers::pi);
    EXPECT_EQ(a.attributes["shbake:method"], "sh");
    EXPECT_EQ(a.attributes["shbake:layout"], "latlong");
    EXPECT_EQ(a.attributes["shbake:lmax"], "2");
    EXPECT_EQ(a.attributes["shbake:source"], probe);
    EXPECT_EQ(a.attributes["shbake:quantity"].rfind("irradiance", 0), 0u) << a.attributes["shbake:quantity"];

    const Result exact = runCli({"irradiance", "--method", "exact", "--size", "32", "-o", dir + "/exact.exr", probe});
    ASSERT_EQ(exact.status, 0) << exact;
    Image b = readImage(dir + "/exact.exr");
    EXPECT_EQ(b.width, 32);
    EXPECT_EQ(b.height, 16);
    EXPECT_EQ(b.attributes["shbake:method"], "exact");
    // Texels straddling the horizon are clamped whole (irradiance.h): on a
    // 64x32 probe they add up to a few 1e-3 of E; 1% bounds it.
    for (float v : b.pixels) ASSERT_NEAR(v, std::numbers::pi, 0.01 * std::numbers::pi);

    // E/π of a white Lambertian surface is 1, and 1.0 is 255 in sRGB.
    const Result png = runCli({"irradiance", "--quantity", "radiance", "-o", dir + "/look.png", probe});
    ASSERT_EQ(png.status, 0) << png;
    const Image c = readImage(dir + "/look.png");
    ASSERT_EQ(c.channels, 3);
    for (float v : c.pixels) ASSERT_EQ(v, 1.0f);

    // A cube cross: face texels hold π, the padding 0.
    const Result cross = runCli({"irradiance", "--output-layout", "hcross", "--size", "8", "-o", dir + "/cross.exr", probe});
    ASSERT_EQ(cross.status, 0) << cross;
    const Image d = readImage(dir + "/cross.exr");
    ASSERT_EQ(d.width, 32);
    ASSERT_EQ(d.height, 24);
    auto at = [&](int x, int y) { return d.pixels[(std::size_t(y) * d.width + x) * 3]; };
    EXPECT_EQ(at(0, 0), 0.0f);                                       // above -X: padding
    EXPECT_NEAR(at(12, 12), std::numbers::pi, 1e-4 * std::numbers::pi);  // +Z, the centre face
    EXPECT_NEAR(at(12, 2), std::numbers::pi, 1e-4 * std::numbers::pi);   // +Y, above it
    EXPECT_EQ(listDir(dir), (std::set<std::string>{"constant.exr", "sh.exr", "exact.exr", "look.png", "cross.exr"}));
}

// ===========================================================================
// prt

namespace {
// Float components of accessor `index` of a .gltf whose buffers are data URIs.
std::vector<std::vector<float>> floatAccessor(const json& g, int index) {
    const json& a = g["accessors"][index];
    if (a["componentType"] != 5126) throw std::runtime_error("not a FLOAT accessor");
    const int n = a["type"] == "VEC4" ? 4 : a["type"] == "VEC3" ? 3 : a["type"] == "VEC2" ? 2 : 1;
    const json& view = g["bufferViews"][a["bufferView"].get<int>()];
    const std::string uri = g["buffers"][view["buffer"].get<int>()]["uri"];
    const std::string bytes = fixtures::base64Decode(uri.substr(uri.find(',') + 1));
    const std::size_t start = view.value("byteOffset", 0) + a.value("byteOffset", 0);
    const std::size_t stride = view.value("byteStride", 4 * n);
    std::vector<std::vector<float>> v(a["count"].get<std::size_t>(), std::vector<float>(n));
    for (std::size_t i = 0; i < v.size(); ++i) {
        if (start + i * stride + 4 * n > bytes.size()) throw std::runtime_error("accessor past its buffer");
        std::memcpy(v[i].data(), bytes.data() + start + i * stride, 4 * n);
    }
    return v;
}
}  // namespace

// Unshadowed transfer is the closed form (1/π) Â_l Y_i(n) (shbake-prt(1)):
// T_0 = Y_00 = 0.282095 and (T_1, T_2, T_3) = (2/3) 0.488603 (y, z, x).
TEST(Prt, UnshadowedTransferIsTheClosedForm) {
    const std::string dir = tempDir("cli_prt");
    const Result r = runCli({"prt", "--transfer", "unshadowed", samplePath("suzanne-draco.glb"), "-o", dir + "/out.gltf"});
    ASSERT_EQ(r.status, 0) << r;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(listDir(dir), std::set<std::string>{"out.gltf"});  // buffers embedded, no temporary left
    const json g = json::parse(readFile(dir + "/out.gltf"));
    const json& x = g["asset"]["extras"]["shbake"];
    EXPECT_EQ(x["schema"], "shbake-prt/1");
    EXPECT_EQ(x["mode"], "unshadowed");
    EXPECT_EQ(x["lmax"], 4);
    EXPECT_EQ(x["includesOneOverPi"], true);
    EXPECT_EQ(x["includesAlbedo"], false);
    EXPECT_EQ(x["phase"], "no Condon-Shortley phase");
    // Draco is decoded and the extension dropped.
    EXPECT_FALSE(g.contains("extensionsRequired") && g["extensionsRequired"].dump().find("draco") != std::string::npos) << g["extensionsRequired"];
    const json& attrs = g["meshes"][0]["primitives"][0]["attributes"];
    // ⌈25/4⌉ = 7 VEC4 attributes for one (mono) channel.
    for (int k = 0; k < 7; ++k) EXPECT_TRUE(attrs.contains("_PRT_" + std::to_string(k))) << attrs;
    EXPECT_FALSE(attrs.contains("_PRT_7")) << attrs;
    const auto t0 = floatAccessor(g, attrs["_PRT_0"]);
    const auto normals = floatAccessor(g, attrs["NORMAL"]);
    ASSERT_EQ(t0.size(), 7503u);  // samples/README.md
    ASSERT_EQ(normals.size(), t0.size());
    const double y00 = 0.5 / std::sqrt(std::numbers::pi), k1 = (2.0 / 3) * std::sqrt(3 / (4 * std::numbers::pi));
    for (std::size_t v = 0; v < t0.size(); ++v) {
        const double n[3] = {normals[v][0], normals[v][1], normals[v][2]};
        const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        // float32 attributes: 1e-6; the node has no transform, so the
        // world normal is the stored one, normalised.
        ASSERT_NEAR(t0[v][0], y00, 1e-6) << "vertex " << v;
        ASSERT_NEAR(t0[v][1], k1 * n[1] / len, 1e-5) << "vertex " << v;
        ASSERT_NEAR(t0[v][2], k1 * n[2] / len, 1e-5) << "vertex " << v;
        ASSERT_NEAR(t0[v][3], k1 * n[0] / len, 1e-5) << "vertex " << v;
    }
}

TEST(Prt, ShadowedTransferDoesNotDependOnThreads) {
    const std::string dir = tempDir("cli_prt_threads");
    const std::string mesh = samplePath("suzanne-draco.glb");
    const Result one = runCli({"--threads", "1", "prt", "--rays", "32", mesh, "-o", dir + "/one.glb"});
    const Result many = runCli({"--threads", "6", "prt", "--rays", "32", mesh, "-o", dir + "/many.glb"});
    ASSERT_EQ(one.status, 0) << one;
    ASSERT_EQ(many.status, 0) << many;
    EXPECT_EQ(readFile(dir + "/one.glb"), readFile(dir + "/many.glb"));  // bit-identical (SPEC §4)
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

// ctest runs each test in its own process, several at once: folders shared
// by the tests of one suite are per process.
std::string perProcess(const std::string& name) { return name + "-" + std::to_string(::getpid()); }

std::string badDir() { return std::string(SHBAKE_TEST_TMP) + "/" + perProcess("cli_bad_inputs"); }

// A one-triangle glTF with its buffer in a data URI; `edit` spoils it.
std::string triangleGltf(const std::function<void(json&)>& edit) {
    const float xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const std::string data(reinterpret_cast<const char*>(xyz), sizeof xyz);
    json j = json::parse(R"({"asset": {"version": "2.0"},
        "buffers": [{"byteLength": 36}], "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0, "name": "triangle"}], "scenes": [{"nodes": [0]}], "scene": 0})");
    j["buffers"][0]["uri"] = "data:application/octet-stream;base64," + fixtures::base64(data);
    edit(j);
    return j.dump();
}

// A white dielectric (glTF's default material is metallic, with no diffuse
// colour): evaluate renders it lit and warns about nothing.
void addWhiteMaterial(json& g) {
    g["materials"] = json::array({{{"pbrMetallicRoughness", {{"metallicFactor", 0}}}}});
    g["meshes"][0]["primitives"][0]["material"] = 0;
}

// The corpus, written once per process.
void writeBadInputs() {
    static bool done = false;
    if (done) return;
    // Not tempDir(): the corpus is shared by the tests of this process.
    const std::string dir = badDir();
    fs::remove_all(dir);
    fs::create_directories(dir);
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

    const std::string glb = readFile(samplePath("suzanne-draco.glb"));
    if (glb.size() < 5000) throw std::runtime_error("suzanne-draco.glb is too small");
    writeFile(dir + "/truncated-100.glb", glb.substr(0, 100));
    writeFile(dir + "/truncated-5000.glb", glb.substr(0, 5000));
    writeFile(dir + "/text.glb", "This is a text file, not a binary glTF.\n");
    writeFile(dir + "/good.gltf", triangleGltf(addWhiteMaterial));
    writeFile(dir + "/escaping-uri.gltf", triangleGltf([](json& g) { g["buffers"][0]["uri"] = "../outside.bin"; }));
    writeFile(dir + "/bad-accessor-index.gltf",
              triangleGltf([](json& g) { g["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 5; }));
    writeFile(dir + "/accessor-past-buffer.gltf", triangleGltf([](json& g) { g["accessors"][0]["count"] = 30; }));
    writeFile(dir + "/missing-buffer.gltf", triangleGltf([](json& g) { g["buffers"][0]["uri"] = "missing.bin"; }));
    writeFile(dir + "/not-json.gltf", "{\"asset\": {\"version\": \"2.0\"");
    done = true;
}

// How each command reads a bad file (the file is the input under test; the
// other inputs are good). `out` is a fresh, empty folder.
std::vector<std::string> badArgs(const std::string& variant, const std::string& input, const std::string& out) {
    const std::string good = badDir() + "/good.gltf";
    if (variant == "project") return {"project", input};
    if (variant == "project_o") return {"project", input, "-o", out + "/out.json"};
    if (variant == "matrix") return {"matrix", input};
    if (variant == "matrix_o") return {"matrix", input, "-o", out + "/out.glsl"};
    if (variant == "irradiance_o") return {"irradiance", input, "-o", out + "/out.exr"};
    if (variant == "info") return {"info", input};
    if (variant == "report") return {"report", "--lmax-max", "2", "--windows", "none", input};
    if (variant == "report_json") return {"report", "--lmax-max", "2", "--windows", "none", "--json", input};
    if (variant == "evaluate_light") return {"evaluate", good, "--light", input, "--size", "16x16", "-o", out + "/out.png"};
    if (variant == "evaluate_mesh") return {"evaluate", input, "--light", studio(), "--size", "16x16", "-o", out + "/out.png"};
    if (variant == "prt_o") return {"prt", input, "-o", out + "/out.glb"};
    throw std::logic_error("unknown variant " + variant);
}

using BadCase = std::tuple<std::string, std::string>;  // file, variant of badArgs

std::vector<BadCase> badCases() {
    // Every command that reads that kind of file, with and without an output file.
    const std::vector<std::string> probe = {"project", "project_o", "matrix", "matrix_o", "irradiance_o",
                                            "info",    "report",    "report_json", "evaluate_light"};
    const std::vector<std::string> sh = {"matrix", "matrix_o", "irradiance_o", "info", "evaluate_light"};
    const std::vector<std::string> mesh = {"info", "prt_o", "evaluate_mesh"};
    std::vector<std::pair<std::string, std::vector<std::string>>> inputs = {
        {"truncated-100.exr", probe}, {"truncated-5000.exr", probe}, {"text.exr", probe},
        {"wide-3to1.exr", probe},     {"missing.exr", probe},
        {"eight-coefficients.json", sh}, {"condon-shortley.json", sh}, {"not-json.json", sh}, {"missing.json", sh},
        {"truncated-100.glb", mesh},  {"truncated-5000.glb", mesh}, {"text.glb", mesh}, {"missing.glb", mesh},
        {"escaping-uri.gltf", mesh},  {"bad-accessor-index.gltf", mesh}, {"accessor-past-buffer.gltf", mesh},
        {"missing-buffer.gltf", mesh}, {"not-json.gltf", mesh},
    };
    // info counts non-finite values instead of failing (shbake-info(1)).
    std::vector<std::string> nonfinite;
    for (const std::string& v : probe)
        if (v != "info") nonfinite.push_back(v);
    inputs.push_back({"nan.exr", nonfinite});
    inputs.push_back({"inf.exr", nonfinite});
    std::vector<BadCase> cases;
    for (const auto& [file, variants] : inputs)
        for (const std::string& v : variants) cases.emplace_back(file, v);
    return cases;
}

std::string badCaseName(const ::testing::TestParamInfo<BadCase>& info) {
    std::string n = std::get<1>(info.param) + "_" + std::get<0>(info.param);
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
    const auto& [name, variant] = GetParam();
    const std::string input = badDir() + "/" + name;
    const std::set<std::string> corpusBefore = listDir(badDir());
    const std::string before = fs::exists(input) ? readFile(input) : "";
    const std::string outDir = tempDir(perProcess("cli_bad_out"));

    const Result r = runCli(badArgs(variant, input, outDir));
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

// The corpus's good glTF is good: the failures above are the bad files'.
TEST(BadInput, TheGoodGltfOfTheCorpusWorks) {
    writeBadInputs();
    const std::string dir = tempDir("cli_bad_good");
    const Result info = runCli({"info", "--json", badDir() + "/good.gltf"});
    ASSERT_EQ(info.status, 0) << info;
    EXPECT_EQ(parseJson(info.out)["totals"]["triangles"], 1);
    const Result prt = runCli({"prt", "--transfer", "unshadowed", badDir() + "/good.gltf", "-o", dir + "/out.glb"});
    EXPECT_EQ(prt.status, 0) << prt;
    EXPECT_EQ(listDir(dir), std::set<std::string>{"out.glb"});
}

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

    // info counts them by default (--nonfinite zero), and stops at the
    // first with --nonfinite error, as the other commands do (shbake-info(1)).
    const Result info = runCli({"info", "--json", nanPath});
    ASSERT_EQ(info.status, 0) << info;
    EXPECT_EQ(parseJson(info.out)["nonfinite_values"], 1);
    const Result strict = runCli({"info", "--nonfinite", "error", nanPath});
    EXPECT_EQ(strict.status, 1) << strict;
    EXPECT_TRUE(isOneLine(strict.err)) << strict;
    EXPECT_EQ(strict.out, "");
}

TEST(BadInput, MaxPixelsIsCheckedBeforeReading) {
    const Result r = runCli({"project", "--max-pixels", "1000", studio()});
    EXPECT_EQ(r.status, 1) << r;
    EXPECT_TRUE(isOneLine(r.err)) << r;
    EXPECT_NE(r.err.find(studio()), std::string::npos) << r;
    EXPECT_NE(r.err.find("--max-pixels"), std::string::npos) << r;
    EXPECT_EQ(r.out, "");
}

// Suzanne has 7503 vertices: a limit just below refuses it from the Draco
// header (before decoding), one at the count reads it.
TEST(BadInput, MaxVerticesIsCheckedBeforeDecoding) {
    const std::string suzanne = samplePath("suzanne-draco.glb");
    for (const char* command : {"info", "evaluate", "report"}) {
        std::vector<std::string> args = {command, "--max-vertices", "7502", suzanne};
        if (std::string(command) == "evaluate") args.insert(args.end(), {"--light", studio(), "-o", tempDir("cli_max_vertices") + "/r.png"});
        if (std::string(command) == "report") args.insert(args.begin() + 1, studio());
        const Result r = runCli(args);
        EXPECT_EQ(r.status, 1) << r;
        EXPECT_TRUE(isOneLine(r.err)) << r;
        EXPECT_NE(r.err.find(suzanne + ": "), std::string::npos) << r;
        EXPECT_NE(r.err.find("claims 7503 vertices, more than --max-vertices (7502)"), std::string::npos) << r;
    }
    const Result ok = runCli({"info", "--max-vertices", "7503", suzanne});
    EXPECT_EQ(ok.status, 0) << ok;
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

// ===========================================================================
// evaluate

// A white Lambertian surface (baseColor 1, metallic 0) under constant
// radiance L = 1 leaves radiance ρ E/π = 1 whatever its normal: every
// covered pixel is 1, the transparent background 0. glTF's default material
// (a primitive without one) is metallic 1: no diffuse colour, so it renders
// black, as prt bakes it, and evaluate warns.
TEST(Evaluate, ConstantLightOnAWhiteTriangleGivesOneAndOnAMetalZero) {
    const std::string dir = tempDir("cli_evaluate");
    json j = studioJson();
    for (auto& c : j["coefficients"]) c = {0.0, 0.0, 0.0};
    const double l00 = 2 * std::sqrt(std::numbers::pi);  // ∫ 1 · Y00 dω
    j["coefficients"][0] = {l00, l00, l00};
    j.erase("source");
    writeFile(dir + "/one.json", j.dump(2));
    writeFile(dir + "/white.gltf", triangleGltf(addWhiteMaterial));
    writeFile(dir + "/default.gltf", triangleGltf([](json&) {}));
    for (const std::string mesh : {"white", "default"}) {
        SCOPED_TRACE(mesh);
        const float expected = mesh == "white" ? 1.0f : 0.0f;
        const Result r = runCli({"evaluate", dir + "/" + mesh + ".gltf", "--light", dir + "/one.json", "--size", "64x64", "-o",
                                 dir + "/" + mesh + ".exr"});
        ASSERT_EQ(r.status, 0) << r;
        EXPECT_EQ(r.out, "");
        EXPECT_EQ(r.err.find("glTF's default material is metallic") != std::string::npos, mesh == "default") << r;
        const Image im = readImage(dir + "/" + mesh + ".exr");
        ASSERT_EQ(im.channels, 4);
        ASSERT_EQ(im.width, 64);
        int covered = 0, empty = 0;
        for (std::size_t p = 0; p < std::size_t(im.width) * im.height; ++p) {
            const float* px = &im.pixels[p * 4];
            if (px[3] == 1.0f) {
                ++covered;
                // The shader's n^T M n in float32: 1e-5.
                for (int c = 0; c < 3; ++c)
                    ASSERT_NEAR(px[c], expected, 1e-5) << "pixel " << p % im.width << ", " << p / im.width;
            } else if (px[3] == 0.0f) {
                ++empty;
                for (int c = 0; c < 3; ++c) ASSERT_EQ(px[c], 0.0f) << "pixel " << p % im.width << ", " << p / im.width;
            }
        }
        // The framed triangle covers a good part of the image, not all of it.
        EXPECT_GT(covered, 64 * 64 / 10);
        EXPECT_GT(empty, 64 * 64 / 10);
    }
    EXPECT_EQ(listDir(dir), (std::set<std::string>{"one.json", "white.gltf", "default.gltf", "white.exr", "default.exr"}));
}

// Quality gate and --lmax auto (report.h): studio.exr's lmax 2 irradiance is
// 8.07% off the exact irradiance (mean luminance, 2048 normals; README table).
TEST(QualityGate, MaxErrorExitsThreeAndWritesNothingWhenExceeded) {
    const std::string dir = tempDir("cli_gate");
    const Result pass = runCli({"project", "--max-error", "9%", "-o", dir + "/pass.json", studio()});
    EXPECT_EQ(pass.status, 0) << pass;
    EXPECT_NE(pass.err.find(": PASS"), std::string::npos) << pass;
    EXPECT_TRUE(std::filesystem::exists(dir + "/pass.json"));
    for (const char* cmd : {"project", "matrix"}) {
        const Result fail = runCli({cmd, "--max-error", "0.07", "-o", dir + "/fail.json", studio()});
        EXPECT_EQ(fail.status, 3) << fail;
        EXPECT_NE(fail.err.find("mean 8.07% > 7%"), std::string::npos) << fail;
        EXPECT_NE(fail.err.find("FAILURE"), std::string::npos) << fail;
        EXPECT_FALSE(std::filesystem::exists(dir + "/fail.json")) << cmd;
    }
    const Result irr = runCli({"irradiance", "--max-error", "7%", "-o", dir + "/fail.exr", studio()});
    EXPECT_EQ(irr.status, 3) << irr;
    EXPECT_FALSE(std::filesystem::exists(dir + "/fail.exr"));
}

namespace {

// The one shape of "lmax_auto" (quality.h's lmaxAutoJson): the lmax chosen,
// the tolerance, what was measured, its error and every lmax tried, the
// last the chosen one, the one before it above the tolerance.
void expectLmaxAutoShape(const json& a, int lmax, double tolerance) {
    ASSERT_TRUE(a.is_object()) << a;
    EXPECT_EQ(a["lmax"], lmax) << a;
    EXPECT_DOUBLE_EQ(a["tolerance"].get<double>(), tolerance) << a;
    EXPECT_TRUE(a["measure"].is_string()) << a;
    EXPECT_EQ(a["met"], true) << a;
    EXPECT_LE(a["error"].get<double>(), tolerance) << a;
    const json& tried = a["tried"];
    ASSERT_EQ(tried.size(), std::size_t(lmax + 1)) << a;
    for (int l = 0; l <= lmax; ++l) EXPECT_EQ(tried[l]["lmax"], l) << a;
    EXPECT_EQ(tried.back()["error"], a["error"]) << a;
    if (lmax > 0) {
        EXPECT_GT(tried[lmax - 1]["error"].get<double>(), tolerance) << a;
    }
}

}  // namespace

TEST(QualityGate, LmaxAutoPicksTheSmallestMeetingTheToleranceAndRecordsIt) {
    // Mean error on studio: lmax 2 and 3 8.07%, lmax 4 4.23% (odd bands add nothing).
    const Result r = runCli({"project", "--lmax", "auto", "--tolerance", "5%", studio()});
    ASSERT_EQ(r.status, 0) << r;
    const json j = parseJson(r.out);
    EXPECT_EQ(j["lmax"], 4);
    expectLmaxAutoShape(j["lmax_auto"], 4, 0.05);
    // The same shape in the matrices' JSON (bands 0-2: 10% is met at lmax 2).
    const Result mj = runCli({"matrix", "--lmax", "auto", "--tolerance", "10%", studio()});
    ASSERT_EQ(mj.status, 0) << mj;
    expectLmaxAutoShape(parseJson(mj.out)["lmax_auto"], 2, 0.1);
    // The matrices hold bands 0-2 only: 1% cannot be met, exit 3.
    const Result m = runCli({"matrix", "--lmax", "auto", "--tolerance", "1%", studio()});
    EXPECT_EQ(m.status, 3) << m;
    EXPECT_EQ(m.out, "");
    // An SH file has no exact irradiance to measure against.
    const std::string dir = tempDir("cli_auto_sh");
    ASSERT_EQ(runCli({"project", "-o", dir + "/sh.json", studio()}).status, 0);
    EXPECT_EQ(runCli({"matrix", "--max-error", "5%", dir + "/sh.json"}).status, 2);
}

// ===========================================================================
// The fork server (process.h) runs a command as the exec'd binary does:
// the same status and streams for results, usage errors, bad input and
// files relative to the working folder, and the same pixels in a file.

TEST(Launcher, CommandsRunAsTheExecutedBinaryRunsThem) {
    const std::string dir = tempDir("launcher");
    const RunOptions inSamples{.cwd = fs::path(studio()).parent_path().string(), .env = {}};
    const std::vector<std::vector<std::string>> commands = {
        {"--version"},
        {"help", "matrix"},
        {"project", "studio.exr", "--lmax", "3"},
        {"-q", "matrix", "sky.exr", "--format", "glsl"},
        {"project", "--lmax", "x", "studio.exr"},
        {"info", "missing.exr"},
        {"-q", "irradiance", "studio.exr", "--size", "32x16", "-o", dir + "/{}.exr"},
    };
    for (const std::vector<std::string>& c : commands) {
        std::vector<std::string> launchedArgs, executedArgs;
        for (const std::string& a : c) {
            launchedArgs.push_back(std::regex_replace(a, std::regex("\\{\\}"), "launched"));
            executedArgs.push_back(std::regex_replace(a, std::regex("\\{\\}"), "executed"));
        }
        const Result launched = runCli(launchedArgs, inSamples);
        const Result executed = shbake::test::runProgram(SHBAKE_BIN, executedArgs, inSamples);
        SCOPED_TRACE(shbake::test::describe(c, executed));
        EXPECT_EQ(launched.status, executed.status) << launched;
        EXPECT_EQ(launched.out, executed.out);
        const std::regex duration("[0-9.]+ m?s\\b");  // the closing summary's time
        EXPECT_EQ(std::regex_replace(launched.err, duration, "T"), std::regex_replace(executed.err, duration, "T"));
    }
    // EXR metadata holds the time of writing: the pixels must agree.
    EXPECT_EQ(readImage(dir + "/launched.exr").pixels, readImage(dir + "/executed.exr").pixels);
}
