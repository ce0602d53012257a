#!/usr/bin/env bash
# DEM peer-scene benchmark (docs/research/dem-peer-scene.md): demfem's engine on the SC and FCC
# lattices (40k spheres, periodic x/y, linear spring-dashpot + Coulomb, 2000 steps), printing particle-steps
# per CPU-second and the top-platen force, next to LAMMPS (gran/hooke/history) when `lmp` is available; then the
# SC scene with Hertz-Mindlin contacts next to LIGGGHTS (model hertz tangential history) when `liggghts` is.
#   bench/dem_peer.sh [--steps N] [--threads T] [--no-lammps]
# dem_bench is (re)built in BUILD_DIR first; DEMFEM_BENCH_INSTALL_LAMMPS=1 lets the
# script `apt-get install -y lammps` when it is missing. Figures are printed, not asserted.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(dirname "$here")"
source "$here/lib.sh"
build="$(demfem_build_dir "$root")"
steps=2000
threads=1
use_lammps=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --steps) steps="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    --no-lammps) use_lammps=0; shift ;;
    *) echo "usage: $0 [--steps N] [--threads T] [--no-lammps]" >&2; exit 2 ;;
  esac
done

demfem_build "$root" "$build" dem_bench

lmp_bin=""
if [[ $use_lammps == 1 ]]; then
  lmp_bin="$(command -v lmp || command -v lmp_serial || true)"
  if [[ -z "$lmp_bin" && "${DEMFEM_BENCH_INSTALL_LAMMPS:-0}" == 1 && "$(id -u)" == 0 ]] && command -v apt-get > /dev/null; then
    apt-get install -y lammps > /dev/null 2>&1 || true
    lmp_bin="$(command -v lmp || command -v lmp_serial || true)"
  fi
fi


printf '%-8s %-8s %12s %14s %18s %10s\n' lattice engine steps dt_s particle_steps/cpu_s force_N
for lattice in sc fcc; do
  out="$(OMP_NUM_THREADS=$threads "$build/bench/dem_bench" "$lattice" "$steps")"
  printf '%-8s %-8s %12s %14s %18s %10s\n' "$lattice" demfem "$steps" "$(field dt "$out")" \
    "$(field particle_steps_per_cpu_s "$out")" "$(field top_platen_force_N "$out")"
  if [[ -n "$lmp_bin" ]]; then
    log="$(mktemp)"
    (cd "$(mktemp -d)" && OMP_NUM_THREADS=1 "$lmp_bin" -in "$here/dem/peer_$lattice.lmp" -log none > "$log" 2>&1) || {
      echo "LAMMPS failed on $lattice (see $log)" >&2; continue; }
    # "Loop time of T on 1 procs for N steps with A atoms" and "P% CPU use": CPU-seconds = T * P / 100.
    read -r loop atoms < <(awk '/^Loop time of/ {print $4, $12}' "$log" | tail -1)
    cpu_pct="$(awk '/% CPU use/ {sub("%", "", $1); print $1}' "$log" | tail -1)"
    force="$(awk '$1 == 2000 && NF == 2 {print $2}' "$log" | tail -1)"
    rate="$(awk -v t="$loop" -v p="$cpu_pct" -v a="$atoms" -v n=2000 'BEGIN {printf "%.4g", a * n / (t * p / 100)}')"
    printf '%-8s %-8s %12s %14s %18s %10s\n' "$lattice" lammps 2000 5e-06 "$rate" "$force"
    rm -f "$log"
  fi
done
out="$(OMP_NUM_THREADS=$threads "$build/bench/dem_bench" sc-hertz "$steps")"
printf '%-8s %-8s %12s %14s %18s %10s\n' sc-hertz demfem "$steps" "$(field dt "$out")" \
  "$(field particle_steps_per_cpu_s "$out")" "$(field top_platen_force_N "$out")"
liggghts_bin="$(command -v liggghts || true)"
if [[ -n "$liggghts_bin" && $use_lammps == 1 ]]; then
  log="$(mktemp)"
  if (cd "$(mktemp -d)" && OMP_NUM_THREADS=1 "$liggghts_bin" -in "$here/dem/peer_sc_hertz.liggghts" -log none > "$log" 2>&1); then
    read -r loop atoms < <(awk '/^Loop time of/ {print $4, $12}' "$log" | tail -1)
    force="$(awk '$1 == 2000 && NF == 2 {print $2}' "$log" | tail -1)"
    rate="$(awk -v t="$loop" -v a="$atoms" -v n=2000 'BEGIN {printf "%.4g", a * n / t}')"
    printf '%-8s %-8s %12s %14s %18s %10s\n' sc-hertz liggghts 2000 5e-06 "$rate" "$force"
  else
    echo "LIGGGHTS failed on sc-hertz (see $log)" >&2
  fi
else
  echo "(LIGGGHTS not installed: its sc-hertz column skipped; apt-get install liggghts)"
fi
[[ -n "$lmp_bin" || $use_lammps == 0 ]] || echo "(LAMMPS not installed: peer columns skipped; DEMFEM_BENCH_INSTALL_LAMMPS=1 installs it)"
echo "SC-Hertz reference (LIGGGHTS 3.8.0, here): 60.5484614 N at step 2000."
echo "SC reference (dem-peer-scene.md): 61.71927 N at step 2000. FCC: demfem refuses the peers' 5e-6 s (above the"
echo "damped rotational stability limit) and runs at its own step, so its FCC force is not comparable; FCC is a"
echo "throughput scene (particle-steps per CPU-second hardly depend on the step)."
