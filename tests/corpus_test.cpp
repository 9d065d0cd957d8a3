// The bad-input corpus (tests/bad/corpus.h) walked through every command
// that reads each kind of file, as a user would run them (SPEC §4):
//  - an error is one line, "shbake CMD: error: FILE: cause", naming the file
//    as given and the cause, exit 1, nothing on stdout; warnings before it
//    are fine, anything else on stderr (a library printing) is not;
//  - no output file is created, no temporary is left in the output folder
//    or beside the input, the input is unchanged;
//  - no crash, no hang (each run has a timeout), and no allocation sized by
//    the file's claims (each run has a memory cap and its peak is checked);
//  - tolerated oddities (degenerate triangles, zero normals) give exit 0, a
//    complete output and a warning naming the file and the count.
// Commands that do not exist yet (prt, evaluate, report) are found at run
// time with `shbake help CMD` and their tests skip with a note saying so.
#include <algorithm>
#include <atomic>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <OpenImageIO/imageio.h>

#include "bad/corpus.h"
#include "process.h"
#include "shbake/core/error.h"
#include "shbake/mesh/gltf.h"

namespace fs = std::filesystem;
using namespace shbake::corpus;
using shbake::test::readFile;
using shbake::test::RunResult;

namespace {

const std::string kCorpus = SHBAKE_BAD_CORPUS;

// A command and how it is given a file of its kind: {in} is the corpus
// file, {out} the output path, {probe}/{sh}/{mesh} the good inputs, {args}
// the case's Case::args (or the command's defaultArgs).
struct Command {
    std::string id;     // test name part, and the key of Case::byCommand
    Kind kind;
    std::string needs;  // the subcommand it runs (checked with shbake help)
    std::vector<std::string> args;
    std::string output; // file name of -o, "" when the result goes to stdout
    std::set<std::string> alsoWritten = {};  // beside it (volume: GRID.bin)
    // What "{args}" in args stands for when the case gives no Case::args.
    std::vector<std::string> defaultArgs = {};
};

const std::vector<Command>& commands() {
    static const std::vector<Command> all = {
        {"project", Kind::Probe, "project", {"project", "{in}", "-o", "{out}"}, "sh.json"},
        {"matrix", Kind::Probe, "matrix", {"matrix", "{in}", "-o", "{out}"}, "matrix.json"},
        {"irradiance", Kind::Probe, "irradiance", {"irradiance", "{in}", "-o", "{out}"}, "irradiance.exr"},
        {"irradiance_exact", Kind::Probe, "irradiance", {"irradiance", "--method", "exact", "--size", "32x16", "{in}", "-o", "{out}"},
         "irradiance.exr"},
        {"info", Kind::Probe, "info", {"info", "{in}"}, ""},
        {"evaluate", Kind::Probe, "evaluate", {"evaluate", "{mesh}", "--light", "{in}", "-o", "{out}"}, "render.png"},
        {"report", Kind::Probe, "report", {"report", "{in}"}, ""},

        {"matrix", Kind::Sh, "matrix", {"matrix", "{in}", "-o", "{out}"}, "matrix.json"},
        {"irradiance", Kind::Sh, "irradiance", {"irradiance", "{in}", "-o", "{out}"}, "irradiance.exr"},
        {"info", Kind::Sh, "info", {"info", "{in}"}, ""},
        {"evaluate", Kind::Sh, "evaluate", {"evaluate", "{mesh}", "--light", "{in}", "-o", "{out}"}, "render.png"},

        {"info", Kind::Gltf, "info", {"info", "{in}"}, ""},
        // Few rays: the corpus is about reading, not tracing.
        {"prt", Kind::Gltf, "prt", {"prt", "--rays", "16", "{in}", "-o", "{out}"}, "baked.glb"},
        {"evaluate", Kind::Gltf, "evaluate", {"evaluate", "{in}", "--light", "{probe}", "-o", "{out}"}, "render.png"},
        {"report", Kind::Gltf, "report", {"report", "{probe}", "{in}"}, ""},

        // Small images at lmax 1, unless the case gives its own settings.
        {"prt_texel", Kind::Texel, "prt", {"prt", "--per-texel", "--rays", "4", "{in}", "-o", "{out}", "{args}"}, "baked.glb",
         {}, {"--texture-size", "16", "--lmax", "1"}},
        {"prt_measured", Kind::Brdf, "prt", {"prt", "--rays", "16", "--lmax", "2", "--brdf", "measured={in}", "{mesh}", "-o", "{out}"},
         "baked.glb"},

        {"volume", Kind::Density, "volume",
         {"volume", "--density", "{in}", "--phase", "iso", "--grid", "2x2x2", "--rays", "4", "-o", "{out}"}, "grid.json", {"grid.bin"}},
    };
    return all;
}

using Param = std::pair<std::size_t, std::size_t>;  // case index, command index

std::vector<Param> params() {
    std::vector<Param> p;
    for (std::size_t c = 0; c < cases().size(); ++c)
        for (std::size_t k = 0; k < commands().size(); ++k)
            if (commands()[k].kind == cases()[c].kind) p.emplace_back(c, k);
    return p;
}

std::string paramName(const ::testing::TestParamInfo<Param>& info) {
    std::string n = commands()[info.param.second].id + "_" + cases()[info.param.first].name;
    for (char& c : n)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    return n;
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

std::string joined(const std::set<std::string>& names) {
    std::string s;
    for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
    return s.empty() ? "(nothing)" : s;
}

// What identifies the input's bytes without reading gigabytes (two corpus
// files are sparse and huge): the size, and the contents when small.
std::string fingerprint(const std::string& path) {
    std::error_code ec;
    if (fs::is_directory(path, ec)) return "folder";
    const auto size = fs::file_size(path, ec);
    if (ec) return "missing";
    return std::to_string(size) + (size < (std::uintmax_t(16) << 20) ? ":" + readFile(path) : "");
}

// The output is complete and valid for its type: parsed back whole.
::testing::AssertionResult validOutput(const std::string& path) {
    const std::string ext = fs::path(path).extension().string();
    try {
        if (ext == ".json") {
            const nlohmann::json j = nlohmann::json::parse(readFile(path));
            if (!j.is_object()) return ::testing::AssertionFailure() << path << " is not a JSON object";
        } else if (ext == ".glb" || ext == ".gltf") {
            shbake::gltfSummary(path, {});
        } else {
            auto in = OIIO::ImageInput::open(path);
            if (!in) return ::testing::AssertionFailure() << path << ": " << OIIO::geterror();
            const OIIO::ImageSpec& spec = in->spec();
            std::vector<float> px(std::size_t(spec.width) * spec.height * spec.nchannels);
            if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeFloat, px.data()))
                return ::testing::AssertionFailure() << path << ": " << in->geterror();
        }
    } catch (const std::exception& e) {
        return ::testing::AssertionFailure() << path << " does not read back: " << e.what();
    }
    return ::testing::AssertionSuccess();
}

