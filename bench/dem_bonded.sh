#!/usr/bin/env bash
# Bonded DEM throughput: the 100^3 Berea sandstone sphere model of cases/sandstone.toml (eps 0.9,
# R_max 4.5, R_min 1, cleaned), bonded with the Table 1 defaults and compressed between walls for a fixed
# number of steps. Prints particle-steps per CPU-second; the issue's target is 10x Yade's bonded
# CohFrict rate on this machine (4.5e5, ../shared/research/dem-peer-scene.md).
#   bench/dem_bonded.sh [--steps N] [--threads T]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
# BUILD_DIR: default ./build (scripts/build.sh) when it is configured, else a FEM-less ./build-dem.
build="${BUILD_DIR:-$root/build}"
[[ -n "${BUILD_DIR:-}" || -f "$build/CMakeCache.txt" ]] || build="$root/build-dem"
steps=1000
threads=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --steps) steps="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    *) echo "usage: $0 [--steps N] [--threads T]" >&2; exit 2 ;;
  esac
done
[[ -f "$build/CMakeCache.txt" ]] || cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DDEMFEM_WITH_FEM=OFF > /dev/null
cmake --build "$build" --target dem_bench demfem -j 2 > /dev/null
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$build/apps/demfem" spheres "$root/cases/sandstone/berea_icl_100.raw" --dims 100 100 100 --eps 0.9 --rmax 4.5 \
  --rmin 1.0 --clean --mc-samples 100000 --out "$work/spheres.csv" > /dev/null
OMP_NUM_THREADS=$threads "$build/bench/dem_bench" bonded "$work/spheres.csv" "$steps"
echo "target: >= 4.5e6 particle-steps/CPU-s (10 x Yade CohFrict 4.5e5)"
