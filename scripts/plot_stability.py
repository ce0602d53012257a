#!/usr/bin/python3
"""stability.png from the stability.csv that `validate CASE --stability` writes: one panel per knob, the
control points' rel. RMS u_z against the knob's reference over the knob's values, the limit, safe values
as filled circles, failing ones as red crosses (a run that blew up or was refused has no error: its cross
sits on the panel's top edge with its reason), the case's own setting ringed."""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TITLES = {
    "time_step_factor": "DEM time step (x stable estimate)",
    "loading_transit_times": "DEM loading (transit times to the case's strain)",
    "damping_ratio": "DEM damping ratio beta",
    "eps": "DEM sphere model eps (vs FEM)",
    "min_dihedral_deg": "FEM mesh: minimum dihedral angle (deg)",
    "degree": "FEM degree on the case's mesh",
    "strain": "FEM: strain (self-contact)",
}


def number(text):
    return float(text) if text not in ("", None) else math.nan


def main(out_dir):
    with open(os.path.join(out_dir, "stability.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(out_dir, "stability.json")) as f:
        summary = json.load(f)
    knobs = [k["knob"] for k in summary["knobs"]]
    columns = 4
    lines = math.ceil(len(knobs) / columns)
    fig, axes = plt.subplots(lines, columns, figsize=(4.2 * columns, 3.4 * lines), squeeze=False)
    for ax, knob_summary in zip(axes.flat, summary["knobs"]):
        knob = knob_summary["knob"]
        group = [r for r in rows if r["knob"] == knob]
        ax.set_title(TITLES.get(knob, knob), fontsize=9)
        if knob == "strain":  # the FEM's self-contact: safe below the first contact, not physical beyond it
            safe = [number(r["value"]) for r in group if r["status"] == "safe"]
            touch = [number(r["value"]) for r in group if r["status"] == "fails"]
            end = max(safe + touch)
            ax.barh([0], [touch[0] if touch else end], color="tab:green", height=0.5)
            if touch:
                ax.barh([0], [end * 1.5 - touch[0]], left=[touch[0]], color="tab:red", height=0.5)
                ax.annotate(f"self-contact at {touch[0]:.3g}", (touch[0], 0.3), fontsize=8, xytext=(3, 0), textcoords="offset points")
            else:
                ax.annotate(f"no self-contact up to {end:g}", (0, 0.3), fontsize=8)
            ax.set_yticks([])
            ax.set_ylim(-0.5, 0.6)
            ax.set_xlabel("strain", fontsize=8)
            ax.tick_params(labelsize=7)
            continue
        errors = [number(r["rel_rms_uz"]) for r in group if not math.isnan(number(r["rel_rms_uz"]))]
        limit = number(group[0]["limit"]) if group else math.nan
        floor = 1e-5
        top = max(errors + ([limit] if not math.isnan(limit) else []) + [1e-3]) * 3
        for r in group:
            x, e = number(r["value"]), number(r["rel_rms_uz"])
            y = top if math.isnan(e) else max(e, floor)
            if r["status"] == "fails":
                ax.scatter([x], [y], marker="x", color="tab:red", s=50, zorder=3)
                if math.isnan(e):
                    ax.annotate(r["reason"][:40], (x, y), fontsize=6, color="tab:red", xytext=(-4, -12),
                                textcoords="offset points", ha="right")
            else:
                ax.scatter([x], [y], marker="o", color="tab:green" if r["reference"] != "true" else "k", s=30, zorder=3)
            if knob == "eps" and r["volume_loss"]:
                ax.annotate(f"vol. loss {number(r['volume_loss']):.2f}", (x, y), fontsize=6, rotation=60, xytext=(2, 4),
                            textcoords="offset points")
            if r["case_setting"] == "true":
                ax.scatter([x], [y], s=180, facecolors="none", edgecolors="k", linewidths=1.2, zorder=4)
        if not math.isnan(limit):
            ax.axhline(limit, color="tab:red", ls="--", lw=0.8)
        ax.set_yscale("log")
        ax.set_ylim(floor, top * 1.5)
        ax.set_ylabel("rel. RMS u_z vs reference", fontsize=8)
        ax.set_xlabel(knob_summary["unit"] or knob, fontsize=8)
        if knob == "degree":
            ax.set_xticks([1, 2], ["P1", "P2"])
            ax.set_xlim(0.5, 2.5)
        if knob_summary["towards_failure"] == "lower":
            ax.invert_xaxis()
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(knobs):]:
        ax.axis("off")
    fig.suptitle(f"{summary['case']}: stability map (black: each knob's reference, green: safe, red x: fails, "
                 f"ringed: the case's setting; dashed: the limit)", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "stability.png"), dpi=120)


if __name__ == "__main__":
    main(sys.argv[1])
