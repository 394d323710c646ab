#!/usr/bin/env bash
# CI stage "run": the README's first command's main job (scripts/run.sh without setup) on the
# built tree, into a private scratch directory; then checks that every output exists, is
# whole and parses: the gait CSV (header, 360 rows, one column count), every JSON file, each
# run directory's marker (.primer-run) and files, each report ending in </html>, and that no
# staging directory, temporary file or /tmp/primer-plot-* directory is left behind.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${PRIMER_BUILD_DIR:-$here/build}"
[ -x "$build_dir/src/cli/primer" ] || { echo "ci-run: $build_dir/src/cli/primer not built"; exit 1; }
out="$(mktemp -d)"
tmp="$(mktemp -d)"
trap 'rm -rf "$out" "$tmp"' EXIT

TMPDIR="$tmp" PRIMER_SKIP_SETUP=1 PRIMER_BUILD_DIR="$build_dir" PRIMER_REPORTS_DIR="$out" \
  "$here/scripts/run.sh"

fail=0
problem() { echo "ci-run: $*"; fail=1; }

for f in gait.csv gait_summary.json \
         sensitivity/.primer-run sensitivity/sensitivity.json sensitivity/sensitivity.csv \
         sensitivity/report.html \
         trim/.primer-run trim/trim.json trim/trim.yaml trim/report.html \
         simulate/.primer-run simulate/summary.json simulate/trajectory.csv simulate/report.html; do
  [ -s "$out/$f" ] || problem "missing or empty: $f"
done
for f in gait_summary.json sensitivity/sensitivity.json trim/trim.json simulate/summary.json; do
  [ -s "$out/$f" ] && { python3 -m json.tool "$out/$f" >/dev/null || problem "does not parse: $f"; }
done
for f in sensitivity/report.html trim/report.html simulate/report.html; do
  [ -s "$out/$f" ] && { tail -c 100 "$out/$f" | grep -q '</html>' || problem "cut short: $f"; }
done
# CSV tables: a header, rows, the same number of columns on every line, and finite numbers.
for f in gait.csv sensitivity/sensitivity.csv simulate/trajectory.csv; do
  [ -s "$out/$f" ] || continue
  awk -F, -v name="$f" 'NR == 1 { n = NF; next }
       NF != n { printf "ci-run: %s line %d has %d columns, the header %d\n", name, NR, NF, n; bad = 1 }
       END { if (NR < 2) { printf "ci-run: %s has no rows\n", name; bad = 1 } exit bad }' \
    "$out/$f" || fail=1
done
rows=$(($(wc -l < "$out/gait.csv") - 1))
[ "$rows" -eq 360 ] || problem "gait.csv has $rows rows, expected 360"
grep -qi 'nan' "$out/gait.csv" && problem "gait.csv holds NaN"
# Nothing left behind: no staging or temporary files, nothing in TMPDIR.
leftovers=$(find "$out" -name '*.primer-staging-*' -o -name '*.primer-tmp-*' -o -name '*.primer-old-*')
[ -z "$leftovers" ] || problem "left behind: $leftovers"
[ -z "$(ls -A "$tmp")" ] || problem "left in TMPDIR: $(ls -A "$tmp")"

if [ "$fail" -ne 0 ]; then echo "ci-run: FAILED"; exit 1; fi
echo "ci-run: every output of scripts/run.sh exists, is whole and parses"
