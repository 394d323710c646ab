#!/usr/bin/env bash
# Installs the extra Debian 12 packages that the CI quality stages need (only the missing ones):
# clang-14 + libclang-rt-14-dev (libFuzzer, scripts/ci-fuzz.sh) and valgrind
# (benchmarks/track), libmujoco-dev (the plant's MuJoCo cross-check, skipped without it).
# scripts/setup.sh installs everything the build itself needs.
set -euo pipefail

packages=(clang-14 libclang-rt-14-dev valgrind python3 libmujoco-dev)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "ci-deps: all packages present (${packages[*]})"
  exit 0
fi
echo "ci-deps: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
"${sudo_cmd[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends \
  "${missing[@]}"
