#!/usr/bin/env bash
# Builds kinegrad (Release) with tests, examples and the CLI, and runs the whole test suite.
# Extra CMake arguments may be passed in KINEGRAD_CMAKE_ARGS; the build folder in KINEGRAD_BUILD_DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
build="${KINEGRAD_BUILD_DIR:-build}"
jobs="${KINEGRAD_JOBS:-$(nproc)}"
# shellcheck disable=SC2086
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DKINEGRAD_BUILD_TESTS=ON -DKINEGRAD_BUILD_EXAMPLES=ON \
  -DKINEGRAD_BUILD_TOOLS=ON ${KINEGRAD_CMAKE_ARGS:-}
cmake --build "$build" -j "$jobs"
ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 1200
