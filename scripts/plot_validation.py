#!/usr/bin/python3
"""Validation figures drawn only from the CSV that `validate` writes (DESIGN.md §6):
displacement_vs_strain.png from displacements.csv (one panel per control point, DEM and FEM, as
the paper's Figs 18/20/22) and, when section_uz.csv exists, section_uz.png (z-displacement on a
cross-section, DEM above FEM, as Figs 17/19/21, and below them DEM - FEM)."""
import csv
import json
import math
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def displacement_plot(out_dir, onset):
    rows = read_rows(os.path.join(out_dir, "displacements.csv"))
    by_point = defaultdict(list)
    for r in rows:
        by_point[r["point"]].append(r)
    ids = list(by_point)
    cols = min(4, len(ids))
    nrows = math.ceil(len(ids) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.6 * cols, 3.2 * nrows), squeeze=False, sharex=True)
    for ax, pid in zip(axes.flat, ids):
        series = sorted(by_point[pid], key=lambda r: float(r["strain"]))
        strain = [float(r["strain"]) for r in series]
        ax.plot(strain, [float(r["fem_uz"]) for r in series], "k-", label="FEM")
        ax.plot(strain, [float(r["dem_uz"]) for r in series], "o", color="tab:red", ms=4, label="DEM")
        if onset is not None:
            ax.axvline(onset, color="grey", ls="--", lw=0.8, label="DEM pore-closing contact")
        ax.set_title(pid)
        ax.set_xlabel("strain")
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(ids):]:
        ax.set_visible(False)
    for row in axes:
        row[0].set_ylabel("u_z [voxels]")
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "displacement_vs_strain.png"), dpi=120)
    plt.close(fig)


def section_plot(out_dir):
    path = os.path.join(out_dir, "section_uz.csv")
    if not os.path.exists(path):
        return
    rows = read_rows(path)
    if not rows:
        # A section plane that holds no solid: say so in place of the figure.
        fig, ax = plt.subplots(figsize=(5, 1.5))
        ax.axis("off")
        ax.text(0.5, 0.5, "the section plane holds no solid voxel (choose [section] in the case)", ha="center", va="center")
        fig.savefig(os.path.join(out_dir, "section_uz.png"), dpi=120)
        plt.close(fig)
        return
    # The section plane is the coordinate that does not vary.
    coords = {a: {r[a] for r in rows} for a in "xyz"}
    normal = min(coords, key=lambda a: len(coords[a]))
    u_axis, v_axis = [a for a in "xyz" if a != normal]
    strains = sorted({float(r["strain"]) for r in rows})
    models = [m for m in ("DEM", "FEM") if any(r["model"] == m for r in rows)]
    values = [float(r["uz"]) for r in rows]
    vmin, vmax = min(values), max(values)
    # The last row, DEM - FEM at each point, on a scale symmetric about zero: where the two models part.
    uz = {(r["model"], float(r["strain"]), r[u_axis], r[v_axis]): float(r["uz"]) for r in rows}
    difference = {(s, u, v): value - uz[("FEM", s, u, v)] for (m, s, u, v), value in uz.items()
                  if m == "DEM" and ("FEM", s, u, v) in uz}
    rows_drawn = len(models) + (1 if difference else 0)
    span = max([abs(d) for d in difference.values()] or [1.0]) or 1.0
    fig, axes = plt.subplots(rows_drawn, len(strains), figsize=(3.2 * len(strains), 3.0 * rows_drawn), squeeze=False)
    for i, model in enumerate(models):
        for j, strain in enumerate(strains):
            sel = [r for r in rows if r["model"] == model and float(r["strain"]) == strain]
            ax = axes[i][j]
            sc = ax.scatter([float(r[u_axis]) for r in sel], [float(r[v_axis]) for r in sel],
                            c=[float(r["uz"]) for r in sel], s=4, marker="s", cmap="viridis", vmin=vmin, vmax=vmax)
            ax.set_aspect("equal")
            ax.set_title(f"{model}, strain {strain:g}", fontsize=9)
            ax.set_xlabel(u_axis)
            ax.set_ylabel(v_axis)
    fig.colorbar(sc, ax=axes[: len(models)], shrink=0.8, label="u_z [voxels]")
    if difference:
        for j, strain in enumerate(strains):
            sel = [(u, v, d) for (s, u, v), d in difference.items() if s == strain]
            ax = axes[len(models)][j]
            dc = ax.scatter([float(u) for u, _, _ in sel], [float(v) for _, v, _ in sel], c=[d for _, _, d in sel], s=4,
                            marker="s", cmap="RdBu_r", vmin=-span, vmax=span)
            ax.set_aspect("equal")
            ax.set_title(f"DEM - FEM, strain {strain:g}", fontsize=9)
            ax.set_xlabel(u_axis)
            ax.set_ylabel(v_axis)
        fig.colorbar(dc, ax=axes[len(models):], shrink=0.8, label="DEM - FEM u_z [voxels]")
    fig.suptitle(f"z-displacement on the section {normal} = {float(next(iter(coords[normal]))):g}")
    fig.savefig(os.path.join(out_dir, "section_uz.png"), dpi=120)
    plt.close(fig)


def main(out_dir):
    onset = None
    summary = os.path.join(out_dir, "summary.json")
    if os.path.exists(summary):
        with open(summary) as f:
            onset = json.load(f).get("metrics", {}).get("contact_onset_strain")
    displacement_plot(out_dir, onset)
    section_plot(out_dir)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: plot_validation.py RESULTS_DIR")
    main(sys.argv[1])
