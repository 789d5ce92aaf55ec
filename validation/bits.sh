#!/usr/bin/env bash
# Same seed, same bits, across a change: runs one set of commands with two `ridemap`
# binaries (an old build and a new one) and compares every output byte for byte.
#
#   validation/bits.sh OLD_BINARY NEW_BINARY [WORK_DIR]
#
# The commands cover the white road (Euler and RK4), an ISO 8608 class, a speed sweep,
# precision-targeted sampling, variance reduction, refinement, `simulate`, `analytic`,
# `optimize` and `bounds`, shards and merge. Each binary runs them in its own directory
# with the same relative `--out` names, so that paths recorded in the outputs agree. The
# only parts set aside are the ones that are not results: wall and thread times
# (`seconds`, `started_utc`, timing blocks, summary.md's "thread time" clause, a work
# unit's seal over them), the version and commit a build records, the work directory in
# printed paths and the command line, files.json's sizes and checksums (the files it lists
# are compared themselves); report.html's manifest and file list are compared as those
# files (and its navigation line is set aside with them). Keys a change adds on purpose are named in BITS_IGNORE_KEYS
# (e.g. `BITS_IGNORE_KEYS=formats`). Exit 0 when everything else is identical; otherwise
# the differing files are listed and the exit code is 1.
set -uo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
work=${3:-$(mktemp -d)}
mkdir -p "$work"
printf 'integrator = "rk4"\n' >"$work/rk4.toml"

small=(--points 7 --runs 2 --duration 30)
commands=(
  "map ${small[*]} --out white"
  "map ${small[*]} --config ../rk4.toml --controllers passive,skyhook,hybrid --out rk4"
  "map ${small[*]} --road iso8608:C --controllers passive,skyhook,active-lqr --out classc"
  "map ${small[*]} --road iso8608:B --speed 50km/h,90km/h --controllers passive --out sweep"
  "map --points 5 --duration 30 --precision 20% --max-runs 8 --controllers passive,groundhook --out precise"
  "map --points 7 --runs 3 --duration 30 --variance-reduction control-variate --out cv"
  "map --points 5 --runs 2 --duration 20 --controllers passive,skyhook --refine --out refined"
  "map ${small[*]} --shard 0/2 --out shard0"
  "map ${small[*]} --shard 1/2 --out shard1"
  "merge shard0 shard1 --out merged"
  "simulate --ks 2e4 --cs 1.5e3 --runs 3 --duration 60 --json"
  "simulate --ks 2e4 --cs 1.5e3 --runs 3 --duration 60 --road iso8608:C --control skyhook --json"
  "simulate --ks 2e4 --cs 1.5e3 --runs 3 --duration 60 --road iso8608:C --control active-lqr --json"
  "analytic --ks 2e4 --cs 1.5e3 --json"
  "analytic --ks 2e4 --cs 1.5e3 --road iso8608:C --json"
  "optimize --control passive --objective roadhold --exact --json"
  "optimize --control skyhook --objective rms_h1 --points 5 --runs 2 --duration 20 --final-runs 4 --json"
  "bounds --control skyhook --ks 2e4 --cs 1.5e3 --floors 0.25,0.5,2 --ceilings 1.5,2,2 --runs 2 --duration 20 --out bounds"
)

run_all() {
  local bin=$1 dir=$2 i=0
  rm -rf "$dir"; mkdir -p "$dir"
  for c in "${commands[@]}"; do
    i=$((i + 1))
    # shellcheck disable=SC2086
    (cd "$dir" && { "$bin" --threads 2 $c >"stdout.$i" 2>"stderr.$i"; echo $? >"status.$i"; }) || true
  done
}

echo "old: $old"; echo "new: $new"; echo "work: $work"
# BITS_COMPARE_ONLY=1 compares the outputs of an earlier call in WORK_DIR again.
if [ "${BITS_COMPARE_ONLY:-0}" != 1 ]; then
  run_all "$old" "$work/old"
  run_all "$new" "$work/new"
fi
status=0

python3 - "$work" <<'PY' || status=1
import json, os, re, sys

work = sys.argv[1]
# Keys that are not results: times, dates, the build's version and commit, the seal of
# a work unit (a checksum over its times). BITS_IGNORE_KEYS adds keys a change introduced.
volatile = {"seconds", "started_utc", "finished_utc", "timing", "thread_seconds",
            "ridemap_version", "git_commit", "command_line", "checksum"}
volatile |= set(filter(None, os.environ.get("BITS_IGNORE_KEYS", "").split(",")))

def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in volatile}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v

def text(path, side):
    t = open(path, encoding="utf-8", errors="replace").read()
    t = t.replace(os.path.join(work, side), "WORK")
    t = re.sub(r"thread time [^;)|\n]*", "thread time _", t)
    t = re.sub(r" in [0-9.]+ s\b", " in _ s", t)
    return t

def same(rel):
    a, b = (os.path.join(work, side, rel) for side in ("old", "new"))
    if open(a, "rb").read() == open(b, "rb").read():
        return True
    name = os.path.basename(rel)
    if name == "files.json":  # the files it lists are compared one by one
        return sorted(json.load(open(a))["files"]) == sorted(json.load(open(b))["files"])
    if name.endswith(".json") or name.startswith("stdout."):
        try:
            return strip(json.loads(text(a, "old"))) == strip(json.loads(text(b, "new")))
        except ValueError:  # a table or a file list: lines, in any order
            return sorted(text(a, "old").splitlines()) == sorted(text(b, "new").splitlines())
    if name == "report.html":  # its manifest and file list are compared as files
        cut = lambda t: re.sub(r"\s+", " ", re.sub(
            r'<section id="(manifest|files)">.*?</section>|<nav>.*?</nav>', "", t, flags=re.S))
        return cut(text(a, "old")) == cut(text(b, "new"))
    if name.endswith(".md") or name.startswith("stderr."):
        return text(a, "old") == text(b, "new")
    return False

files = lambda side: {os.path.relpath(os.path.join(d, f), os.path.join(work, side))
                      for d, _, fs in os.walk(os.path.join(work, side)) for f in fs}
old, new = files("old"), files("new")
bad = [f"only in old: {f}" for f in sorted(old - new)] + [f"only in new: {f}" for f in sorted(new - old)]
bad += [f"differs: {f}" for f in sorted(old & new) if not same(f)]
print("\n".join(bad))
sys.exit(1 if bad else 0)
PY
n=$(cd "$work/old" && find . -type f | wc -l)
if [ "$status" = 0 ]; then echo "bits: $n files identical (times and build ids aside)"; fi
exit "$status"
