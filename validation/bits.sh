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
# (`seconds`, `started_utc`, the timing block, summary.md's "thread time" clause), the
# version and commit a build records, and the checksums in files.json of the files that
# hold them (manifest.json, report.html, summary.md). Exit 0 when everything else is
# identical; otherwise the differing files are listed and the exit code is 1.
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

# Everything that is not a result: times, dates, the build's version and commit.
normalise() {
  sed -E \
    -e 's/("(seconds|started_utc|finished_utc|decimate|simulate|spectral|ridemap_version|git|commit|built)"|&quot;(seconds|started_utc|finished_utc|decimate|simulate|spectral|ridemap_version|git|commit|built)&quot;): [^,}]*/\1: _/g' \
    -e 's/thread time [^;)]*\([^)]*\)/thread time _/g' \
    -e 's/thread time [0-9.]+ s[^;)|]*/thread time _/g' \
    "$1"
}

# files.json without the entries of the files that hold times.
files_json() {
  python3 -c 'import json, sys
d = json.load(open(sys.argv[1]))
for k in list(d.get("files", {})):
    if k.rsplit("/", 1)[-1] in ("manifest.json", "report.html", "summary.md"):
        del d["files"][k]
print(json.dumps(d, sort_keys=True, indent=1))' "$1"
}

echo "old: $old"; echo "new: $new"; echo "work: $work"
run_all "$old" "$work/old"
run_all "$new" "$work/new"

status=0
while IFS= read -r f; do
  a="$work/old/$f" b="$work/new/$f"
  if [ ! -e "$b" ]; then echo "only in old: $f"; status=1; continue; fi
  cmp -s "$a" "$b" && continue
  case "$f" in
    */files.json) # the checksums of the files that hold times may differ; no other
      if ! diff -q <(files_json "$a") <(files_json "$b") >/dev/null; then
        echo "differs: $f"; status=1
      fi ;;
    *.json|*.html|*.md|stdout.*|stderr.*)
      if ! diff -q <(normalise "$a") <(normalise "$b") >/dev/null; then
        echo "differs: $f"; status=1
      fi ;;
    *) echo "differs: $f"; status=1 ;;
  esac
done < <(cd "$work/old" && find . -type f | sed 's|^\./||' | sort)
while IFS= read -r f; do
  [ -e "$work/old/$f" ] || { echo "only in new: $f"; status=1; }
done < <(cd "$work/new" && find . -type f | sed 's|^\./||' | sort)

n=$(cd "$work/old" && find . -type f | wc -l)
if [ "$status" = 0 ]; then echo "bits: $n files identical (times and build ids aside)"; fi
exit "$status"
