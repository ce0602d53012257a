#!/usr/bin/python3
"""Meshes seeded random crops of the rocks with `demfem mesh` and prints what each run gave (issue 13 item 1).

Every crop is a valid image (clean_solid accepts it or says why not), so every run must end with a mesh:
exit 0 counts as a mesh, exit 2 only for an image clean_solid refuses (no solid path between the loaded
faces, printed as such), exit 3 is a mesher failure. Usage:

  bench/mesh/mesh_crops.py DEMFEM ROCKS_DIR OUT_DIR [--count N] [--seed S] [--sizes LO HI] [--case CASE.toml]

ROCKS_DIR holds the raw rocks with their JSON sidecars (../shared/data/rocks, or cases/rocks for the shipped
100^3 ones). Writes OUT_DIR/mesh_crops.csv (one row per crop) and prints a summary.
"""
import argparse
import csv
import json
import os
import random
import subprocess
import sys
import time


def rocks_in(folder):
    rocks = []
    for name in sorted(os.listdir(folder)):
        if not name.endswith('.json'):
            continue
        raw = os.path.join(folder, name[:-5] + '.raw')
        if not os.path.exists(raw):
            continue
        dims = json.load(open(os.path.join(folder, name)))['dims_xyz']
        rocks.append((name[:-5], raw, dims))
    return rocks


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('demfem')
    ap.add_argument('rocks')
    ap.add_argument('out')
    ap.add_argument('--count', type=int, default=50)
    ap.add_argument('--seed', type=int, default=2026)
    ap.add_argument('--sizes', type=int, nargs=2, default=[40, 120])
    ap.add_argument('--case', default=None, help='case file whose [mesh] table sets the mesh sizes')
    a = ap.parse_args()
    rocks = rocks_in(a.rocks)
    if not rocks:
        sys.exit(f'no rocks (*.raw with a .json sidecar) in {a.rocks}')
    os.makedirs(a.out, exist_ok=True)
    rng = random.Random(a.seed)
    rows = []
    for k in range(a.count):
        name, raw, dims = rocks[k % len(rocks)]
        size = rng.randint(a.sizes[0], min(a.sizes[1], min(dims)))
        origin = [rng.randint(0, d - size) for d in dims]
        stats = os.path.join(a.out, f'crop{k:03d}.json')
        command = [a.demfem, 'mesh', raw, '--dims', *map(str, dims), '--crop', *map(str, origin), *([str(size)] * 3),
                   '--out', os.path.join(a.out, 'crop.msh'), '--stats', stats]
        if a.case:
            command += ['--case', a.case]
        if os.path.exists(stats):
            os.remove(stats)
        t = time.time()
        run = subprocess.run(command, capture_output=True, text=True)
        wall = time.time() - t
        row = {'crop': k, 'rock': name, 'x0': origin[0], 'y0': origin[1], 'z0': origin[2], 'size': size,
               'exit': run.returncode, 'wall_s': round(wall, 2), 'tets': '', 'attempts': '', 'removed_slivers': '',
               'min_dihedral_deg': '', 'volume_ratio': '', 'message': ''}
        if run.returncode == 0 and os.path.exists(stats):
            s = json.load(open(stats))
            m = s['mesh']
            row.update(tets=m['quality']['tets'], attempts=m['attempts'], removed_slivers=m['cleanup']['removed_slivers'],
                       min_dihedral_deg=round(m['quality']['min_dihedral_deg'], 2),
                       volume_ratio=round(m['volume_ratio'], 4))
        else:
            row['message'] = (run.stderr.strip().splitlines() or [''])[-1]
        rows.append(row)
        print(f"{k:3d} {name:26s} origin {origin} size {size:3d}: exit {run.returncode} {wall:6.1f} s "
              f"tets {row['tets']} attempts {row['attempts']} slivers removed {row['removed_slivers']} "
              f"{row['message']}", flush=True)
    with open(os.path.join(a.out, 'mesh_crops.csv'), 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    meshed = [r for r in rows if r['exit'] == 0]
    refused = [r for r in rows if r['exit'] == 2]
    failed = [r for r in rows if r['exit'] not in (0, 2)]
    walls = sorted(r['wall_s'] for r in meshed)
    print(f"\n{len(rows)} crops of {len(rocks)} rocks (seed {a.seed}, sizes {a.sizes[0]}-{a.sizes[1]}): "
          f"{len(meshed)} meshed, {len(refused)} refused as input, {len(failed)} mesher failures")
    if meshed:
        print(f"  wall time median {walls[len(walls) // 2]:.1f} s, max {walls[-1]:.1f} s; "
              f"re-meshed with another seed: {sum(1 for r in meshed if r['attempts'] > 1)}; "
              f"crops with slivers removed: {sum(1 for r in meshed if r['removed_slivers'] > 0)}; "
              f"smallest min dihedral {min(r['min_dihedral_deg'] for r in meshed)} deg")
    for r in refused + failed:
        print(f"  crop {r['crop']} ({r['rock']}, size {r['size']}): exit {r['exit']}: {r['message']}")
    sys.exit(1 if failed else 0)


if __name__ == '__main__':
    main()
