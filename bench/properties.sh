#!/usr/bin/env bash
# Pore-space descriptors (issue 16): `demfem properties` on the shipped rocks (the 100^3 Berea of
# cases/sandstone and the three crops of cases/rocks), its wall time, and each descriptor beside an independent
# numpy/scipy evaluation of the same definition (bench/properties/check_descriptors.py). Figures are printed,
# not asserted.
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
  "$build/apps/demfem" properties "$rock" --dims 100 100 100 --out "$out/$name.json" > /dev/null
  printf '\n== %s (%.2f s)\n' "$name" "$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['wall_s'])" "$out/$name.json")"
  /usr/bin/python3 "$here/properties/check_descriptors.py" "$rock" 100 100 100 "$out/$name.json"
done
rm -rf "$out"
