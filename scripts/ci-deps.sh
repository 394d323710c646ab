#!/usr/bin/env bash
# Installs the extra Debian 12 packages that the CI quality stages need (only the missing ones):
# clang-14 + libclang-rt-14-dev (libFuzzer, scripts/ci-fuzz.sh) and valgrind
# (benchmarks/track). libmujoco-dev (the plant's MuJoCo cross-check) comes with setup.sh.
# scripts/setup.sh installs everything the build itself needs.
set -euo pipefail

packages=(clang-14 libclang-rt-14-dev valgrind python3)

"$(dirname "${BASH_SOURCE[0]}")/install-packages.sh" ci-deps "${packages[@]}"
