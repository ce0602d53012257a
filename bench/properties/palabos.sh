#!/usr/bin/env bash
# Our LBM permeability against Palabos (issue 16): the same body-force Stokes flow (x periodic, bounce-back
# solid voxels and side walls, g = 1e-6, stop when k changes by < 1e-6 per 100 steps) solved by Palabos 1.5
# (Debian libplb-dev; BGK tau 1 with Guo forcing, bench/properties/palabos_permeability.cpp) and by
# `demfem properties --only permeability` (TRT, magic 3/16) at tau 1 and at its automatic tau, on
#   (a) a square duct: a 2 x 22 x 22 image whose outer y/z layer is solid (a 20 x 20 channel), beside the exact
#       superficial k of the duct, and
#   (b) the 100^3 Berea of cases/sandstone.
# Everything runs on one core (Palabos single-process, demfem with OMP_NUM_THREADS=1). Figures are printed, not
# asserted. Uses the existing build/apps/demfem (DEMFEM=... to point elsewhere); it builds nothing of the
# project. The Palabos Berea run is long: ~28 000 steps, about half an hour on this machine.
#   bash bench/properties/palabos.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
demfem="${DEMFEM:-$root/build/apps/demfem}"
py=/usr/bin/python3

if [ ! -d /usr/include/palabos ]; then
  echo "palabos: libplb-dev not installed, skipped"
  exit 0
fi
[ -x "$demfem" ] || { echo "palabos: no demfem binary at $demfem" >&2; exit 1; }
command -v mpicxx > /dev/null || { echo "palabos: mpicxx not found (libplb is built with MPI)" >&2; exit 1; }

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# The Debian libplb is built with MPI (PLB_MPI_PARALLEL, links libmpi) and holds no template instantiations;
# Palabos 1.5 uses std::auto_ptr (C++14, deprecation warnings silenced) and Eigen.
t0=$(date +%s.%N)
g++ -O3 -march=native -std=c++14 -DPLB_MPI_PARALLEL -Wno-deprecated-declarations \
  -I/usr/include/palabos -I/usr/include/eigen3 $(mpicxx --showme:compile) \
  "$here/palabos_permeability.cpp" -o "$work/palabos_permeability" \
  -lplb -ltinyxml $(mpicxx --showme:link)
t1=$(date +%s.%N)
awk -v a="$t0" -v b="$t1" 'BEGIN { printf "palabos_permeability compiled in %.1f s (g++ -O3 -march=native, one job)\n", b - a }'

# (a) the duct: 2 x 22 x 22, solid frame one voxel thick around a 20 x 20 pore channel (x fastest).
"$py" - "$work/duct.raw" <<'PY'
import sys
import numpy as np
image = np.ones((22, 22, 2), np.uint8)  # (z, y, x): x fastest on disk
image[1:21, 1:21, :] = 0
image.tofile(sys.argv[1])
PY

# run_palabos NAME IMAGE NX NY NZ / run_ours NAME TAG TAU IMAGE NX NY NZ: JSON into $work; exit 3 = not converged.
run_palabos() {
  local name=$1 image=$2
  shift 2
  echo "  $name: Palabos, tau 1 ..." >&2
  local rc=0
  "$work/palabos_permeability" "$image" "$@" > "$work/$name.palabos.json" 2> "$work/$name.palabos.log" || rc=$?
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 3 ]; then cat "$work/$name.palabos.log" >&2; exit "$rc"; fi
}
run_ours() {
  local name=$1 tag=$2 tau=$3 image=$4
  shift 4
  echo "  $name: demfem, --lbm-tau $tau ..." >&2
  local rc=0
  OMP_NUM_THREADS=1 "$demfem" properties "$image" --dims "$@" --only permeability --lbm-tau "$tau" \
    --out "$work/$name.$tag.json" > "$work/$name.$tag.log" 2>&1 || rc=$?
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 3 ]; then cat "$work/$name.$tag.log" >&2; exit "$rc"; fi
}

