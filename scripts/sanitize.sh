#!/bin/sh
# The test suite under AddressSanitizer and UndefinedBehaviorSanitizer
# (SHBAKE_SANITIZE=ON), in a build folder of its own:
#
#   scripts/sanitize.sh [BUILD_DIR]     (default: build-sanitize)
#
# The compiler is the default one (gcc, as for the normal build); with
# CC=clang CXX=clang++ the fuzz harnesses are configured in the same folder
# too, and scripts/fuzz.sh SECONDS BUILD_DIR reuses its objects.
#
# Left out: tests labelled "slow" (kill_test, determinism_test). They run
# shbake dozens of times on large probes to test timing and repeatability,
# which the sanitizers slow 2-3x without looking at anything new: the same
# code paths run on small inputs in cli_test, corpus_test and the unit
# tests. Also install_consumer, which builds a project against the
# installed package and would need the sanitizer flags itself. Everything
# else runs, the bad-input corpus first among them.
set -eu
cd "$(dirname "$0")/.."
build=${1:-build-sanitize}
root=$(pwd)

fuzz=OFF
case "$("${CXX:-c++}" --version 2>/dev/null | head -1)" in *clang*) fuzz=ON ;; esac

# RelWithDebInfo: -O2 keeps the sanitized suite fast, -g gives reports with
# file and line.
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSHBAKE_SANITIZE=ON \
  -DSHBAKE_BUILD_BENCH=OFF -DSHBAKE_FUZZ=$fuzz >/dev/null
cmake --build "$build"

# Errors abort with exit codes no test expects (1 is shbake's own bad-input
# status, and ASan's default), so a report can never pass as an error message.
# Leaks are checked, except third-party ones (fuzz/lsan.supp says whose).
export ASAN_OPTIONS="exitcode=86:detect_leaks=1:strict_string_checks=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=87${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
export LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" -LE slow -E "^install_consumer$"
