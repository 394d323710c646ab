#!/usr/bin/env bash
# Installs the Debian 12 packages primer needs (only the missing ones) and configures + builds
# a Release tree in build/ (or $PRIMER_BUILD_DIR). Safe to run any number of times.
#
#   scripts/setup.sh            install what is missing, configure, build
#   scripts/setup.sh --no-build install only
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${PRIMER_BUILD_DIR:-$here/build}"

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libceres-dev libsuitesparse-dev libgoogle-glog-dev libgflags-dev
  libnlopt-dev libnlopt-cxx-dev libboost-program-options-dev libyaml-cpp-dev
  nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev gnuplot-nox
  # The independent-engine cross-check of the plant (tests/plant/mujoco_crosscheck_test.cc).
  libmujoco-dev
  # The IPOPT peer of the MPC solver (src/control/ipopt_solver.h; optional at configure time).
  coinor-libipopt-dev
  # Distributed design studies under mpirun (src/study/mpi_transport.h; optional at configure
  # time) and the CI test that runs a 2-rank study on loopback.
  libopenmpi-dev openmpi-bin
)

"$here/scripts/install-packages.sh" setup "${packages[@]}"

[ "${1:-}" = "--no-build" ] && exit 0

cmake -S "$here" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release ${PRIMER_CMAKE_ARGS:-} >/dev/null
cmake --build "$build_dir" --parallel "$(nproc)"
echo "setup: built $build_dir"
