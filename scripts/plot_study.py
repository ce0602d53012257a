"""Figures of a strain study (issue 17; the paper's Figs 25-33) from its study.csv: per property, the histogram of
the values at strain 0, and the normalised value against strain (mean, with the smallest and largest sample as
bounds); from its models.csv, when the study runs a grid of sphere models (the paper's §3.2, Tables 2-3), the DEM
modulus over the reference model's against eps, a line per R_max and R_min. Usage:
plot_study.py study.csv models.csv FIGURES_DIR"""
import csv
import os
import sys
from collections import defaultdict

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def plot_model_grid(path, folder):
    lines = defaultdict(lambda: defaultdict(list))  # (r_max, r_min) -> eps -> modulus ratios over the subvolumes
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row["modulus_ratio"] and row["eps"]:
                lines[(row["r_max"], row["r_min"])][float(row["eps"])].append(float(row["modulus_ratio"]))
    if sum(len(cells) for cells in lines.values()) < 2:
        return
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for (r_max, r_min), cells in sorted(lines.items(), key=lambda kv: (kv[0][1], float(kv[0][0] or "inf"))):
        eps = sorted(cells)
        ax.plot(eps, [sum(cells[e]) / len(cells[e]) for e in eps], "o-",
                label=f"R_max {r_max or 'none'}, R_min {r_min or 'none'}")
    ax.set_yscale("log")
    ax.set_xlabel("relaxation eps")
    ax.set_ylabel("DEM modulus / the reference model's")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "modulus_grid.png"), dpi=120)
    plt.close(fig)


def main(path, models, folder):
    values = defaultdict(list)      # property -> values at strain 0
    normalised = defaultdict(lambda: defaultdict(list))  # property -> strain -> normalised values
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            strain = float(row["strain"])
            if strain == 0.0:
                values[row["property"]].append(float(row["value"]))
            if row["normalised"]:
                normalised[row["property"]][strain].append(float(row["normalised"]))
    os.makedirs(folder, exist_ok=True)
    for prop in sorted(values):
        fig, (hist, trend) = plt.subplots(1, 2, figsize=(10, 4))
        hist.hist(values[prop], bins=max(5, min(30, len(values[prop]) // 3)), color="tab:blue", edgecolor="white")
        hist.set_xlabel(f"{prop} at strain 0")
        hist.set_ylabel("samples")
        strains = sorted(normalised[prop])
        means = [sum(v) / len(v) for v in (normalised[prop][s] for s in strains)]
        trend.fill_between(strains, [min(normalised[prop][s]) for s in strains], [max(normalised[prop][s]) for s in strains],
                           color="tab:orange", alpha=0.3, label="smallest to largest sample")
        trend.plot(strains, means, "o-", color="tab:orange", label="mean")
        trend.set_xlabel("nominal strain")
        trend.set_ylabel(f"{prop} / its value at strain 0")
        trend.legend()
        fig.suptitle(f"{prop}: {len(values[prop])} samples")
        fig.tight_layout()
        fig.savefig(os.path.join(folder, f"{prop}.png"), dpi=120)
        plt.close(fig)
    plot_model_grid(models, folder)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3])
