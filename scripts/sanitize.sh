#!/bin/sh
# The whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer
# (SHBAKE_SANITIZE=ON), built with clang in a folder of its own together with
# the libFuzzer harnesses (SHBAKE_FUZZ=ON), so that scripts/fuzz.sh reuses it:
#
#   scripts/sanitize.sh [BUILD_DIR]     (default: build-sanitize)
#
# Tests that measure peak memory skip that check here: the allocator's
# quarantine keeps freed blocks resident on purpose; the normal build checks
# it.
set -eu
cd "$(dirname "$0")/.."
build=${1:-build-sanitize}
root=$(pwd)

# -O2 with line tables only: reports keep file and line. At -O1 (the least
# the sanitizers' authors advise) the brute-force kernels were not
# vectorised: Determinism.IrradianceExactExr took 41 s at -O1, 7.9 s at -O2.
cmake -S . -B "$build" -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG" \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG" \
  -DSHBAKE_SANITIZE=ON -DSHBAKE_FUZZ=ON -DSHBAKE_BUILD_BENCH=OFF >/dev/null
cmake --build "$build"

# Errors abort with exit codes no test expects (1 is shbake's own bad-input
# status, and ASan's default), so a report can never pass as an error message.
# Leaks are checked, except third-party ones (fuzz/lsan.supp says whose).
export ASAN_OPTIONS="exitcode=86:detect_leaks=1:strict_string_checks=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=87${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
export LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp:print_suppressions=0${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)"
