#!/usr/bin/env bash
# Compile time as a tracked figure: compiles the typical user programs in
# benchmarks/compile/ (FK only, Dual Jacobian, virtual-link regression, placing)
# one at a time and reports the compiler's user and system CPU seconds and its
# peak memory (/usr/bin/time -f '%U %S %M'). CPU time is far less sensitive to
# the machine's load than wall time. Compile only (-c): no linking.
#
# Usage: scripts/compile_times.sh [--asan] [--include DIR] [--cxx CXX] [--repeat N] [PROGRAM.cpp ...]
#   --asan         the sanitizer flags of .ci/run (-O1 -g1 -fsanitize=address,undefined) instead of -O2
#   --include DIR  kinegrad headers from DIR (default: this tree's include/), e.g. an older checkout's
#   --cxx CXX      compiler (default: $CXX or g++)
#   --repeat N     compile each program N times and report the minimum user CPU (default 1)
# Every compile runs under `nice -n 10`. Output: one line per program,
#   program  user_s  sys_s  peak_MB
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
include="$here/include"
cxx="${CXX:-g++}"
flags=(-O2)
repeat=1
programs=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --asan) flags=(-O1 -g1 -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer); shift ;;
    --include) include="$(cd "$2" && pwd)"; shift 2 ;;
    --cxx) cxx="$2"; shift 2 ;;
    --repeat) repeat="$2"; shift 2 ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "compile_times.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
    *) programs+=("$1"); shift ;;
  esac
done
if [[ ${#programs[@]} -eq 0 ]]; then
  programs=("$here"/benchmarks/compile/fk.cpp "$here"/benchmarks/compile/dual_jacobian.cpp
            "$here"/benchmarks/compile/regression.cpp "$here"/benchmarks/compile/placing.cpp)
fi
[[ -x /usr/bin/time ]] || { echo "compile_times.sh: needs /usr/bin/time (Debian package 'time')" >&2; exit 2; }
eigen_inc=/usr/include/eigen3
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
echo "# $("$cxx" --version | head -1); flags: -std=c++17 ${flags[*]}; headers: $include"
printf '%-22s %8s %8s %9s\n' program user_s sys_s peak_MB
for src in "${programs[@]}"; do
  [[ -f "$src" ]] || { echo "compile_times.sh: no such file '$src'" >&2; exit 2; }
  best_u="" best_s="" best_m=""
  for ((i = 0; i < repeat; ++i)); do
    if ! nice -n 10 /usr/bin/time -f '%U %S %M' -o "$tmp/t" "$cxx" -std=c++17 "${flags[@]}" -Wall -Wextra \
        -I "$include" -isystem "$eigen_inc" -c "$src" -o "$tmp/o.o" 2> "$tmp/err"; then
      cat "$tmp/err" >&2
      echo "compile_times.sh: $src does not compile" >&2
      exit 1
    fi
    read -r u s m < <(tail -1 "$tmp/t")
    if [[ -z "$best_u" ]] || awk -v a="$u" -v b="$best_u" 'BEGIN{exit !(a < b)}'; then
      best_u=$u best_s=$s best_m=$m
    fi
  done
  printf '%-22s %8.1f %8.1f %9.0f\n' "$(basename "$src")" "$best_u" "$best_s" "$(awk -v m="$best_m" 'BEGIN{print m/1024}')"
done
