#!/usr/bin/env bash
# CI stage: builds the libFuzzer targets of tests/fuzz/ with clang-14 (ASan + UBSan, coverage
# instrumentation; the tree $PRIMER_FUZZ_BUILD_DIR, default build-fuzz/, that it shares with the
# asan stage: scripts/ci-sanitized-tree.sh) and runs each for a
# bounded time from its committed corpus (tests/fuzz/corpus/<name>/, regressions/<name>/ and
# any extra seed folders). A crash, sanitizer report, uncaught non-primer exception, leak, hang
# (> PRIMER_FUZZ_TIMEOUT s on one input) or out-of-memory input fails the stage, and the input
# is copied into tests/fuzz/regressions/<name>/, where the ctest test fuzz_replay.<name> replays
# it in every build: commit it together with the fix.
#
#   scripts/ci-fuzz.sh                         every target, PRIMER_FUZZ_SECONDS (30) each
#   PRIMER_FUZZ_SECONDS=600 scripts/ci-fuzz.sh mechanism    one target, longer
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${PRIMER_FUZZ_BUILD_DIR:-$here/build-fuzz}"
seconds="${PRIMER_FUZZ_SECONDS:-30}"
per_input_timeout="${PRIMER_FUZZ_TIMEOUT:-10}"
jobs="${PRIMER_JOBS:-2}"
only=("$@")

# Debug at -O1 -g1: assertions (PRIMER_ASSERT, Eigen, _GLIBCXX_ASSERTIONS) stay on while fuzzing.
"$here/scripts/ci-sanitized-tree.sh" "$build_dir"
cmake --build "$build_dir" --target primer_fuzz --parallel "$jobs"

export ASAN_OPTIONS="halt_on_error=1:print_stacktrace=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"

cd "$here"  # relative paths inside inputs resolve from the source root (as in fuzz_replay.*)
failed=()
summary=()
while read -r name exe dict corpus regressions seeds; do
  [ -n "$name" ] || continue
  if [ ${#only[@]} -gt 0 ] && ! printf '%s\n' "${only[@]}" | grep -qx "$name"; then
    continue
  fi
  work="$build_dir/fuzz-work/$name"          # new inputs found this run (not committed)
  artifacts="$build_dir/fuzz-artifacts/$name"
  log="$build_dir/fuzz-$name.log"
  rm -rf "$work" "$artifacts"
  mkdir -p "$work" "$artifacts"
  args=(-max_total_time="$seconds" -timeout="$per_input_timeout" -rss_limit_mb=2048
        -print_final_stats=1 -artifact_prefix="$artifacts/")
  [ "$dict" = "-" ] || args+=(-dict="$dict")
  echo "-- fuzz $name: ${seconds} s, ${per_input_timeout} s per input ($exe)"
  rc=0
  # shellcheck disable=SC2086  # $seeds: space-separated folders from fuzz_targets.txt
  "$exe" "${args[@]}" "$work" "$corpus" "$regressions" $seeds </dev/null >"$log" 2>&1 || rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1 || true)
  cov=$( (grep -o 'cov: [0-9]*' "$log" || true) | tail -n 1 | awk '{print $2}')
  # Findings: crash-, timeout-, oom- and leak- files (not slow-unit- notes).
  found=$(find "$artifacts" -type f \( -name 'crash-*' -o -name 'timeout-*' -o -name 'oom-*' \
          -o -name 'leak-*' \) | wc -l)
  if [ "$rc" -eq 0 ] && [ "$found" -eq 0 ]; then
    echo "   ok: ${runs:-?} inputs run, coverage ${cov:-?} edges, $(ls "$work" | wc -l) new corpus inputs"
    summary+=("$name ok ${runs:-?}")
    continue
  fi
  failed+=("$name")
  summary+=("$name FAIL ${runs:-?}")
  echo "   FAIL (exit $rc): libFuzzer report:"
  # The report without libFuzzer's progress lines, at most 80 lines.
  grep -v -E '^(#[0-9]+|INFO:|\[|Dictionary:|MERGE|\s+NEW_FUNC)' "$log" | head -n 80 | sed 's/^/   | /' || true
  mkdir -p "$here/tests/fuzz/regressions/$name"
  for f in "$artifacts"/crash-* "$artifacts"/timeout-* "$artifacts"/oom-* "$artifacts"/leak-*; do
    [ -f "$f" ] || continue
    dest="$here/tests/fuzz/regressions/$name/$(basename "$f")"
    cp "$f" "$dest"
    echo "   input saved as ${dest#"$here"/} ($(wc -c <"$f") bytes)"
    echo "   reproduce: $exe $dest"
  done
  echo "   full log: $log"
  echo "   The ctest test fuzz_replay.$name now replays it; fix the bug and commit the input."
done <"$build_dir/fuzz_targets.txt"

if [ ${#summary[@]} -eq 0 ]; then
  echo "ci-fuzz: no fuzz target ran (asked for: ${only[*]:-all}; see $build_dir/fuzz_targets.txt)"
  exit 1
fi
echo "fuzz summary:"
for line in "${summary[@]}"; do
  printf '   %-12s %-5s %s inputs\n' $line
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "ci-fuzz: FAILED: ${failed[*]}"
  exit 1
fi
echo "ci-fuzz: ok"
