#!/usr/bin/python3
"""PREFIX_section.png from PREFIX_section.csv that `demfem properties --lbm-field PREFIX` writes: the LBM
velocity magnitude on the section z = nz/2 (flow along x), solid and non-percolating pore in grey."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(prefix):
    with open(prefix + "_section.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    nx = max(int(r["x"]) for r in rows) + 1
    ny = max(int(r["y"]) for r in rows) + 1
    speed = np.full((ny, nx), np.nan)
    for r in rows:
        if r["flowing"] == "1":
            speed[int(r["y"]), int(r["x"])] = float(r["speed"])
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    ax.set_facecolor("0.6")
    image = ax.imshow(speed, origin="lower", cmap="viridis", interpolation="nearest")
    fig.colorbar(image, ax=ax, label="|u| (lattice units)")
    ax.set_xlabel("x (voxel), flow direction")
    ax.set_ylabel("y (voxel)")
    ax.set_title(f"LBM velocity magnitude, section z = {rows[0]['z']}")
    fig.tight_layout()
    fig.savefig(prefix + "_section.png", dpi=120)


if __name__ == "__main__":
    main(sys.argv[1])
