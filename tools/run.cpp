// shbake's command line: one file per command; this one parses the global
// options, dispatches and maps errors to exit codes.
#include <clocale>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include <tbb/global_control.h>

#include "cli.h"
#include "shbake/core/error.h"

using namespace shbake;
using namespace shbake::cli;

namespace {

// A message on one line whatever it quotes: control characters (a newline in
// a file name, or in the attribute name of a damaged file) as \xHH.
std::string oneLine(const char* message) {
    std::string line;
    for (const char* p = message; *p; ++p) {
        const auto c = static_cast<unsigned char>(*p);
        if (c >= 0x20 && c != 0x7f) {
            line += char(c);
            continue;
        }
        char hex[5];
        std::snprintf(hex, sizeof hex, "\\x%02x", c);
        line += hex;
    }
    return line;
}

}  // namespace

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SHBAKE_LSAN 1
#endif
#endif

int shbake::cli::run(int argc, char** argv) {
    std::setlocale(LC_ALL, "C");  // numbers are parsed and printed with '.', whatever the user's locale
    CLI::App app{"shbake: spherical-harmonic lighting and radiance transfer baking.\n"
                 "Probes -> SH coefficients and irradiance matrices; meshes -> transfer in glTF.",
                 "shbake"};
    app.require_subcommand(0, 1);
    app.fallthrough();
    app.set_version_flag("--version", std::string("shbake ") + version());
    app.set_help_flag("-h,--help", "Print this help and exit");

    Context ctx;
    app.add_flag("-q,--quiet", ctx.global.quiet, "Print errors only");
    app.add_flag("-v,--verbose", ctx.global.verbose, "Print details of the work on stderr");
    app.add_option("--threads", ctx.global.threads,
                   "Worker threads (results do not depend on it), 0 for all cores. Default: " + std::to_string(ctx.global.threads))
        ->check(CLI::NonNegativeNumber);

    Runner run;
    registerProject(app, run);
    registerMatrix(app, run);
    registerIrradiance(app, run);
    registerInfo(app, run);
    registerReport(app, run);
    registerPrt(app, run);
    registerEvaluate(app, run);
    registerVolume(app, run);

    std::string helpTopic;
    CLI::App* help = app.add_subcommand("help", "Print the help of a command: shbake help CMD");
    help->add_option("command", helpTopic, "Command name");
    help->callback([&] {
        run = [&](const Context&) {
            if (helpTopic.empty()) {
                // app.help() would describe the selected subcommand: `help` itself.
                std::fputs(app.get_formatter()->make_help(&app, app.get_name(), CLI::AppFormatMode::Normal).c_str(), stdout);
                return int(kExitOk);
            }
            for (CLI::App* sub : app.get_subcommands({}))
                if (sub->get_name() == helpTopic) {
                    std::fputs(sub->help(app.get_name()).c_str(), stdout);
                    return int(kExitOk);
                }
            std::fprintf(stderr, "shbake help: unknown command '%s' (see shbake --help)\n", helpTopic.c_str());
            return int(kExitUsage);
        };
    });

    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
        // A command's usage line names the program too: "Usage: shbake project [OPTIONS] [probe]".
        const std::string help = app.get_subcommands().empty() ? app.help() : app.get_subcommands().front()->help(app.get_name());
        std::fputs(help.c_str(), stdout);
        return kExitOk;
    } catch (const CLI::CallForVersion& e) {
        std::printf("%s\n", e.what());
        return kExitOk;
    } catch (const CLI::ParseError& e) {
        const std::string cmd = app.get_subcommands().empty() ? "" : " " + app.get_subcommands().front()->get_name();
        std::string msg = e.what();
        if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
        std::fprintf(stderr, "shbake%s: %s (see shbake help%s)\n", cmd.c_str(), msg.c_str(), cmd.c_str());
        return kExitUsage;
    }
    if (!run) {
        std::fputs(app.help().c_str(), stderr);
        return kExitUsage;
    }
    ctx.command = app.get_subcommands().front()->get_name();

    std::unique_ptr<tbb::global_control> threads;
    if (ctx.global.threads > 0)
        threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, ctx.global.threads);
    const auto dispatch = [&]() -> int {
        try {
            return run(ctx);
        } catch (const QualityGateFailure& e) {
            std::fprintf(stderr, "shbake %s: %s\n", ctx.command.c_str(), oneLine(e.what()).c_str());
            return kExitQualityGate;
        } catch (const UsageError& e) {
            std::fprintf(stderr, "shbake %s: %s (see shbake help %s)\n", ctx.command.c_str(), oneLine(e.what()).c_str(),
                         ctx.command.c_str());
            return kExitUsage;
        } catch (const Error& e) {
            std::fprintf(stderr, "shbake %s: error: %s\n", ctx.command.c_str(), oneLine(e.what()).c_str());
            return kExitFailure;
        } catch (const std::bad_alloc&) {
            std::fprintf(stderr, "shbake %s: error: out of memory\n", ctx.command.c_str());
            return kExitFailure;
        } catch (const std::exception& e) {
            std::fprintf(stderr, "shbake %s: error: %s\n", ctx.command.c_str(), oneLine(e.what()).c_str());
            return kExitFailure;
        }
    };
    const int status = dispatch();
#ifdef SHBAKE_LSAN
    // No leak check for evaluate: LeakSanitizer's tracer, stopping
    // llvmpipe's rasteriser threads, crashes now and then under load (exit 87,
    // "Tracer caught signal 11"), at exit or when asked earlier. Flush and
    // leave without the at-exit check; every other command keeps it.
    if (ctx.command == "evaluate") {
        std::fflush(nullptr);
        std::_Exit(status);
    }
#endif
    return status;
}
