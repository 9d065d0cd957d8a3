#!/bin/sh
# Builds the libFuzzer harnesses (fuzz/) with clang, -fsanitize=fuzzer,
# address,undefined, and runs each for SECONDS:
#
#   scripts/fuzz.sh [SECONDS [BUILD_DIR]]     (default: 30 s, build-fuzz)
#
# BUILD_DIR may be scripts/sanitize.sh's build (configured with clang and
# SHBAKE_FUZZ=ON): its objects are reused. Each harness first runs its seeds
# (fuzz/corpus/NAME, which include every crash ever found, so a regression
# fails at once), then mutates for the rest of the time. New inputs go to
# BUILD_DIR/fuzz-work/NAME/corpus, crashes to BUILD_DIR/fuzz-work/NAME/crashes.
# Exit status 1 if any harness crashed; one summary line per harness.
#
# Longer runs: scripts/fuzz.sh 1200 (libFuzzer's own flags can be added with
# FUZZ_FLAGS, e.g. FUZZ_FLAGS=-jobs=2).
set -eu
cd "$(dirname "$0")/.."
seconds=${1:-30}
build=${2:-build-fuzz}
root=$(pwd)

if ! grep -q '^SHBAKE_FUZZ:BOOL=ON' "$build/CMakeCache.txt" 2>/dev/null; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSHBAKE_FUZZ=ON -DSHBAKE_BUILD_TESTS=OFF -DSHBAKE_BUILD_BENCH=OFF >/dev/null
fi
cmake --build "$build" --target fuzz_probe fuzz_gltf fuzz_shjson fuzz_vdb

# Third-party leaks (fuzz/lsan.supp says whose and why); /dev/shm for the
# harnesses' scratch files when there is one (they write every input).
export LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp:print_suppressions=0${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
[ -d /dev/shm ] && [ -w /dev/shm ] && export TMPDIR=/dev/shm

status=0
for name in shjson gltf probe vdb; do
  work="$build/fuzz-work/$name"
  mkdir -p "$work/corpus" "$work/crashes"
  dict=""
  [ -f "fuzz/$name.dict" ] && dict="-dict=fuzz/$name.dict"
  # -timeout: one input taking 25 s is a hang; -rss_limit_mb: a run growing
  # past 4 GB is a finding (an allocation sized by the input's claims).
  # shellcheck disable=SC2086
  if "$build/fuzz/fuzz_$name" "$work/corpus" "fuzz/corpus/$name" $dict \
       -max_total_time="$seconds" -timeout=25 -rss_limit_mb=4096 -print_final_stats=1 \
       -artifact_prefix="$work/crashes/" ${FUZZ_FLAGS:-} >"$work/log" 2>&1; then
    result="no crash"
  else
    result="CRASH (reproducer in $work/crashes/, log $work/log)"
    status=1
    grep -E "ERROR|SUMMARY|#[0-9]+ 0x" "$work/log" | head -20 >&2 || true
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$work/log" | tail -1)
  echo "fuzz_$name: ${runs:-?} executions in ${seconds} s (${rate:-?}/s), $(ls "$work/corpus" | wc -l) corpus inputs, $result"
done
exit $status
