#!/usr/bin/env bash
# Sets everything up and runs primer's main job: the default design study studies/default.yaml
# on the Aerobat (three primer sites per wing chosen among six, plus six linkage lengths; the
# finalists flown in closed loop with the MPC, against the paper's sites), on every core. Outputs go to reports/default/:
# evaluations.jsonl, best.yaml, best_plant.yaml, summary.json and report.html.
# A study interrupted (Ctrl-C, a kill) continues where it stopped when run.sh runs again
# (--resume; a finished study is run afresh).
#
# Knobs (for CI, scripts/ci-run.sh): PRIMER_BUILD_DIR (the built tree, default build/),
# PRIMER_SKIP_SETUP=1 (use the built tree as it is: no packages, no build),
# PRIMER_REPORTS_DIR (where the outputs go instead of reports/default/). Extra arguments go to
# primer study (e.g. --jobs 1).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${PRIMER_BUILD_DIR:-$here/build}"
if [ "${PRIMER_SKIP_SETUP:-0}" != 1 ]; then "$here/scripts/setup.sh"; fi
out="${PRIMER_REPORTS_DIR:-$here/reports/default}"
primer="$build_dir/src/cli/primer"
# The main job before the study runner (gait, sensitivity, trim, simulate) wrote its own
# files here; primer study refuses a directory holding files it did not write, so a directory
# holding exactly that earlier layout is moved aside (kept, not deleted) with a message.
if [ -d "$out" ] && [ ! -e "$out/.primer-study" ] && [ -f "$out/gait_summary.json" ]; then
  old_layout=1
  for entry in "$out"/* "$out"/.[!.]*; do
    [ -e "$entry" ] || continue
    case "$(basename "$entry")" in
      gait.csv | gait_summary.json | sensitivity | simulate | trim | .sensitivity.primer-lock | \
        .simulate.primer-lock | .trim.primer-lock) ;;
      *) old_layout=0 ;;
    esac
  done
  if [ "$old_layout" = 1 ]; then
    aside="$out.before-study-$(date +%Y%m%d-%H%M%S)"
    mv "$out" "$aside"
    echo "run: $out held the earlier main job's outputs (gait, sensitivity, trim, simulate); moved to $aside"
  fi
fi
resume=()
# An unfinished study of ours there is continued; anything else is left to primer study to
# judge (a finished one is replaced, foreign files are refused).
if [ -f "$out/.primer-study" ] && ! grep -q '"complete": true' "$out/.primer-study"; then
  resume=(--resume)
fi
# Every core unless the caller says how many (primer study refuses an option given twice).
jobs=(--jobs "$(nproc)")
for arg in "$@"; do
  case "$arg" in
    --jobs | --jobs=*) jobs=() ;;
    --resume) resume=() ;;
  esac
done
"$primer" study "$here/studies/default.yaml" --out "$out" "${jobs[@]}" "${resume[@]}" "$@"
echo "run: open $out/report.html (the best design: $out/best.yaml)"
