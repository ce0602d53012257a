#!/usr/bin/env bash
# FEM benchmark (issue 4 "Speed"; figures are printed, not asserted):
#   1. CGAL Mesh_3 on the 100^3 Berea crop at several facet sizes (mesh time, tets, min dihedral);
#   2. P1 on every mesh with 1 and 2 MPI ranks (DoFs, GAMG iterations, stage times);
#   3. P2 on the coarsest mesh (the accurate reference, fem-meshing.md §8a);
#   4. where python3-dolfinx is installed, the same mesh and boundary conditions in FEniCSx 0.5
#      (bench/fem/dolfinx_elasticity.py): time ratio and largest displacement difference.
# Usage: bench/fem.sh [BUILD_DIR] [OUT_DIR]   (env SIZES="3 2 1.5", P2_SIZES="3")
#   LARGE=1 adds facet size 1.0: 1.8M tets, 1,039,296 P1 DoFs (issue 4: ~1M DoFs in <= 60 s on
#   2 cores); `SIZES=1.0 P2_SIZES= bash bench/fem.sh` runs only that case.
set -euo pipefail
shopt -s nullglob
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
build="${1:-$root/build}"
out="${2:-$root/results/bench-fem}"
demfem="$build/apps/demfem"
image="$root/cases/sandstone/berea_icl_100.raw"
sizes="${SIZES:-3 2 1.5}"
[ "${LARGE:-0}" = 1 ] && sizes="$sizes 1.0"
p2_sizes="${P2_SIZES-3}"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
mpirun=(mpirun --allow-run-as-root)
[ -x "$demfem" ] || { echo "bench/fem.sh: $demfem not built" >&2; exit 2; }
mkdir -p "$out"
# Control points of the sandstone case plus a 4^3 lattice of sample points for the peer comparison.
points=(75,75,75 25,75,75 75,25,25 25,75,25)
for x in 12.5 37.5 62.5 87.5; do for y in 12.5 37.5 62.5 87.5; do for z in 12.5 37.5 62.5 87.5; do
  points+=("$x,$y,$z"); done; done; done

for fs in $sizes; do
  fd=$(python3 -c "print($fs/6)"); cs=$(python3 -c "print(1.3*$fs)")
  "$demfem" mesh "$image" --dims 100 100 100 --facet-size "$fs" --facet-distance "$fd" --cell-size "$cs" \
    --out "$out/berea_fs$fs.msh" --stats "$out/berea_fs$fs.json"
  for np in 1 2; do
    "${mpirun[@]}" -np "$np" "$demfem" fem "$out/berea_fs$fs.msh" --degree 1 --strains 0.01 --no-vtu \
      --points "${points[@]}" --out "$out/p1_fs${fs}_np$np"
  done
done
for fs in $p2_sizes; do
  "${mpirun[@]}" -np 2 "$demfem" fem "$out/berea_fs$fs.msh" --degree 2 --strains 0.01 --no-vtu \
    --points "${points[@]}" --out "$out/p2_fs${fs}_np2"
done

python3 "$here/fem/summary.py" "$out" $sizes -- $p2_sizes

if /usr/bin/python3 -c "import dolfinx, gmsh" 2>/dev/null; then
  # Same mesh, boundary conditions, pins, solver settings and number of ranks as each demfem run.
  for run in "$out"/p1_fs*_np* "$out"/p2_fs*_np*; do
    fs="${run##*_fs}"; fs="${fs%%_np*}"; np="${run##*_np}"
    "${mpirun[@]}" -np "$np" /usr/bin/python3 "$here/fem/dolfinx_elasticity.py" "$out/berea_fs$fs.msh" "$run/fem.json" \
      "$run/dolfinx.json" 2>/dev/null
  done
else
  echo "dolfinx: python3-dolfinx (with python3-gmsh) is not installed for /usr/bin/python3; peer comparison skipped"
fi
