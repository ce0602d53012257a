#!/usr/bin/env bash
# Pore-space descriptors (issue 16): `demfem properties` on the shipped rocks (the 100^3 Berea of
# cases/sandstone and the three crops of cases/rocks), its wall time, and each descriptor beside an independent
# numpy/scipy evaluation of the same definition (bench/properties/check_descriptors.py); then the LBM
# permeability of the Berea beside its sidecar's published value (minutes). Figures are printed, not asserted.
#   bench/properties.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
source "$here/lib.sh"
build="$(demfem_build_dir "$root")"
demfem_build "$root" "$build" demfem
out="$(mktemp -d)"
for rock in "$root/cases/sandstone/berea_icl_100.raw" "$root"/cases/rocks/*_100.raw; do
  name="$(basename "$rock" .raw)"
  "$build/apps/demfem" properties "$rock" --dims 100 100 100 --out "$out/$name.json" \
    --only porosity,specific_surface_area,characteristic_lengths,lacunarity,fractal_dimension,succolarity > /dev/null
  printf '\n== %s (%.2f s)\n' "$name" "$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['wall_s'])" "$out/$name.json")"
  /usr/bin/python3 "$here/properties/check_descriptors.py" "$rock" 100 100 100 "$out/$name.json"
done
berea="$root/cases/sandstone/berea_icl_100.raw"
"$build/apps/demfem" properties "$berea" --dims 100 100 100 --voxel-size 5.345e-6 --only permeability --out "$out/k.json" > /dev/null
/usr/bin/python3 - "$out/k.json" "$root/cases/sandstone/berea_icl_100.json" <<'PY'
import json, sys
p, run = json.load(open(sys.argv[1]))["properties"], json.load(open(sys.argv[1]))
published = json.load(open(sys.argv[2]))
lbm = p["lbm"]
print(f"\n== LBM, Berea 100^3: k = {p['permeability_voxel2']['value']:.5g} voxel^2 = "
      f"{p['permeability_m2']['value'] / 9.869233e-16:.0f} mD, tortuosity {p['tortuosity']['value']:.4f}, "
      f"tau {lbm['tau']}, {lbm['steps']} steps, {run['wall_s']:.1f} s, plane fluxes within {lbm['flux_nonuniformity']:.2e}")
print(f"   kernel: {lbm['mflups']:.0f} MFLUPS, {lbm['bytes_per_update']:.0f} B per fluid update -> "
      f"{lbm['attained_gb_per_s']:.1f} GB/s attained ({lbm['bytes_per_cell']:.0f} B per fluid cell held); "
      "this machine's roofline (docs/research/properties.md §3): ~45 GB/s on one core, 60-70 on two")
def find(node):
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "permeability_mD":
                return value
            found = find(value)
            if found:
                return found
    return None
print("   published (whole image):", find(published))
PY
printf '\n== Zick & Homsy simple-cubic arrays (periodic sides), convergence in resolution\n'
/usr/bin/python3 "$here/properties/zick_homsy.py" "$build/apps/demfem" "$out"
rm -rf "$out"
