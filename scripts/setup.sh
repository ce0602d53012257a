#!/usr/bin/env bash
# One command on a fresh Debian 12 machine: install every dependency, build in Release, run the
# main job, `validate fcc` (results in results/fcc/).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
# The main job: DEM against FEM on the FCC lattice (a few minutes; progress on the terminal).
./build/apps/validate fcc
