#!/usr/bin/env bash
# Installs every build, test and plotting dependency of demfem from Debian 12 packages.
set -euo pipefail
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
  build-essential cmake ninja-build pkg-config git \
  libdeal.ii-dev libcgal-dev libgmp-dev libmpfr-dev libboost-dev \
  petsc-dev libopenmpi-dev openmpi-bin \
  gmsh libgmsh-dev python3-gmsh \
  libeigen3-dev libgtest-dev \
  libcli11-dev nlohmann-json3-dev libtomlplusplus-dev libtiff-dev libfmt-dev \
  python3-matplotlib python3-numpy
