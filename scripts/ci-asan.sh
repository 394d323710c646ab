#!/usr/bin/env bash
# CI stage: the whole ctest suite under AddressSanitizer + UndefinedBehaviorSanitizer.
#
# Runs in the sanitized tree it shares with the fuzz stage (scripts/ci-sanitized-tree.sh:
# clang-14, Debug at -O1 -g1, ASan + UBSan + coverage instrumentation; $PRIMER_ASAN_BUILD_DIR,
# default build-fuzz/): PRIMER_ASSERT, Eigen's index checks and libstdc++'s _GLIBCXX_ASSERTIONS
# stay on, at a speed the numerical tests can live with. Builds every target there (tests and
# fuzzers), so scripts/ci-fuzz.sh then builds nothing. Every sanitizer report is fatal (-fno-sanitize-recover=all, halt_on_error=1), so any
# report fails its test and this script. Benchmarks are not built here.
#
#   scripts/ci-asan.sh            configure, build, run every test
#   PRIMER_JOBS=1 scripts/ci-asan.sh
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${PRIMER_ASAN_BUILD_DIR:-${PRIMER_FUZZ_BUILD_DIR:-$here/build-fuzz}}"
jobs="${PRIMER_JOBS:-2}"

"$here/scripts/ci-sanitized-tree.sh" "$build_dir"
cmake --build "$build_dir" --parallel "$jobs"

export ASAN_OPTIONS="halt_on_error=1:print_stacktrace=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1:strict_init_order=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
# Tests labelled "slow" (the Aerobat trims: ~10 s each in Release, minutes under ASan) run in
# the Release test stage only.
ctest --test-dir "$build_dir" --output-on-failure --parallel "$jobs" --timeout 900 -LE slow
