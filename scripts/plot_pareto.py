#!/usr/bin/python3
"""pareto.png from the sweep.csv that `validate CASE --sweep` writes: every DEM and FEM run's
discrepancy against the reference (the finest FEM) over its wall time, the limits, and the cheapest
run of each method that meets its limit (the DEM: the case tolerance; the FEM: a tenth of it)."""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(out_dir):
    with open(os.path.join(out_dir, "sweep.csv"), newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["reference"] != "true"]
    with open(os.path.join(out_dir, "sweep.json")) as f:
        summary = json.load(f)
    fig, ax = plt.subplots(figsize=(7.5, 5))
    styles = {("DEM", ""): ("o", "tab:red", "DEM"), ("FEM", "1"): ("s", "tab:blue", "FEM P1"), ("FEM", "2"): ("^", "tab:green", "FEM P2")}
    for key, (marker, colour, name) in styles.items():
        group = [r for r in rows if (r["model"], r["degree"]) == key]
        if not group:
            continue
        ax.scatter([float(r["wall_s"]) for r in group], [max(float(r["rel_rms_uz"]), 1e-5) for r in group],
                   marker=marker, color=colour, label=name, zorder=3)
        for r in group:
            ax.annotate(r["label"], (float(r["wall_s"]), max(float(r["rel_rms_uz"]), 1e-5)), fontsize=6,
                        xytext=(4, 3), textcoords="offset points")
    for model, colour in (("DEM", "tab:red"), ("FEM", "tab:blue")):
        limit = summary.get(f"{model.lower()}_limit_rel_rms_uz")
        if limit is not None:
            ax.axhline(limit, color=colour, ls="--", lw=0.8, label=f"{model} limit {limit:g}")
        best = summary.get(f"cheapest_{model}")
        if best is not None:
            ax.scatter([best["wall_s"]], [max(best["rel_rms_uz"], 1e-5)], s=260, facecolors="none", edgecolors="k",
                       linewidths=1.5, zorder=4, label=f"cheapest {model} within its limit")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time (s): sphere model + DEM run, or mesh + FEM solve")
    ax.set_ylabel("rel. RMS of u_z against the reference FEM")
    ref = summary["reference"]
    ax.set_title(f"{summary['case']}: speed against accuracy (reference {ref['label']}, {ref['size']} DoFs)", fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "pareto.png"), dpi=130)


if __name__ == "__main__":
    main(sys.argv[1])
