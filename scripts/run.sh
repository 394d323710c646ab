#!/usr/bin/env bash
# Sets everything up and runs primer's main job on its built-in default.
# Today that is the Aerobat armwing gait (primer gait); once studies/default.yaml exists it is
# the default design study. Outputs go to reports/default/.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${PRIMER_BUILD_DIR:-$here/build}"
"$here/scripts/setup.sh"
out="$here/reports/default"
mkdir -p "$out"
primer="$build_dir/src/cli/primer"
if [ -f "$here/studies/default.yaml" ]; then
  "$primer" study "$here/studies/default.yaml" --out "$out" "$@"
else
  "$primer" gait --mechanism aerobat --out "$out/gait.csv" --summary "$out/gait_summary.json" "$@"
  echo "run: wrote $out/gait.csv and $out/gait_summary.json"
  cat "$out/gait_summary.json"
fi