// Peak memory a run on a small bad file may reach. The files are at most a
// few MB except the sparse ones, whose size is refused before reading; a
// normal run of any command stays near 100-200 MB (OpenImageIO, OCIO, TBB,
// Embree, Mesa). AddressSanitizer's shadow memory and quarantine add about
// half as much again.
long peakLimitKiB() { return shbake::test::underAddressSanitizer() ? 3L << 19 : 1L << 20; }

std::vector<std::string> argsOf(const Command& cmd, const std::string& input, const std::string& output,
                                const std::vector<std::string>& caseArgs = {}) {
    std::vector<std::string> args;
    for (std::string a : cmd.args) {
        if (a == "{args}") {
            const std::vector<std::string>& extra = caseArgs.empty() ? cmd.defaultArgs : caseArgs;
            args.insert(args.end(), extra.begin(), extra.end());
            continue;
        }
        if (a == "{in}") a = input;
        else if (a == "measured={in}") a = "measured=" + input;
        else if (a == "{out}") a = output;
        else if (a == "{probe}") a = kCorpus + "/good/" + kGoodProbe;
        else if (a == "{sh}") a = kCorpus + "/good/" + kGoodSh;
        else if (a == "{mesh}") a = kCorpus + "/good/" + kGoodMesh;
        args.push_back(a);
    }
    return args;
}

