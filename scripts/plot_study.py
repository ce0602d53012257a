"""Figures of a strain study (issue 17; the paper's Figs 25-33) from its study.csv: per property, the histogram of
the values at strain 0, and the normalised value against strain (mean, with the smallest and largest sample as
bounds). Usage: plot_study.py study.csv FIGURES_DIR"""
import csv
import os
import sys
from collections import defaultdict

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main(path, folder):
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


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
