#!/usr/bin/env bash
# All benchmarks, one command: builds Release, then prints medians (and ratios against peers
# where a peer is installed). Figures are printed, never asserted.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh >/dev/null
ROCKS="${DEMFEM_ROCKS_DIR:-../shared/data/rocks}"

echo "== sphere model (meshing/spheres): median of 5 runs each, eps 0.9, no R_max"
./build/bench/bench_spheres cases/sandstone/berea_icl_100.raw 100 0.9 5
if [ -f "$ROCKS/berea_icl_200.raw" ]; then
  ./build/bench/bench_spheres "$ROCKS/berea_icl_200.raw" 200 0.9 5
else
  echo "(skipped 200^3: $ROCKS/berea_icl_200.raw not found; set DEMFEM_ROCKS_DIR)"
fi

for part in bench/dem_peer.sh bench/dem_bonded.sh bench/fem.sh; do
  if [ -f "$part" ]; then
    echo "== $part"
    bash "$part"
  fi
done