const char* goodInput(Kind k) {
    return k == Kind::Probe     ? kGoodProbe
           : k == Kind::Sh      ? kGoodSh
           : k == Kind::Density ? kGoodDensity
           : k == Kind::Texel   ? kGoodTexel
           : k == Kind::Brdf    ? kGoodBrdf
                                : kGoodMesh;
}

shbake::test::RunOptions runOptions() {
    shbake::test::RunOptions options;
    options.timeoutSeconds = shbake::test::underAddressSanitizer() ? 90 : 30;
    return options;
}

// Whether a command runs at all: its subcommand exists (`shbake help CMD`)
// and it succeeds on the good input of its kind. A command that exists but
// refuses the good input with a usage error (exit 2: "not available yet")
// is skipped like a missing one; any other failure there is a failure of
// its own (Corpus.GoodInputsAreAccepted), since then the corpus results of
// that command would prove nothing.
struct Availability {
    bool runs = false;
    std::string note;    // why not, for the skip message
    std::string failure; // the good input failed
};

// Everything one run of a command on a corpus file left behind.
struct Outcome {
    std::vector<std::string> args;
    std::string input, outDir, output;
    RunResult result;
    std::set<std::string> corpusBefore, corpusAfter, outputs;
    std::string inputBefore, inputAfter;
    bool valid = false;  // the output (if any) reads back whole
    std::string invalid; // why not
};

struct Results {
    std::vector<Availability> availability;  // by command index
    std::map<Param, Outcome> outcomes;
};

// Runs every (case, command) pair once, several at a time (each is a child
// process; the checks below read the outcomes). One process for the whole
// corpus keeps the cost near the cost of the shbake runs themselves.
const Results& results() {
    static const Results all = [] {
        Results res;
        if (!fs::exists(kCorpus + "/good/" + kGoodMesh)) {
            // ctest's fixture (bad_corpus_generate) writes the corpus first;
            // a direct run of this binary writes it here.
            fs::remove_all(kCorpus);
            fs::create_directories(kCorpus);
            writeCorpus(kCorpus, SHBAKE_SAMPLES);
        }
        const fs::path root = fs::path(SHBAKE_TEST_TMP) / ("corpus-out-" + std::to_string(::getpid()));
        fs::remove_all(root);
        std::map<std::string, bool> helps;
        for (std::size_t k = 0; k < commands().size(); ++k) {
            const Command& cmd = commands()[k];
            Availability a;
            if (!helps.count(cmd.needs)) helps[cmd.needs] = shbake::test::runShbake({"help", cmd.needs}).status == 0;
            if (!helps[cmd.needs]) {
                a.note = "shbake has no '" + cmd.needs + "' command yet";
            } else {
                const fs::path dir = root / ("good-" + std::to_string(k));
                fs::create_directories(dir);
                const std::vector<std::string> args =
                    argsOf(cmd, kCorpus + "/good/" + goodInput(cmd.kind), cmd.output.empty() ? "" : (dir / cmd.output).string());
                const RunResult r = shbake::test::runShbake(args, runOptions());
                if (r.status == 0) a.runs = true;
                else if (r.status == 2) a.note = "'shbake " + cmd.needs + "' refuses the good input: " + r.err;
                else a.failure = shbake::test::describe(args, r);
            }
            res.availability.push_back(a);
        }
        std::vector<Param> todo;
        for (const Param& p : params())
            if (res.availability[p.second].runs) todo.push_back(p);
        std::vector<Outcome> done(todo.size());
        std::atomic<std::size_t> next{0};
        auto worker = [&] {
            for (std::size_t i; (i = next++) < todo.size();) {
                const Case& c = cases()[todo[i].first];
                const Command& cmd = commands()[todo[i].second];
                Outcome& o = done[i];
                o.input = kCorpus + "/" + c.name;
                o.outDir = (root / std::to_string(i)).string();
                fs::create_directories(o.outDir);
                o.output = cmd.output.empty() ? "" : o.outDir + "/" + cmd.output;
                o.args = argsOf(cmd, o.input, o.output, c.args);
                o.corpusBefore = listDir(kCorpus);
                o.inputBefore = fingerprint(o.input);
                o.result = shbake::test::runShbake(o.args, runOptions());
                o.corpusAfter = listDir(kCorpus);
                o.inputAfter = fingerprint(o.input);
                o.outputs = listDir(o.outDir);
                if (!o.output.empty() && fs::exists(o.output)) {
                    const ::testing::AssertionResult v = validOutput(o.output);
                    o.valid = bool(v);
                    o.invalid = v.message();
                }
                fs::remove_all(o.outDir);
            }
        };
        // Two runs per core: most runs are short and wait on start-up.
        const unsigned n = std::max(2u, 2 * std::thread::hardware_concurrency());
        std::vector<std::thread> threads;
        for (unsigned t = 0; t < n; ++t) threads.emplace_back(worker);
        for (std::thread& t : threads) t.join();
        for (std::size_t i = 0; i < todo.size(); ++i) res.outcomes[todo[i]] = std::move(done[i]);
        fs::remove_all(root);
        return res;
    }();
    return all;
}

}  // namespace

