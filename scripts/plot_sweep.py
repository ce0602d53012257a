#!/usr/bin/python3
"""Plots of the sphere-model parameter sweep (paper Figs 5, 6, 7, 9, 10, 15), drawn only from the
long-form CSV written by `demfem sweep-spheres` (columns eps,r_max,r_min,metric,radius,value)."""
import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    data = defaultdict(dict)  # (metric, r_max, r_min) -> {eps or (eps, radius): value}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            eps, r_max, r_min = float(row["eps"]), float(row["r_max"]), float(row["r_min"])
            value, radius = float(row["value"]), float(row["radius"])
            key = (row["metric"], r_max, r_min)
            data[key][(eps, radius) if row["metric"] == "radius_count" else eps] = value
    return data


def label_rmax(r_max, largest):
    return f"R_max = {r_max:g}" + (" (no limit)" if r_max == largest else "")


def series(data, metric, r_max, r_min, with_initial=False):
    points = dict(data.get((metric, r_max, r_min), {}))
    if with_initial:
        points.update(data.get(("n_initial", r_max, r_min), {}))
    xs = sorted(points)
    return xs, [points[x] for x in xs]


def count_plot(data, r_maxes, r_min, path, title, metric="n_spheres"):
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for r_max in r_maxes:
        xs, ys = series(data, metric, r_max, r_min, with_initial=(metric == "n_spheres"))
        ax.plot(xs, ys, marker="o", ms=3, label=label_rmax(r_max, max(r_maxes)))
    ax.set_xlabel("relaxation ε (−0.1: one sphere per solid voxel)" if metric == "n_spheres" else "relaxation ε")
    ax.set_ylabel("number of spheres" if metric == "n_spheres" else "spheres of radius 0.5")
    ax.set_yscale("log")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(csv_path, out_dir):
    data = load(csv_path)
    r_maxes = sorted({k[1] for k in data}, reverse=True)
    r_mins = sorted({k[2] for k in data})
    eps_values = sorted({e for k, v in data.items() if k[0] == "n_spheres" for e in v})
    none = min(r_mins)

    count_plot(data, r_maxes[:1], none, f"{out_dir}/fig05_spheres_vs_eps.png", "Sphere count against ε (Fig. 5)")
    count_plot(data, r_maxes, none, f"{out_dir}/fig06_spheres_vs_eps_rmax.png", "Sphere count, R_max limits (Fig. 6)")
    if 1.0 in r_mins:
        count_plot(data, r_maxes, 1.0, f"{out_dir}/fig09_spheres_vs_eps_rmin1.png",
                   "Sphere count with R_min = 1 (Fig. 9)")
    count_plot(data, r_maxes, none, f"{out_dir}/fig10_smallest_vs_eps.png", "Spheres of radius 0.5 (Fig. 10)",
               metric="n_smallest")

    shown_eps = [e for e in (0.0, 0.5, 0.9, 1.5, 2.0) if e in eps_values] or eps_values[:5]

    def radius_distribution(ax, r_max):
        counts = data.get(("radius_count", r_max, none), {})
        for eps in shown_eps:
            radii = sorted(r for (e, r) in counts if e == eps)
            ax.plot(radii, [counts[(eps, r)] for r in radii], marker="o", ms=3, label=f"ε = {eps:g}")
        ax.set_yscale("log")
        ax.set_xlabel("sphere radius [voxels]")

    def volume_loss(ax, r_max):
        for r_min in r_mins:
            xs, ys = series(data, "volume_loss", r_max, r_min)
            _, se = series(data, "volume_loss_se", r_max, r_min)
            ax.errorbar(xs, [100 * y for y in ys], yerr=[200 * s for s in se], marker="o", ms=3, capsize=2,
                        label="no R_min" if r_min == 0 else f"R_min = {r_min:g}")
        ax.axhline(5, color="grey", ls="--", lw=0.8)
        ax.set_xlabel("relaxation ε")

    panels_per_rmax(r_maxes, radius_distribution, "number of spheres", "Radius distribution (Fig. 7)",
                    f"{out_dir}/fig07_radius_distribution.png")
    panels_per_rmax(r_maxes, volume_loss, "volume loss [%] (±2 s.e.)", "Volume loss (Fig. 15)",
                    f"{out_dir}/fig15_volume_loss.png")


def panels_per_rmax(r_maxes, draw, ylabel, title, path):
    """One panel per R_max, drawn by draw(ax, r_max), sharing the y axis."""
    fig, axes = plt.subplots(1, len(r_maxes), figsize=(4 * len(r_maxes), 3.8), squeeze=False, sharey=True)
    for ax, r_max in zip(axes[0], r_maxes):
        draw(ax, r_max)
        ax.set_title(label_rmax(r_max, max(r_maxes)))
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(ylabel)
    axes[0][-1].legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: plot_sweep.py SWEEP.csv OUT_DIR")
    main(sys.argv[1], sys.argv[2])
