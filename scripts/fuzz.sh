#!/usr/bin/env bash
# Runs each libFuzzer harness of tests/fuzz/ for a given time, one at a time, at low priority,
# and prints the figures (time, executions, crashes) docs/fuzzing.md records.
#
#   scripts/fuzz.sh [seconds per fuzzer, default 600] [parser ...]
#
# Builds build-fuzz/ with clang (CXX=clang++-14 unless CXX is set) and -DKINEGRAD_FUZZ=ON.
# Each run starts from tests/fuzz/corpus/<parser>/ (read-only) and writes new coverage to
# build-fuzz/fuzz-work/<parser>/; crashing inputs land in build-fuzz/fuzz-work/artifacts/. Copy
# a crashing input into tests/fuzz/corpus/<parser>/ once it is fixed (the replay test keeps it).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${1:-600}
shift || true
PARSERS=("$@")
if [ ${#PARSERS[@]} -eq 0 ]; then PARSERS=(urdf dataset_index image virtual_links weights detector); fi
CXX=${CXX:-clang++-14}
BUILD=build-fuzz
if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  nice -n 10 cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$CXX" \
    -DKINEGRAD_BUILD_TESTS=ON -DKINEGRAD_BUILD_TOOLS=OFF -DKINEGRAD_FUZZ=ON >/dev/null
fi
WORK=$BUILD/fuzz-work
mkdir -p "$WORK/artifacts"
printf '%-15s %8s %12s %10s %8s\n' parser seconds execs exec/s crashes
for p in "${PARSERS[@]}"; do
  nice -n 10 cmake --build "$BUILD" -j1 --target "kg_fuzz_$p" >/dev/null
  mkdir -p "$WORK/$p"
  log=$WORK/$p.log
  set +e
  nice -n 19 "$BUILD/tests/kg_fuzz_$p" -max_total_time="$SECONDS_EACH" -rss_limit_mb=256 -timeout=1 \
    -max_len=1048576 -print_final_stats=1 -artifact_prefix="$WORK/artifacts/$p-" \
    "$WORK/$p" "tests/fuzz/corpus/$p" >"$log" 2>&1
  set -e
  execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -Eo '[0-9]+$' || echo "?")
  rate=$(grep -Eo 'stat::average_exec_per_sec: *[0-9]+' "$log" | grep -Eo '[0-9]+$' || echo "?")
  crashes=$(ls "$WORK/artifacts/" 2>/dev/null | grep -c "^$p-" || true)
  printf '%-15s %8s %12s %10s %8s\n' "$p" "$SECONDS_EACH" "$execs" "$rate" "$crashes"
done