TEST(Corpus, GoodInputsAreAccepted) {
    for (std::size_t k = 0; k < commands().size(); ++k)
        EXPECT_EQ(results().availability[k].failure, "") << "the good " << kindName(commands()[k].kind) << " input fails "
                                                          << commands()[k].id;
}

class Corpus : public ::testing::TestWithParam<Param> {};

TEST_P(Corpus, OneLineErrorOrCompleteOutput) {
    const Case& c = cases()[GetParam().first];
    const Command& cmd = commands()[GetParam().second];
    const Availability& available = results().availability[GetParam().second];
    if (!available.runs)
        GTEST_SKIP() << available.note << available.failure << ": " << cmd.id << " is not run on " << c.name
                     << " (it runs as soon as the command accepts the good input)";
    Expect expect = c.expect;
    if (auto it = c.byCommand.find(cmd.id); it != c.byCommand.end()) expect = it->second;
    const Outcome& o = results().outcomes.at(GetParam());
    const RunResult& r = o.result;
    const std::string& input = o.input;
    const std::string what = c.name + " (" + c.about + "), expected: " + expectName(expect) + "\n" +
                             shbake::test::describe(o.args, r);

    ASSERT_FALSE(r.timedOut) << "hang: no result after " << runOptions().timeoutSeconds << " s\n" << what;
    ASSERT_FALSE(r.signaled) << "crash\n" << what;
    ASSERT_TRUE(r.status == 0 || r.status == 1) << "exit status other than 0 or 1 (a sanitizer report?)\n" << what;
    EXPECT_LT(r.maxRssKiB, peakLimitKiB()) << "peak memory: an allocation sized by the file's claims?\n" << what;
    EXPECT_EQ(o.corpusAfter, o.corpusBefore) << "files appeared or vanished beside the input\n" << what;
    EXPECT_EQ(o.inputAfter, o.inputBefore) << "the input was modified\n" << what;

    const std::vector<std::string> errLines = lines(r.err);
    const std::string warningPrefix = "shbake " + cmd.needs + ": warning: ";
    const std::string errorPrefix = "shbake " + cmd.needs + ": error: ";
    const auto hasCause = [&](const std::string& line) {
        return std::any_of(c.causes.begin(), c.causes.end(), [&](const std::string& k) { return line.find(k) != std::string::npos; });
    };

    const Expect declared = expect;
    if (expect == Expect::Survives) expect = r.status == 0 ? Expect::Reads : Expect::Error;
    if (expect == Expect::Error) {
        ASSERT_EQ(r.status, 1) << "bad input accepted\n" << what;
        EXPECT_EQ(r.out, "") << "output on stdout\n" << what;
        EXPECT_TRUE(o.outputs.empty()) << "left in the output folder: " << joined(o.outputs) << "\n" << what;
        ASSERT_FALSE(errLines.empty()) << what;
        // Warnings may come first; the error is the one last line.
        for (std::size_t i = 0; i + 1 < errLines.size(); ++i)
            EXPECT_EQ(errLines[i].rfind(warningPrefix, 0), 0u) << "stderr line " << i + 1 << " is neither a warning nor the error:\n"
                                                               << errLines[i] << "\n" << what;
        const std::string& last = errLines.back();
        EXPECT_EQ(last.rfind(errorPrefix, 0), 0u) << "the last line is not the error\n" << what;
        EXPECT_NE(last.find(input), std::string::npos) << "the error does not name " << input << "\n" << what;
        if (declared == Expect::Error) {
            EXPECT_TRUE(hasCause(last)) << "the error does not say the cause (one of: " << ::testing::PrintToString(c.causes)
                                        << ")\n" << what;
        }
        return;
    }

    // Reads and Warning: a complete result, nothing else left behind.
    ASSERT_EQ(r.status, 0) << "a well-defined input was refused\n" << what;
    for (const std::string& line : errLines)
        EXPECT_EQ(line.rfind("shbake " + cmd.needs + ": ", 0), 0u) << "stderr line not from shbake: " << line << "\n" << what;
    if (o.output.empty()) {
        EXPECT_FALSE(r.out.empty()) << what;
    } else {
        std::set<std::string> expected = cmd.alsoWritten;
        expected.insert(cmd.output);
        EXPECT_EQ(o.outputs, expected) << "output folder holds " << joined(o.outputs) << "\n" << what;
        EXPECT_TRUE(o.valid) << o.invalid << "\n" << what;
    }
    if (expect == Expect::Warning && (cmd.id == "prt" || cmd.id == "evaluate")) {
        const bool warned = std::any_of(errLines.begin(), errLines.end(), [&](const std::string& l) {
            return l.rfind(warningPrefix, 0) == 0 && l.find(input) != std::string::npos && hasCause(l);
        });
        EXPECT_TRUE(warned) << "no warning naming " << input << " and one of " << ::testing::PrintToString(c.causes) << "\n" << what;
    }
}

