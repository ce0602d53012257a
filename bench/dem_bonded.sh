#!/usr/bin/env bash
# Bonded DEM throughput, side by side with Yade in the same run (docs/research/dem-peer-scene.md):
#  1. the bonded FCC peer scene (40,656 spheres, every one of the 240,064 lattice contacts bonded, periodic
#     x/y, platens) in demfem (`dem_bench fcc-bonded`, parallel bonds with the Table 1 defaults) and in Yade
#     CohFrict with moments (bench/dem/yade_bonded_fcc.py), and their ratio;
#  2. the 100^3 Berea sandstone sphere model of cases/sandstone.toml (eps 0.9, R_max 4.5, R_min 1, cleaned),
#     bonded with the Table 1 defaults and compressed between walls for a fixed number of steps.
# Rates are particle-steps per CPU-second of the stepping loop. The issue's target is 10x Yade's bonded
# CohFrict rate on this machine: taken from the Yade run above when it ran, else from the 4.5e5 quoted in
# dem-peer-scene.md (and said so). Figures are printed, not asserted.
#   bench/dem_bonded.sh [--steps N] [--threads T] [--no-yade]
# --steps N runs every scene N steps (default: 2000 on the FCC scene as the peers, 1000 on the sandstone).
# dem_bench is (re)built in BUILD_DIR first; DEMFEM_BENCH_INSTALL_YADE=1 lets the script
# `apt-get install -y yade` (Debian's 2023.02a) when it is missing and it runs as root.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
source "$here/lib.sh"
build="$(demfem_build_dir "$root")"
fcc_steps=2000
sandstone_steps=1000
threads=1
use_yade=1
quoted_yade=4.5e5  # dem-peer-scene.md: Yade 2023.02a CohFrict (bonded, with moments), FCC, this machine
while [[ $# -gt 0 ]]; do
  case "$1" in
    --steps) fcc_steps="$2"; sandstone_steps="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    --no-yade) use_yade=0; shift ;;
    *) echo "usage: $0 [--steps N] [--threads T] [--no-yade]" >&2; exit 2 ;;
  esac
done
demfem_build "$root" "$build" dem_bench demfem

yade_bin=""
if [[ $use_yade == 1 ]]; then
  yade_bin="$(command -v yade || command -v yadedaily || true)"
  if [[ -z "$yade_bin" && "${DEMFEM_BENCH_INSTALL_YADE:-0}" == 1 && "$(id -u)" == 0 ]] && command -v apt-get > /dev/null; then
    DEBIAN_FRONTEND=noninteractive apt-get install -y yade > /dev/null 2>&1 || true
    yade_bin="$(command -v yade || command -v yadedaily || true)"
  fi
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
row() { printf '%-11s %-7s %6s %12s %21s %8s %8s\n' "$@"; }

row scene engine steps dt_s particle_steps/cpu_s spheres bonds
# One heavy process at a time: the engines run one after the other, never together.
out="$(OMP_NUM_THREADS=$threads "$build/bench/dem_bench" fcc-bonded "$fcc_steps")"
demfem_fcc="$(field particle_steps_per_cpu_s "$out")"
row fcc-bonded demfem "$fcc_steps" "$(field dt "$out")" "$demfem_fcc" "$(field spheres "$out")" "$(field bonds_intact "$out")"
broken="demfem $(field bonds_broken "$out")"
yade_rate=""
if [[ -n "$yade_bin" ]]; then
  log="$work/yade.log"
  # -n: no GUI, -x: exit when the script ends; -j: Yade's OpenMP threads, as many as demfem's.
  # A script error need not fail Yade's exit status: the result line is what counts.
  (cd "$work" && "$yade_bin" -n -x -j "$threads" "$here/dem/yade_bonded_fcc.py" "$fcc_steps" > "$log" 2>&1) || true
  line="$(grep '^yade_particle_steps_per_cpu_s=' "$log" | tail -1 || true)"
  info="$(grep '^yade_info ' "$log" | tail -1 || true)"
  if [[ -n "$line" && -n "$info" ]]; then
    yade_rate="$(field yade_particle_steps_per_cpu_s "$line")"
    row fcc-bonded yade "$(field steps "$line")" "$(field dt "$info")" "$yade_rate" "$(field spheres "$line")" \
      "$(field intact_after "$info")"
    broken="$broken, yade $(($(field interactions "$line") - $(field intact_after "$info")))"
  else
    echo "(Yade failed on the bonded FCC scene: $(tail -1 "$log"); target falls back to the quoted rate)"
  fi
fi
if [[ -n "$yade_rate" ]]; then
  awk -v d="$demfem_fcc" -v y="$yade_rate" 'BEGIN {printf "ratio demfem/yade on fcc-bonded: %.2fx\n", d / y}'
elif [[ $use_yade == 1 && -z "$yade_bin" ]]; then
  echo "(Yade not installed: its column skipped; DEMFEM_BENCH_INSTALL_YADE=1 installs it)"
fi
echo "fcc-bonded: bonds broken: $broken. demfem refuses the peers' 5e-6 s (above its damped rotational limit)"
echo "and runs at its own dt, Yade at 5e-6 s; particle-steps per CPU-second hardly depend on the step."

"$build/apps/demfem" spheres "$root/cases/sandstone/berea_icl_100.raw" --dims 100 100 100 --eps 0.9 --rmax 4.5 \
  --rmin 1.0 --clean --mc-samples 100000 --out "$work/spheres.csv" > /dev/null
out="$(OMP_NUM_THREADS=$threads "$build/bench/dem_bench" bonded "$work/spheres.csv" "$sandstone_steps")"
demfem_sandstone="$(field particle_steps_per_cpu_s "$out")"
row sandstone demfem "$sandstone_steps" "$(field dt "$out")" "$demfem_sandstone" "$(field spheres "$out")" \
  "$(field bonds "$out")"

if [[ -n "$yade_rate" ]]; then
  reference="$yade_rate" source="measured in this run"
else
  reference="$quoted_yade" source="quoted from dem-peer-scene.md, not measured here"
fi
# Yade's rate is of the FCC scene; the sandstone ratio is against it, as the issue's target is.
awk -v y="$reference" -v s="$source" -v f="$demfem_fcc" -v b="$demfem_sandstone" 'BEGIN {
  printf "target: >= %.3g particle-steps/CPU-s = 10 x Yade CohFrict %.3g (%s)\n", 10 * y, y, s
  printf "demfem / Yade CohFrict: fcc-bonded %.2fx, sandstone %.2fx (target 10x)\n", f / y, b / y }'
