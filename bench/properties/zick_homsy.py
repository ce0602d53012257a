"""Simple-cubic sphere arrays against Zick & Homsy (1982) Table 2 (docs/research/properties.md §2.3): the LBM's
drag K = 2 a^2 / (9 c k) over the period N (sphere radius a = N (3c / 4 pi)^(1/3)), i.e. its convergence in
resolution. Usage: zick_homsy.py DEMFEM WORKDIR"""
import json
import math
import subprocess
import sys

import numpy as np

demfem, work = sys.argv[1], sys.argv[2]
print(f"{'c':>6} {'N':>4} {'radius':>7} {'K (LBM)':>9} {'K (Z&H)':>8} {'error':>8} {'steps':>6}")
for c, drag in ((0.125, 4.292), (0.343, 15.4)):
    for n in (16, 24, 32, 48):
        a = n * (3 * c / (4 * math.pi)) ** (1 / 3)
        centre = np.arange(n) + 0.5 - n / 2
        z, y, x = np.meshgrid(centre, centre, centre, indexing="ij")
        (x * x + y * y + z * z < a * a).astype(np.uint8).tofile(f"{work}/sc.raw")
        subprocess.run([demfem, "properties", f"{work}/sc.raw", "--dims", str(n), str(n), str(n), "--only", "permeability",
                        "--lbm-periodic-sides", "--out", f"{work}/sc.json"], check=True, stdout=subprocess.DEVNULL)
        props = json.load(open(f"{work}/sc.json"))["properties"]
        k = props["permeability_voxel2"]["value"]
        measured = 2 * a * a / (9 * c * k)
        print(f"{c:6.3f} {n:4d} {a:7.2f} {measured:9.3f} {drag:8.3f} {measured / drag - 1:+8.2%} {props['lbm']['steps']:6d}")
