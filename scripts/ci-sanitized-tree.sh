#!/usr/bin/env bash
# Configures the one sanitized tree that the asan and fuzz CI stages share: clang-14, Debug at
# -O1 -g1 (PRIMER_ASSERT, Eigen's index checks and libstdc++'s _GLIBCXX_ASSERTIONS stay on),
# ASan + UBSan on every target, libFuzzer coverage instrumentation (PRIMER_FUZZ), tests on,
# benchmarks off. One tree instead of two (gcc ASan for the suite, clang for the fuzzers) halves
# the sanitized compile, which was most of CI's time: both stages then build in it and the
# second finds its objects already built.
#
#   scripts/ci-sanitized-tree.sh DIR     configure DIR (safe to re-run); prints nothing
# Knobs: PRIMER_FUZZ_CXX (default clang++-14), PRIMER_CMAKE_ARGS (extra cmake arguments).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir=$1
cxx="${PRIMER_FUZZ_CXX:-clang++-14}"
command -v "$cxx" >/dev/null || {
  echo "ci-sanitized-tree: $cxx not found (scripts/ci-deps.sh installs clang-14)" >&2
  exit 1
}
# shellcheck disable=SC2086
cmake -S "$here" -B "$build_dir" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" -DPRIMER_FUZZ=ON -DPRIMER_BUILD_TESTS=ON \
  -DPRIMER_BUILD_BENCHMARKS=OFF ${PRIMER_CMAKE_ARGS:-} >/dev/null
