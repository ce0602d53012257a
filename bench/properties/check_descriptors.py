"""Independent check of `demfem properties` (issue 16): the same descriptors computed with numpy and scipy from
their definitions (docs/research/properties.md §4), printed beside demfem's with the relative difference.

    /usr/bin/python3 check_descriptors.py IMAGE.raw NX NY NZ PROPS.json

IMAGE.raw: uint8, x fastest, nonzero = solid. Figures are printed, not asserted (bench/properties.sh).
"""
import json
import sys

import numpy as np
from scipy import ndimage


def main():
    path, nx, ny, nz, props_path = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
    solid = np.fromfile(path, dtype=np.uint8).reshape(nz, ny, nx) != 0  # array order z, y, x
    pore = ~solid
    ours = json.load(open(props_path))["properties"]
    rows = []
    phi = pore.mean()
    rows.append(("porosity", phi, ours["porosity"]["value"]))
    faces = sum(np.count_nonzero(np.diff(pore.astype(np.int8), axis=a)) for a in range(3))
    rows.append(("specific_surface_area", faces / pore.size, ours["specific_surface_area"]["value"]))
    s2_ours = ours["two_point_correlation"]["s2"]
    s2 = []
    for r in range(len(s2_ours)):
        values = []
        for a in range(3):
            n = pore.shape[a]
            if r >= n:
                continue
            first = np.take(pore, range(0, n - r), axis=a)
            second = np.take(pore, range(r, n), axis=a)
            values.append(np.mean(first & second))
        s2.append(np.mean(values))
    rows.append(("two_point_correlation (max |diff| over r)", 0.0, float(np.max(np.abs(np.array(s2) - np.array(s2_ours))))))
    # Gliding box of side 4: the mean of a 4^3 box over its valid positions, times 4^3 pore voxels.
    box = 4
    mean_box = ndimage.uniform_filter(pore.astype(np.float64), size=box, mode="constant", origin=-(box // 2))
    valid = mean_box[: nz - box + 1, : ny - box + 1, : nx - box + 1] * box**3
    lac = np.mean(valid**2) / np.mean(valid) ** 2
    rows.append(("lacunarity (gliding box, 4)", lac, ours["lacunarity"]["gliding_box"]))
    # Box counting on the sides demfem used: tiles holding both phases.
    counts = []
    for side in ours["fractal_dimension"]["box_sides"]:
        mixed = 0
        for k in range(0, nz, side):
            for j in range(0, ny, side):
                for i in range(0, nx, side):
                    block = pore[k : k + side, j : j + side, i : i + side]
                    mixed += bool(block.any() and not block.all())
        counts.append(mixed)
    sides = np.array(ours["fractal_dimension"]["box_sides"], dtype=float)
    keep = np.array(counts) > 0
    dimension = np.polyfit(np.log(1 / sides[keep]), np.log(np.array(counts)[keep]), 1)[0]
    rows.append(("fractal_dimension", dimension, ours["fractal_dimension"]["value"]))
    # Succolarity from x = 0: pore components (face connectivity) touching the x = 0 face.
    labels, _ = ndimage.label(pore)
    entry = np.unique(labels[:, :, 0][labels[:, :, 0] > 0])
    wet = np.isin(labels, entry)
    k = 5
    weighted = pressure = 0.0
    for z0 in range(0, nz - k + 1, k):
        for y0 in range(0, ny - k + 1, k):
            for x0 in range(0, nx - k + 1, k):
                depth = x0 + k / 2
                weighted += wet[z0 : z0 + k, y0 : y0 + k, x0 : x0 + k].mean() * depth
                pressure += depth
    rows.append(("succolarity (5)", weighted / pressure, ours["succolarity"]["value"]))
    print(f"{'descriptor':44s} {'numpy/scipy':>14s} {'demfem':>14s} {'rel. diff':>10s}")
    for name, reference, value in rows:
        diff = abs(value - reference) / abs(reference) if reference else abs(value)
        print(f"{name:44s} {reference:14.8g} {value:14.8g} {diff:10.2e}")


if __name__ == "__main__":
    main()