berea="$root/cases/sandstone/berea_icl_100.raw"
for case in "duct $work/duct.raw 2 22 22" "berea $berea 100 100 100"; do
  set -- $case
  run_palabos "$1" "$2" "$3" "$4" "$5"
  run_ours "$1" tau1 1 "$2" "$3" "$4" "$5"
  run_ours "$1" default 0 "$2" "$3" "$4" "$5"
done

"$py" - "$work" <<'PY'
import json, math, sys
work = sys.argv[1]
cases = [("duct", "2x22x22 duct", 2 * 22 * 22), ("berea", "Berea 100^3", 100 ** 3)]

def load(name, tag):
    d = json.load(open(f"{work}/{name}.{tag}.json"))
    if tag == "palabos":
        return dict(code="Palabos BGK", tau=1.0, k=d["k"], steps=d["steps"], seconds=d["seconds"],
                    rate=d["mlups"], kind="MLUPS", converged=d["converged"])
    p = d["properties"]
    lbm = p["lbm"]
    return dict(code="demfem TRT " + ("tau 1" if tag == "tau1" else "auto"), tau=lbm["tau"],
                k=p["permeability_voxel2"]["value"], steps=lbm["steps"], seconds=lbm["seconds"],
                rate=lbm["mflups"], kind="MFLUPS", converged=lbm["converged"])

head = (f"{'image':<14} {'code':<18} {'tau':>6} {'k [voxel^2]':>13} {'steps':>7} {'seconds':>9} "
        f"{'ms/step':>9} {'Mupd/s':>8} {'kind':<6} {'img Mcell/s':>11} conv")
print("\n" + head + "\n" + "-" * len(head))
runs = {}
for name, label, cells in cases:
    for tag in ("palabos", "tau1", "default"):
        r = load(name, tag)
        r["per_step"] = r["seconds"] / r["steps"]
        r["image_rate"] = cells * r["steps"] / r["seconds"] / 1e6
        runs[name, tag] = r
        print(f"{label:<14} {r['code']:<18} {r['tau']:>6.4g} {r['k']:>13.6g} {r['steps']:>7d} {r['seconds']:>9.3f} "
              f"{1e3 * r['per_step']:>9.4f} {r['rate']:>8.2f} {r['kind']:<6} {r['image_rate']:>11.2f} "
              f"{'yes' if r['converged'] else 'NO'}")
print("Mupd/s: Palabos counts every image cell (MLUPS; it also steps the padding layer), demfem only fluid cells "
      "(MFLUPS);\nimg Mcell/s = image cells x steps / seconds for both, the like-for-like time per step. "
      "Times: stepping only, one core.")

for name, label, cells in cases:
    pal = runs[name, "palabos"]
    print(f"\n{label}:")
    for tag in ("tau1", "default"):
        ours = runs[name, tag]
        print(f"  Palabos / {ours['code']}: time per step x{pal['per_step'] / ours['per_step']:.1f}, "
              f"time to converged k x{pal['seconds'] / ours['seconds']:.1f}, "
              f"k differs by {100 * (ours['k'] / pal['k'] - 1):+.3f} %")
    if name == "duct":
        width = 20
        series = sum(math.tanh(n * math.pi / 2) / n ** 5 for n in range(1, 20001, 2))
        k_channel = width ** 2 / 12 * (1 - 192 / math.pi ** 5 * series)
        k_exact = k_channel * (width * width) / (22 * 22)
        print(f"  exact square duct: k = W^2/12 (1 - 192/pi^5 sum tanh(n pi/2)/n^5) = {k_channel / width ** 2:.7f} W^2 "
              f"= {k_channel:.6g} voxel^2 in the channel, superficial over 22x22: {k_exact:.6g}")
        for tag in ("palabos", "tau1", "default"):
            r = runs[name, tag]
            print(f"    {r['code']:<18} error {100 * (r['k'] / k_exact - 1):+.3f} %")
PY
