#!/usr/bin/env bash
# The keypoint autoencoder's training step and keypoint inference, kinegrad (bench_nn) against
# PyTorch (benchmarks/torch_reference.py, the same network), back to back on 1 and 2 threads,
# ROUNDS times, and one table of the ratios.
#
# Usage: scripts/bench_nn_vs_torch.sh BUILD_DIR [ROUNDS] [BENCH]
#   BUILD_DIR: a build configured with -DKINEGRAD_BUILD_BENCHMARKS=ON (BENCH is built here).
#   BENCH: bench_nn (-O3 -march=native, the default), bench_nn_O3 (CMake's plain Release flags) or
#          bench_nn_O2 (-O2).
#   Needs Debian's python3-torch: scripts/install_deps.sh --bench.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?usage: scripts/bench_nn_vs_torch.sh BUILD_DIR [ROUNDS]}
rounds=${2:-2}
bench=${3:-bench_nn}
py=/usr/bin/python3  # Debian's interpreter: python3-torch is installed for it
[[ -x $py ]] || py=python3
"$py" -c "import torch" 2>/dev/null || {
  echo "bench_nn_vs_torch: PyTorch is missing (scripts/install_deps.sh --bench installs python3-torch)" >&2
  exit 1
}
cmake --build "$build" --target "$bench" -j "$(nproc)" >/dev/null
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# glibc keeps freed memory instead of returning it to the kernel: without this, PyTorch's
# re-allocated activations page-fault on every step and its speed halves.
export MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=17179869184
for r in $(seq 1 "$rounds"); do
  for t in 1 2; do
    echo "round $r, $t thread(s): kinegrad ($bench) ..." >&2
    "$build/benchmarks/$bench" --benchmark_filter="BM_(TrainStep|KeypointInference)/$t/0/" \
      --benchmark_format=json >"$out/kinegrad_${r}_$t.json" 2>/dev/null
    echo "round $r, $t thread(s): PyTorch ..." >&2
    OMP_NUM_THREADS=$t "$py" benchmarks/torch_reference.py --threads "$t" >"$out/torch_${r}_$t.json"
  done
done
"$py" - "$out" "$rounds" <<'EOF'
import json, os, sys
out, rounds = sys.argv[1], int(sys.argv[2])
print("| round | threads | kinegrad train (images/s) | PyTorch train (images/s) | ratio | "
      "kinegrad inference (ms) | PyTorch inference (ms) | ratio (PyTorch / kinegrad) |")
print("|---|---|---|---|---|---|---|---|")
for r in range(1, rounds + 1):
    for t in (1, 2):
        kg = json.load(open(os.path.join(out, f"kinegrad_{r}_{t}.json")))["benchmarks"]
        th = json.load(open(os.path.join(out, f"torch_{r}_{t}.json")))
        train = next(b for b in kg if b["name"].startswith("BM_TrainStep"))
        infer = next(b for b in kg if b["name"].startswith("BM_KeypointInference"))
        ips = float(train["images/s"])
        ms = float(infer["real_time"])  # the benchmark's unit is ms
        print(f"| {r} | {t} | {ips:.1f} | {th['train_images_per_s']:.1f} | {ips / th['train_images_per_s']:.2f} | "
              f"{ms:.2f} | {th['inference_ms']:.2f} | {th['inference_ms'] / ms:.2f} |")
print(f"\nparameters: kinegrad {int(float(train['params']))}, PyTorch {th['params']}; PyTorch {th['torch']}")
EOF
