#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh) and runs the whole test suite through ctest.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${PRIMER_BUILD_DIR:-$here/build}"
"$here/scripts/setup.sh"
ctest --test-dir "$build_dir" --output-on-failure --parallel "$(nproc)" --timeout 600
