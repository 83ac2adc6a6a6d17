#!/usr/bin/env bash
# scripts/mutate.sh — a small mutation check of kinegrad's tests.
#
# Each tests/mutants/<area>.txt lists deliberate one-line bugs ("mutants") for one area. For every
# mutant the script applies it to a scratch copy of the tree, rebuilds that area's test target(s)
# (-O1, -j1, niced), runs them with a timeout and records whether a test failed ("caught") or all
# passed ("survived"). The original file is restored before the next mutant. A table of caught
# mutants per area is printed at the end (and written to <work>/table.md).
#
# Usage: scripts/mutate.sh [--work DIR] [--timeout SECONDS] [--name NAME]... [AREA ...]
#   AREA       areas to run (default: every tests/mutants/*.txt), e.g. `scripts/mutate.sh camera nn`
#   --work     scratch directory (default: build-mutate/ in the source tree); the tree is copied to
#              <work>/src and built in <work>/build
#   --timeout  seconds allowed for each test run (default 300); a run that times out counts as caught
#   --name     run only the named mutant(s) (repeatable)
#   --check    only validate the lists (every search string occurs exactly once), build nothing
#
# Mutant list format: one mutant per line, four TAB-separated fields
#   <file relative to the source root> TAB <exact search string> TAB <replacement> TAB <short name>
# The search string must occur exactly once in the file (the script stops with an error otherwise).
# In the search and replacement fields, \t and \n stand for a tab and a newline. Consecutive lines
# with the same name are one mutant with several edits (applied together, e.g. in a writer and its reader).
# Lines starting with # are comments, except these optional headers:
#   # build: <targets>      targets to build (default kg_test_<area>)
#   # run: <binaries> [-- <catch args>]   test binaries in build/tests to run (default kg_test_<area>),
#                           optionally followed by `--` and Catch2 arguments (e.g. a tag filter)
# A mutant whose build fails is reported as "invalid" and not counted.
set -euo pipefail

SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
WORK="$SRC/build-mutate"
TIMEOUT=300
CHECK_ONLY=0
NAMES=()
AREAS=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --work) WORK=$2; shift 2 ;;
    --timeout) TIMEOUT=$2; shift 2 ;;
    --name) NAMES+=("$2"); shift 2 ;;
    --check) CHECK_ONLY=1; shift ;;
    -h|--help) sed -n '2,28p' "${BASH_SOURCE[0]}"; exit 0 ;;
    -*) echo "mutate.sh: unknown option $1" >&2; exit 2 ;;
    *) AREAS+=("$1"); shift ;;
  esac
