#!/usr/bin/env bash
# The main job: the paper's pipeline on the built-in default scene (KUKA iiwa holding an object).
# Results (pictures, tables) go to ${KINEGRAD_OUT:-out/}.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
build="${KINEGRAD_BUILD_DIR:-build}"
jobs="${KINEGRAD_JOBS:-$(nproc)}"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DKINEGRAD_BUILD_EXAMPLES=ON -DKINEGRAD_BUILD_TOOLS=ON
target="${KINEGRAD_MAIN_TARGET:-iiwa_pipeline}"
cmake --build "$build" -j "$jobs" --target "$target"
out="${KINEGRAD_OUT:-out}"
mkdir -p "$out"
exe="$(cd "$build/examples" && pwd)/$target"
cd "$out"
"$exe" "$@"
