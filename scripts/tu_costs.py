#!/usr/bin/env python3
"""Compile every translation unit of a configured build ONE AT A TIME and report its cost.

Usage: scripts/tu_costs.py BUILD_DIR [--match REGEX] [--out FILE.tsv]

BUILD_DIR must have been configured with -DCMAKE_EXPORT_COMPILE_COMMANDS=ON (any flags, e.g. the
ASan flags of .ci/run). Each TU is compiled with its exact command under
`nice -n 10 /usr/bin/time -f '%U %S %M'`; the object goes to a scratch file, the build dir is not
touched. Prints (and appends to FILE.tsv as it goes) one line per TU:
    file  user_s  sys_s  peak_rss_MB
sorted by user CPU at the end. A TU that fails to compile is reported with status FAILED.
"""
import argparse, json, os, re, shlex, subprocess, sys, tempfile

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build_dir")
    ap.add_argument("--match", default=r"/(tests/test_|examples/|tools/)[^/]*\.cpp$")
    ap.add_argument("--out")
    a = ap.parse_args()
    with open(os.path.join(a.build_dir, "compile_commands.json")) as f:
        entries = json.load(f)
    seen, todo = set(), []
    for e in entries:  # one command per source file (kg_test_<area> duplicates kinegrad_tests)
        if re.search(a.match, e["file"]) and e["file"] not in seen:
            seen.add(e["file"])
            todo.append(e)
    rows = []
    out = open(a.out, "a") if a.out else None
    with tempfile.TemporaryDirectory() as tmp:
        for e in todo:
            args = shlex.split(e["command"]) if "command" in e else list(e["arguments"])
            if "-o" in args:
                args[args.index("-o") + 1] = os.path.join(tmp, "tu.o")
            tf = os.path.join(tmp, "time.txt")
            cmd = ["nice", "-n", "10", "/usr/bin/time", "-f", "%U %S %M", "-o", tf] + args
            r = subprocess.run(cmd, cwd=e["directory"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
            u, s, m = open(tf).read().split()[-3:]
            row = (os.path.relpath(e["file"], os.path.dirname(os.path.abspath(a.build_dir.rstrip("/")))),
                   float(u), float(s), int(m) / 1024.0, "ok" if r.returncode == 0 else "FAILED")
            rows.append(row)
            line = "%s\t%.1f\t%.1f\t%.0f\t%s" % row
            print(line, flush=True)
            if out:
                out.write(line + "\n"); out.flush()
    print("\n# sorted by user CPU seconds")
    for row in sorted(rows, key=lambda r: -r[1]):
        print("%-40s %8.1f s user %6.1f s sys %7.0f MB  %s" % row)
    print("# total user CPU: %.0f s" % sum(r[1] for r in rows))

if __name__ == "__main__":
    sys.exit(main())
