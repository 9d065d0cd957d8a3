#!/bin/sh
# shbake under AddressSanitizer and UndefinedBehaviorSanitizer
# (SHBAKE_SANITIZE=ON), built with clang in a folder of its own together with
# the libFuzzer harnesses (SHBAKE_FUZZ=ON), so that scripts/fuzz.sh reuses it:
#
#   scripts/sanitize.sh [--all] [BUILD_DIR]     (default: build-sanitize)
#
# Without --all (what .ci/run does): the tests that feed shbake files nobody
# checked, which is where memory errors would come from: the bad-input
# corpus walked through every command (corpus_test: ~630 runs of the
# sanitized CLI) and the unit tests of every reader (probe, layout, glTF,
# scene, SH JSON, outputs).
#
# With --all: the whole test suite but install_consumer (it builds a
# project against the installed package, which would need the sanitizer
# flags itself). Measured here on 2 cores: 275/275 pass, 764 s of tests
# after a 6-minute build. Each sanitized shbake process spends ~0.3 s
# starting (OpenImageIO loads 260 libraries) and the suite starts thousands;
# too long for CI beside the normal suite, so CI runs the subset. Tests that
# measure peak memory skip that check here: the allocator's quarantine
# keeps freed blocks resident on purpose; the normal build checks it.
set -eu
cd "$(dirname "$0")/.."
all=no
if [ "${1:-}" = "--all" ]; then all=yes; shift; fi
build=${1:-build-sanitize}
root=$(pwd)

# -O2 with line tables only: reports keep file and line. At -O1 (the least
# the sanitizers' authors advise) the brute-force kernels were not
# vectorised: Determinism.IrradianceExactExr took 41 s at -O1, 7.9 s at -O2.
cmake -S . -B "$build" -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG" \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG" \
  -DSHBAKE_SANITIZE=ON -DSHBAKE_FUZZ=ON -DSHBAKE_BUILD_BENCH=OFF >/dev/null
readers="sh layout probe coefficients gltf scene output"
if [ $all = yes ]; then
  cmake --build "$build"
  tests='.'
else
  targets="shbake-cli make_bad_corpus corpus_test fuzz_probe fuzz_gltf fuzz_shjson"
  for t in $readers; do targets="$targets ${t}_test"; done
  # shellcheck disable=SC2086
  cmake --build "$build" --target $targets
  tests="^(bad_corpus_generate|corpus_test|$(echo $readers | tr ' ' '|'))\$"
fi

# Errors abort with exit codes no test expects (1 is shbake's own bad-input
# status, and ASan's default), so a report can never pass as an error message.
# Leaks are checked, except third-party ones (fuzz/lsan.supp says whose).
export ASAN_OPTIONS="exitcode=86:detect_leaks=1:strict_string_checks=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=87${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
export LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
ctest --test-dir "$build" --output-on-failure -j "$(nproc)" -R "$tests" -E "^install_consumer$"
