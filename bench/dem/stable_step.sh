#!/usr/bin/env bash
# Where the DEM's explicit time step really goes unstable (issue 18, the stability map): each shipped case's
# sphere model (fcc, bcc, sandstone, and bcc with the paper's weak bonds) compressed to strain 0.01 with the
# time step at F times the engine's stable estimate (dem.time_step_beyond_estimate = true), F from 0.8 up,
# until the integrator's blow-up checks stop the run. Prints per scene and F: survived or the step it blew up
# at, the steps, the time step, the stress over the last tenth of the strain and its change against the first F.
#   bench/dem/stable_step.sh [--factors "0.8 1 1.2 ..."] [--threads T]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$(dirname "$here")")"
build="${BUILD_DIR:-$root/build}"
demfem="$build/apps/demfem"
factors="0.8 1.0 1.2 1.4 1.6 1.8 2.0 2.4 2.8"
threads=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --factors) factors="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    *) echo "usage: $0 [--factors \"F1 F2 ...\"] [--threads T]" >&2; exit 2 ;;
  esac
done
[[ -x "$demfem" ]] || { echo "build demfem first (scripts/build.sh): $demfem is missing" >&2; exit 2; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# The cases' own sphere models and neck networks (cases/*.toml [spheres]).
"$demfem" generate fcc --out "$work/fcc.mhd" > /dev/null
"$demfem" generate bcc --out "$work/bcc.mhd" > /dev/null
model() {  # model NAME IMAGE EPS RMAX RMIN [image options]
  local name="$1" image="$2" eps="$3" rmax="$4" rmin="$5"
  shift 5
  "$demfem" spheres "$image" "$@" --eps "$eps" --rmax "$rmax" --rmin "$rmin" --mc-samples 1000 \
    --out "$work/$name.csv" --network "$work/$name.network.csv" > /dev/null
}
model fcc "$work/fcc.mhd" 1.2 6.5 1.0
model bcc "$work/bcc.mhd" 1.0 6.5 1.0
model bcc_fracture "$work/bcc.mhd" 1.0 6.5 2.0
model sandstone "$root/cases/sandstone/berea_icl_100.raw" 1.0 6.5 1.0 --dims 100 100 100

printf '%-13s %5s %-30s %9s %12s %14s %10s\n' scene F result steps dt stress_near_0.01 change
for scene in fcc bcc sandstone bcc_fracture; do
  extra=()
  [[ $scene == bcc_fracture ]] && extra=(--set bond_tensile_strength=4e3 --set bond_cohesion=5e3)
  reference=""
  for f in $factors; do
    out="$work/$scene-$f"
    if OMP_NUM_THREADS=$threads "$demfem" dem "$work/$scene.csv" --network "$work/$scene.network.csv" --strain-to 0.01 \
         --set min_mass_radius=2.5 --set record_hold=false --set time_step_beyond_estimate=true \
         --set time_step_safety="$f" "${extra[@]}" --points <(printf 'x,y,z\n50,50,50\n') --out "$out" --quiet \
         > "$out.log" 2>&1; then
      read -r steps dt stress < <(/usr/bin/python3 -c "import json; d = json.load(open('$out/run.json')); \
print(d['steps'], d['time_step'], d['failure']['residual_stress'])")
      [[ -z $reference ]] && reference="$stress"
      change="$(awk -v s="$stress" -v r="$reference" 'BEGIN {printf "%+.2e", (s - r) / r}')"
      printf '%-13s %5s %-30s %9s %12.4g %14.5g %10s\n' "$scene" "$f" "survived" "$steps" "$dt" "$stress" "$change"
    else
      printf '%-13s %5s %-30s\n' "$scene" "$f" "$(grep -o 'blow-up at step [0-9]*' "$out.log" | head -1 || tail -1 "$out.log")"
    fi
  done
done