done
LISTS="$SRC/tests/mutants"
if [[ ${#AREAS[@]} -eq 0 ]]; then
  for f in "$LISTS"/*.txt; do AREAS+=("$(basename "$f" .txt)"); done
fi

# python3 does the exact-string work (counting and replacing), which bash cannot do safely for
# arbitrary code. `mutant_tool check|apply LIST ROOT [NAME]`.
mutant_tool() {
  python3 - "$@" <<'PY'
import sys, collections
mode, listfile, root = sys.argv[1], sys.argv[2], sys.argv[3]
want = sys.argv[4] if len(sys.argv) > 4 else None
def unescape(s):
    return s.replace("\\t", "\t").replace("\\n", "\n")
errors = []
mutants = collections.OrderedDict()  # name -> [(lineno, path, search, repl)]; consecutive lines may share a name
last = None
for lineno, line in enumerate(open(listfile, encoding="utf-8"), 1):
    line = line.rstrip("\n")
    if not line.strip() or line.startswith("#"):
        continue
    fields = line.split("\t")
    if len(fields) != 4:
        errors.append(f"{listfile}:{lineno}: expected 4 TAB-separated fields, got {len(fields)}")
        continue
    path, search, repl, name = fields[0], unescape(fields[1]), unescape(fields[2]), fields[3]
    if name in mutants and name != last:
        errors.append(f"{listfile}:{lineno}: mutant name {name} used again (one mutant's edits must be consecutive lines)")
    if search == repl:
        errors.append(f"{listfile}:{lineno}: mutant {name} replaces a string by itself")
    mutants.setdefault(name, []).append((lineno, path, search, repl))
    last = name
for name, edits in mutants.items():
    if mode == "apply" and name != want:
        continue
    texts = {}
    for lineno, path, search, repl in edits:
        if path not in texts:
            try:
                texts[path] = open(f"{root}/{path}", encoding="utf-8").read()
            except OSError as e:
                errors.append(f"{listfile}:{lineno}: mutant {name}: cannot read {path}: {e}")
                continue
        n = texts[path].count(search)
        if n != 1:
            errors.append(f"{listfile}:{lineno}: mutant {name}: search string occurs {n} times in {path} (must be exactly once)")
            continue
        texts[path] = texts[path].replace(search, repl, 1)
    if mode == "list":
        print(name + "\t" + " ".join(dict.fromkeys(e[1] for e in edits)))
    elif mode == "apply" and not errors:
        for path, text in texts.items():
            open(f"{root}/{path}", "w", encoding="utf-8").write(text)
if errors:
    print("\n".join(errors), file=sys.stderr)
    sys.exit(1)
PY
}

header() {  # header <list> <key> <default>
  local v
  v=$(sed -n "s/^# $2: *//p" "$1" | head -n1)
  echo "${v:-$3}"
}

# 1. Validate every list against the pristine tree before building anything.
for area in "${AREAS[@]}"; do
  [[ -f "$LISTS/$area.txt" ]] || { echo "mutate.sh: no list $LISTS/$area.txt" >&2; exit 2; }
  mutant_tool check "$LISTS/$area.txt" "$SRC" || { echo "mutate.sh: invalid mutant list $area.txt" >&2; exit 1; }
done
total=0
for area in "${AREAS[@]}"; do total=$((total + $(mutant_tool list "$LISTS/$area.txt" "$SRC" | wc -l))); done
echo "mutate.sh: ${#AREAS[@]} area(s), $total mutant(s) valid"
[[ $CHECK_ONLY -eq 1 ]] && exit 0

# 2. Scratch copy of the tree (tracked and untracked, not ignored, files) and its own build dir.
# Only files whose content differs from the copy are (re)copied, with a fresh mtime: an earlier
# run's objects are reused where they are still valid, never where they are stale.
mkdir -p "$WORK/src"
(cd "$SRC" && git ls-files --cached --others --exclude-standard -z) |
  while IFS= read -r -d '' f; do
    [[ -f "$SRC/$f" ]] || continue
    if ! cmp -s "$SRC/$f" "$WORK/src/$f"; then
      mkdir -p "$(dirname "$WORK/src/$f")"
      cp "$SRC/$f" "$WORK/src/$f"
    fi
  done
# From here on the lists are read from the copy, so that editing the tree while a run goes on
# cannot mix an old copy with new lists.
LISTS="$WORK/src/tests/mutants"
if [[ ! -f "$WORK/build/CMakeCache.txt" ]]; then
  nice -n 10 cmake -S "$WORK/src" -B "$WORK/build" -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" -DKINEGRAD_BUILD_TESTS=ON -DKINEGRAD_BUILD_TOOLS=ON \
    -DKINEGRAD_BUILD_EXAMPLES=OFF -DKINEGRAD_WERROR=OFF >"$WORK/configure.log" 2>&1 ||
    { echo "mutate.sh: configure failed, see $WORK/configure.log" >&2; exit 1; }
fi

# Results per area (<work>/results/<area>.tsv, replaced when the area runs again); the table at the end
# covers every area that has results, so areas can be run in separate invocations.
mkdir -p "$WORK/results"
LOGS="$WORK/logs"
mkdir -p "$LOGS"

build_targets() {  # build_targets <log> <targets...>
  local log=$1; shift
  local t
  for t in "$@"; do
    nice -n 10 cmake --build "$WORK/build" -j1 --target "$t" >>"$log" 2>&1 || return 1
  done
}

run_tests() {  # run_tests <log> <run spec>; returns 0 all passed, 1 a test failed, 124 timeout
  local log=$1 spec=$2 bins args b rc
  bins=${spec%% -- *}
  args=""
  [[ "$spec" == *" -- "* ]] && args=${spec#* -- }
  for b in $bins; do
    rc=0
    # shellcheck disable=SC2086
    (cd "$WORK/build" && nice -n 10 timeout "$TIMEOUT" "tests/$b" $args) >>"$log" 2>&1 || rc=$?
    [[ $rc -eq 0 ]] || { [[ $rc -eq 124 ]] && return 124; return 1; }
  done
  return 0
}

selected() {
  [[ ${#NAMES[@]} -eq 0 ]] && return 0
  local n
  for n in "${NAMES[@]}"; do [[ "$n" == "$1" ]] && return 0; done
  return 1
}

# 3. Per area: the unmutated tests must pass, then each mutant.
for area in "${AREAS[@]}"; do
  list="$LISTS/$area.txt"
  RESULTS="$WORK/results/$area.tsv"
  : >"$RESULTS"
  build=$(header "$list" build "kg_test_$area")
  run=$(header "$list" run "kg_test_$area")
  # shellcheck disable=SC2086
  if ! build_targets "$LOGS/$area.baseline.log" $build || ! run_tests "$LOGS/$area.baseline.log" "$run"; then
    echo "mutate.sh: $area: the unmutated tests do not build or pass, see $LOGS/$area.baseline.log" >&2
    printf '%s\t%s\t%s\n' "$area" "(baseline)" "baseline-failed" >>"$RESULTS"
    continue
  fi
  while IFS=$'\t' read -r name paths; do
    [[ -n "$name" ]] || continue
    selected "$name" || continue
    log="$LOGS/$area.$name.log"
    : >"$log"
    start=$(date +%s)
    mutant_tool apply "$list" "$WORK/src" "$name" >/dev/null
    # shellcheck disable=SC2086
    if ! build_targets "$log" $build; then
      outcome=invalid
    else
      rc=0
      run_tests "$log" "$run" || rc=$?
      case $rc in
        0) outcome=survived ;;
        124) outcome=caught-timeout ;;
        *) outcome=caught ;;
      esac
    fi
    for path in $paths; do cp "$SRC/$path" "$WORK/src/$path"; done  # restore
    printf '%s\t%s\t%s\t%ss\n' "$area" "$name" "$outcome" "$(( $(date +%s) - start ))" | tee -a "$RESULTS"
  done < <(mutant_tool list "$list" "$SRC")
done

# 4. The table.
cat "$WORK"/results/*.tsv >"$WORK/results.tsv"
python3 - "$WORK/results.tsv" "$WORK/table.md" <<'PY'
import sys, collections
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
areas = collections.OrderedDict()
for r in rows:
    a = areas.setdefault(r[0], collections.Counter())
    a[r[2].split("-")[0]] += 1
out = ["| area | mutants | caught | survived | invalid (did not build) |", "|---|---|---|---|---|"]
tc = ts = ti = 0
for name, c in areas.items():
    if c["baseline"]:
        out.append(f"| {name} | baseline failed | | | |")
        continue
    n = c["caught"] + c["survived"]
    out.append(f"| {name} | {n} | {c['caught']} | {c['survived']} | {c['invalid']} |")
    tc += c["caught"]; ts += c["survived"]; ti += c["invalid"]
n = tc + ts
pct = f"{100.0 * tc / n:.1f} %" if n else "-"
out.append(f"| **total** | {n} | {tc} ({pct}) | {ts} | {ti} |")
surv = [f"{r[0]}/{r[1]}" for r in rows if r[2] == "survived"]
out.append("")
out.append("survived: " + (", ".join(surv) if surv else "none"))
text = "\n".join(out)
print(text)
open(sys.argv[2], "w").write(text + "\n")
PY
