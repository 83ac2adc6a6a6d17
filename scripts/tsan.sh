#!/usr/bin/env bash
# scripts/tsan.sh — ThreadSanitizer over the tests that start threads.
#
# Configures build-tsan/ (-O1 -g1 -fsanitize=thread, OpenMP off so that the nn module's threads are
# std::threads, which TSan sees; libgomp is not instrumented and would only give false reports),
# builds the test files that run code on more than one thread and runs them with
# TSAN_OPTIONS=halt_on_error=1: any data race fails the run.
#
#   test_nn.cpp          2-thread convolutions (forward/backward, weight-gradient sums)
#   test_nn_autoencoder.cpp  a 2-thread training run of the keypoint autoencoder
#   test_kinematics.cpp  two threads, each with its own Data, on one shared Model
#   test_dataset.cpp     eight threads writing one file at once (atomic writes)
#   test_perception.cpp  detector inference (threads as configured)
#   test_perception_training.cpp  detector training on the scene (threads as configured)
#
# Usage: scripts/tsan.sh [--build DIR] [--jobs N]
set -euo pipefail
SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD="$SRC/build-tsan"
JOBS=$(nproc)
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) BUILD=$2; shift 2 ;;
    --jobs) JOBS=$2; shift 2 ;;
    -h|--help) sed -n '2,17p' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "tsan.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
AREAS=(nn nn_autoencoder kinematics dataset perception perception_training)
cmake -S "$SRC" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DCMAKE_CXX_FLAGS="-fsanitize=thread" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" \
  -DKINEGRAD_BUILD_TESTS=ON -DKINEGRAD_BUILD_EXAMPLES=OFF -DKINEGRAD_BUILD_TOOLS=OFF -DKINEGRAD_OPENMP=OFF >/dev/null
targets=()
for a in "${AREAS[@]}"; do targets+=("kg_test_$a"); done
cmake --build "$BUILD" -j "$JOBS" --target "${targets[@]}"
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1"
status=0
for a in "${AREAS[@]}"; do
  echo "== kg_test_$a under TSan"
  start=$(date +%s)
  if "$BUILD/tests/kg_test_$a" >"$BUILD/tsan_$a.log" 2>&1; then
    echo "   clean ($(( $(date +%s) - start )) s): $(tail -2 "$BUILD/tsan_$a.log" | tr -s '\n' ' ')"
  else
    status=1
    echo "   FAILED ($(( $(date +%s) - start )) s), see $BUILD/tsan_$a.log:"
    grep -m 5 -E "WARNING: ThreadSanitizer|FAILED|SUMMARY" "$BUILD/tsan_$a.log" || tail -5 "$BUILD/tsan_$a.log"
  fi
done
exit $status
