#!/usr/bin/env bash
# One command on a fresh Debian 12 machine: install every dependency, build in Release, run the
# main job (for now the sphere model of the shipped sandstone case; `validate fcc` once it exists).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
mkdir -p results/sandstone
./build/apps/demfem spheres cases/sandstone/berea_icl_100.raw --dims 100 100 100 --voxel-size 5.345e-6 \
  --clean --eps 0.9 --rmax 4.5 --rmin 1 \
  --out results/sandstone/spheres.csv --stats results/sandstone/spheres.json --vtp results/sandstone/spheres.vtp
echo "main job done: results/sandstone/ (spheres.csv, spheres.json, spheres.vtp for ParaView)"