INSTANTIATE_TEST_SUITE_P(Bad, Corpus, ::testing::ValuesIn(params()), paramName);

// A real image behind another image extension is read as what it is
// (OpenImageIO identifies the format by content when the extension's reader
// refuses it): the coefficients are those of the correctly named file.
TEST(CorpusWrongExtension, ImageIsReadAsItsRealFormat) {
    results();  // writes the corpus when run without ctest's fixture
    for (const auto& [named, real] : std::vector<std::pair<std::string, std::string>>{{"png-named.exr", "good/base.png"},
                                                                                      {"exr-named.hdr", "good/base.exr"}}) {
        const RunResult a = shbake::test::runShbake({"project", kCorpus + "/" + named});
        const RunResult b = shbake::test::runShbake({"project", kCorpus + "/" + real});
        ASSERT_EQ(a.status, 0) << shbake::test::describe({"project", named}, a);
        ASSERT_EQ(b.status, 0) << shbake::test::describe({"project", real}, b);
        const nlohmann::json ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
        EXPECT_EQ(ja["coefficients"], jb["coefficients"]) << named << " vs " << real;
        EXPECT_EQ(ja["source"]["colorspace"], jb["source"]["colorspace"]) << named << " vs " << real;
    }
}

// Every corpus file exists and is the kind the table says, so a case cannot
// pass by testing a missing file.
TEST(CorpusFiles, EveryCaseWasWritten) {
    results();
    for (const Case& c : cases()) {
        const std::string path = kCorpus + "/" + c.name;
        EXPECT_TRUE(fs::exists(path)) << path;
        if (c.expect == Expect::Error) {
            EXPECT_FALSE(c.causes.empty()) << c.name << ": an error case must say its cause";
        }
    }
}
