#!/usr/bin/env bash
# The dual-number corpus table (issue 12): builds bench_ad at the four flag sets users build
# with (-O2, -O3, -O3 -mavx2 -mfma, -O3 -march=native), runs them back to back in this one run,
# and prints one markdown table: per function of the corpus and flag set, kinegrad::Dual<double, 7>
# as a multiple of that function's analytic Jacobian, and Eigen's AutoDiffScalar (7) and ceres::Jet
# (7) as a multiple of Dual<double, 7> (> 1: the dual is faster).
#
#   scripts/bench_ad_corpus.sh [BUILD_DIR]        (default build-bench; needs scripts/install_deps.sh --bench)
#
# Extra arguments after BUILD_DIR go to every bench_ad binary (e.g. --benchmark_min_time=0.2).
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build-bench}"
shift || true
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DKINEGRAD_BUILD_BENCHMARKS=ON -DKINEGRAD_BUILD_TESTS=OFF \
  -DKINEGRAD_BUILD_EXAMPLES=OFF >/dev/null
targets=(bench_ad_O2 bench_ad_O3 bench_ad_avx2 bench_ad)
cmake --build "$build" -j "$(nproc)" --target "${targets[@]}" >/dev/null
out="$(mktemp)"
trap 'rm -f "$out"' EXIT
for t in "${targets[@]}"; do
  echo "running $t ..." >&2
  "$build/benchmarks/$t" --benchmark_filter='analytic|Dual7|AutoDiff7|Jet7' "$@" | grep '^corpus' >>"$out"
done
python3 - "$out" <<'PY'
import sys, collections
cells = collections.OrderedDict()
flags = []
for line in open(sys.argv[1]):
    _, fl, fn, method, ns, ratio = line.rstrip("\n").split("\t")
    if fl not in flags:
        flags.append(fl)
    cells.setdefault(fn, {}).setdefault(fl, {})[method] = (float(ns), float(ratio))
print("| function | " + " | ".join(f"`{f}`" for f in flags) + " |")
print("|---|" + "---|" * len(flags))
for fn, by_flag in cells.items():
    row = []
    for f in flags:
        m = by_flag.get(f, {})
        if "kinegrad_Dual7" not in m or "analytic" not in m:
            row.append("–")
            continue
        d = m["kinegrad_Dual7"][0]
        s = f"{m['analytic'][0]:.0f} ns; Dual {m['kinegrad_Dual7'][1]:.2f}×"
        others = [(k, n) for k, n in (("Eigen_AutoDiff7", "AD"), ("ceres_Jet7", "Jet")) if k in m]
        if others:
            s += " (" + ", ".join(f"{n} {m[k][0] / d:.2f}×" for k, n in others) + ")"
        row.append(s)
    print(f"| {fn} | " + " | ".join(row) + " |")
print("\nCell: analytic time; Dual<double, 7> time / analytic; in brackets AutoDiffScalar (7) and ceres::Jet (7) "
      "time / Dual<double, 7> time (> 1: the dual is faster).")
PY
