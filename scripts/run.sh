#!/usr/bin/env bash
# Sets everything up and runs primer's main job on its built-in default, the Aerobat.
# Until the design-study runner exists (studies/default.yaml), that is the Aerobat's gait, its
# primer-site sensitivity ranking, its trimmed periodic orbit with the Floquet multipliers and a
# one-second open-loop flight of the full plant; once
# studies/default.yaml exists it is the default design study. Outputs go to reports/default/.
#
# Knobs (for CI, scripts/ci-run.sh): PRIMER_BUILD_DIR (the built tree, default build/),
# PRIMER_SKIP_SETUP=1 (use the built tree as it is: no packages, no build),
# PRIMER_REPORTS_DIR (where the outputs go instead of reports/default/).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${PRIMER_BUILD_DIR:-$here/build}"
if [ "${PRIMER_SKIP_SETUP:-0}" != 1 ]; then "$here/scripts/setup.sh"; fi
out="${PRIMER_REPORTS_DIR:-$here/reports/default}"
mkdir -p "$out"
primer="$build_dir/src/cli/primer"
if [ -f "$here/studies/default.yaml" ]; then
  "$primer" study "$here/studies/default.yaml" --out "$out" "$@"
else
  "$primer" gait --mechanism aerobat --out "$out/gait.csv" --summary "$out/gait_summary.json"
  "$primer" sensitivity --plant aerobat --sites all --out "$out/sensitivity"
  "$primer" trim --plant aerobat --out "$out/trim"
  # The open loop from the reference condition tumbles (README, "Known model behaviour"): the
  # run is reported not usable (exit 1) but writes all its outputs, which the main job keeps.
  status=0
  "$primer" simulate --plant aerobat --controller none --duration 1 --out "$out/simulate" ||
    status=$?
  [ "$status" -le 1 ] || exit "$status"
  echo "run: wrote $out/gait.csv, $out/gait_summary.json, $out/sensitivity/, $out/trim/ and $out/simulate/"
fi
