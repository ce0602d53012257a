#!/usr/bin/python3
"""The plots of a fracture case (`validate bcc_fracture`, paper §4.4 Fig. 23), from the CSV it writes:
stress_strain.png (the stress-strain curve with its peak and the frames marked, the broken bonds by mode
against strain, the peak against the loading rate and time step of the convergence check) and
fracture_frames/strain_S.png (the spheres of each frame coloured by fragment, debris grey, with the bonds
broken so far: tension red, shear blue)."""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def column(rows, key):
    return [float(r[key]) for r in rows]


def stress_strain_figure(out_dir, summary):
    rows = read_csv(os.path.join(out_dir, "dem", "stress_strain.csv"))
    breaks = read_csv(os.path.join(out_dir, "dem", "breaks.csv"))
    fracture, paper = summary["fracture"], summary.get("paper", {})
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    ax = axes[0]
    ax.plot(column(rows, "strain"), [s / 1e3 for s in column(rows, "stress_zz")], color="k", lw=1, label="DEM")
    ax.plot([fracture["peak_strain"]], [fracture["peak_stress"] / 1e3], "*", color="tab:orange", ms=14,
            label=f"peak {fracture['peak_stress'] / 1e3:.3g} kPa at {fracture['peak_strain']:.4g}")
    frames = fracture["frames"]
    ax.plot([f["strain"] for f in frames], [f["stress_zz"] / 1e3 for f in frames], "o", color="tab:red", ms=5,
            label="frames")
    if "peak_stress" in paper and "peak_strain" in paper:
        label = f"paper's peak {paper['peak_stress'] / 1e3:.3g} kPa at {paper['peak_strain']:.3g}"
        if paper["peak_stress"] <= 3 * fracture["peak_stress"]:
            ax.plot([paper["peak_strain"]], [paper["peak_stress"] / 1e3], "D", mfc="none", color="tab:blue", ms=9,
                    label=label)
        else:  # drawn, it would flatten the curve: named instead
            ax.plot([], [], "D", mfc="none", color="tab:blue", label=label + " (off the scale)")
    ax.set_xlabel("axial strain")
    ax.set_ylabel("axial stress [kPa]")
    ax.set_title(f"{summary['case']}: stress-strain")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)

    ax = axes[1]
    for mode, colour in (("tension", "tab:red"), ("shear", "tab:blue")):
        strains = sorted(float(b["strain"]) for b in breaks if b["mode"] == mode)
        ax.step([0.0] + strains, range(len(strains) + 1), where="post", color=colour, label=f"{mode} ({len(strains)})")
    all_strains = sorted(float(b["strain"]) for b in breaks)
    ax.step([0.0] + all_strains, range(len(all_strains) + 1), where="post", color="k", lw=0.8,
            label=f"all ({len(all_strains)} of {fracture['bonds']} bonds)")
    ax.set_xlabel("axial strain")
    ax.set_ylabel("bonds broken")
    ax.set_title("bond breaks by mode")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)

    ax = axes[2]
    runs = summary["convergence"]["runs"]
    rate_runs = [r for r in runs if r["run"] != "half_time_step"]
    ax.plot([r["loading_transit_times"] for r in rate_runs], [r["peak_stress"] / 1e3 for r in rate_runs], "o-",
            color="k", label="loading rate halved each time")
    for r in runs:
        if r["run"] == "half_time_step":
            ax.plot([r["loading_transit_times"]], [r["peak_stress"] / 1e3], "s", mfc="none", color="tab:green", ms=9,
                    label=f"half the time step ({r['time_step']:.3g})")
        if r["run"] == summary["convergence"].get("reported_run"):
            ax.plot([r["loading_transit_times"]], [r["peak_stress"] / 1e3], "*", color="tab:orange", ms=14,
                    label="reported run")
    if runs:
        ax.set_xscale("log")
    ax.set_xlabel("loading time [P-wave transit times]")
    ax.set_ylabel("peak stress [kPa]")
    tol = summary["convergence"]["peak_tolerance"]
    ax.set_title(f"convergence (tolerance {100 * tol:.3g} % per halving)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "stress_strain.png"), dpi=110)
    plt.close(fig)


def frame_figures(out_dir, summary):
    spheres = read_csv(os.path.join(out_dir, "fracture_frames.csv"))
    breaks = read_csv(os.path.join(out_dir, "dem", "breaks.csv"))
    folder = os.path.join(out_dir, "fracture_frames")
    os.makedirs(folder, exist_ok=True)
    by_strain = {}
    for s in spheres:
        by_strain.setdefault(float(s["strain"]), []).append(s)
    frames = {round(f["strain"], 12): f for f in summary["fracture"]["frames"]}
    cmap = plt.get_cmap("tab10")
    for strain, group in sorted(by_strain.items()):
        fig = plt.figure(figsize=(12, 5.6))
        pieces_ax = fig.add_subplot(1, 2, 1, projection="3d")
        breaks_ax = fig.add_subplot(1, 2, 2, projection="3d")
        debris = [s for s in group if float(s["fragment"]) < 0]
        pieces = [s for s in group if float(s["fragment"]) >= 0]
        size = [0.6 * float(s["radius"]) ** 2 for s in pieces]
        pieces_ax.scatter(column(pieces, "x"), column(pieces, "y"), column(pieces, "z"), s=size, alpha=0.5,
                          c=[cmap(int(float(s["fragment"])) % 10) for s in pieces], depthshade=False)
        if debris:
            pieces_ax.scatter(column(debris, "x"), column(debris, "y"), column(debris, "z"), s=1, alpha=0.4,
                              color="0.55", depthshade=False, label=f"debris ({len(debris)} spheres)")
            pieces_ax.legend(fontsize=7, loc="upper left", markerscale=4)
        record = frames.get(round(strain, 12))
        pieces_title = "fragments (colour), debris grey"
        if record is not None:
            pieces_title = (f"{record['fragments']} fragment(s), largest {100 * record['largest_fragment_share']:.0f} % "
                            "of the spheres; debris grey")
        pieces_ax.set_title(pieces_title, fontsize=9)
        for mode, colour in (("tension", "tab:red"), ("shear", "tab:blue")):
            done = [b for b in breaks if b["mode"] == mode and float(b["strain"]) <= strain]
            breaks_ax.scatter(column(done, "x"), column(done, "y"), column(done, "z"), s=1.5, color=colour,
                              label=f"broken in {mode} ({len(done)})", depthshade=False)
        breaks_ax.set_title("bonds broken so far", fontsize=9)
        breaks_ax.legend(fontsize=7, loc="upper left", markerscale=4)
        for ax in (pieces_ax, breaks_ax):
            ax.set_xlabel("x")
            ax.set_ylabel("y")
            ax.set_zlabel("z")
        title = f"{summary['case']}: strain {strain:.4g}"
        if record is not None:
            title += f", stress {record['stress_zz'] / 1e3:.3g} kPa"
        fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(os.path.join(folder, f"strain_{strain:.4f}.png"), dpi=90)
        plt.close(fig)


def main(out_dir):
    with open(os.path.join(out_dir, "summary.json")) as f:
        summary = json.load(f)
    stress_strain_figure(out_dir, summary)
    frame_figures(out_dir, summary)


if __name__ == "__main__":
    main(sys.argv[1])
