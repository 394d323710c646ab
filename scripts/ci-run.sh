#!/usr/bin/env bash
# CI stage "run": the README's first command's main job (scripts/run.sh without setup: the
# default design study) on the built tree, into a private scratch directory; then checks that
# every output exists, is whole and parses: the study marker says complete, every line of
# evaluations.jsonl is one JSON record with a unique (kind, task, index), summary.json parses
# and counts the same evaluations, best.yaml is a mechanism file `primer gait` accepts and
# best_plant.yaml a plant `primer sensitivity` accepts, report.html ends in </html> and
# `primer report` rebuilds it from the files alone; and that no temporary file, gnuplot
# directory or anything in TMPDIR is left behind.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${PRIMER_BUILD_DIR:-$here/build}"
primer="$build_dir/src/cli/primer"
[ -x "$primer" ] || { echo "ci-run: $primer not built"; exit 1; }
out="$(mktemp -d)"
tmp="$(mktemp -d)"
trap 'rm -rf "$out" "$tmp"' EXIT

TMPDIR="$tmp" PRIMER_SKIP_SETUP=1 PRIMER_BUILD_DIR="$build_dir" PRIMER_REPORTS_DIR="$out/default" \
  "$here/scripts/run.sh"

fail=0
problem() { echo "ci-run: $*"; fail=1; }
dir="$out/default"

for f in .primer-study evaluations.jsonl summary.json best.yaml best_plant.yaml report.html; do
  [ -s "$dir/$f" ] || problem "missing or empty: $f"
done
python3 - "$dir" <<'PY' || fail=1
import json, sys
d = sys.argv[1]
bad = False
def problem(text):
    global bad
    print("ci-run: " + text)
    bad = True
marker = json.load(open(d + "/.primer-study"))
if marker.get("complete") is not True:
    problem(".primer-study does not say complete")
keys, screening = set(), 0
with open(d + "/evaluations.jsonl") as log:
    text = log.read()
if not text.endswith("\n"):
    problem("evaluations.jsonl does not end with a newline (a torn last line)")
for number, line in enumerate(text.splitlines(), 1):
    try:
        r = json.loads(line)
    except ValueError:
        problem("evaluations.jsonl:%d does not parse" % number)
        continue
    key = (r["kind"], r["task"], r["index"])
    if key in keys:
        problem("evaluations.jsonl:%d repeats %s" % (number, key))
    keys.add(key)
    if r["status"] != "ok" and not r["reason"]:
        problem("evaluations.jsonl:%d failed without a reason" % number)
    screening += r["kind"] == "screening"
summary = json.load(open(d + "/summary.json"))
if summary["counts"]["evaluations"] != screening:
    problem("summary.json counts %d evaluations, the log holds %d"
            % (summary["counts"]["evaluations"], screening))
if summary.get("best") is None:
    problem("summary.json names no best design")
sys.exit(1 if bad else 0)
PY
tail -c 100 "$dir/report.html" | grep -q '</html>' || problem "cut short: report.html"
"$primer" gait --mechanism "$dir/best.yaml" --out "$tmp/gait.csv" >/dev/null ||
  problem "primer gait does not accept best.yaml"
rm -f "$tmp/gait.csv"
"$primer" sensitivity --plant "$dir/best_plant.yaml" --out "$tmp/sens" >/dev/null 2>&1 ||
  problem "primer sensitivity does not accept best_plant.yaml"
rm -rf "$tmp/sens" "$tmp/.sens.primer-lock"
cp "$dir/report.html" "$out/report.before.html"
"$primer" report "$dir" >/dev/null || problem "primer report failed"
cmp -s "$dir/report.html" "$out/report.before.html" ||
  problem "primer report did not rebuild the same report.html"
rm -f "$out/report.before.html"
# Nothing left behind: no temporary files or gnuplot directories, nothing in TMPDIR.
leftovers=$(find "$out" -name '*.primer-staging-*' -o -name '*.primer-tmp-*' -o -name '*.primer-old-*' \
            -o -name 'primer-plot-*')
[ -z "$leftovers" ] || problem "left behind: $leftovers"
[ -z "$(ls -A "$tmp")" ] || problem "left in TMPDIR: $(ls -A "$tmp")"

if [ "$fail" -ne 0 ]; then echo "ci-run: FAILED"; exit 1; fi
echo "ci-run: every output of scripts/run.sh (the default study) exists, is whole and parses"
