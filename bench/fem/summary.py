"""Prints the bench/fem.sh tables from the mesh statistics and fem.json files.

usage: summary.py OUT_DIR SIZE... -- P2_SIZE...
"""
import json
import os
import sys


def load(path):
    with open(path) as f:
        return json.load(f)


def main():
    out = sys.argv[1]
    args = sys.argv[2:]
    split = args.index("--") if "--" in args else len(args)
    sizes, p2_sizes = args[:split], args[split + 1:]
    print("\nmesh (100^3 Berea crop, CGAL Mesh_3, protected box features, perturb+exude 5 deg)")
    print(f"{'fs':>5} {'vertices':>9} {'tets':>9} {'min dih':>8} {'mean dih':>8} {'vol/voxel':>9} {'top/voxel':>9} {'wall s':>7}")
    for fs in sizes:
        s = load(os.path.join(out, f"berea_fs{fs}.json"))
        q = s["mesh"]["quality"]
        print(f"{fs:>5} {q['vertices']:>9} {q['tets']:>9} {q['min_dihedral_deg']:>8.2f} {q['mean_dihedral_deg']:>8.1f} "
              f"{s['mesh']['volume_ratio']:>9.4f} {q['top_area'] / 9040:>9.4f} {s['mesh']['wall_s']:>7.1f}")
    print("\nFEM (roller-roller, strain 0.01, E_eff/E; stage wall seconds of rank 0: read = .msh read and cleanup,"
          " tria = components, pins and the distributed triangulation, amg/cg = the two parts of solve;"
          " total = the whole `demfem fem` command; cpu = rank 0 CPU s in the solver)")
    print(f"{'run':>16} {'DoFs':>9} {'its':>4} {'E_eff/E':>9} {'read':>6} {'tria':>6} {'dofs':>6} {'spars':>6} {'assem':>6}"
          f" {'amg':>6} {'cg':>6} {'total':>7} {'cpu':>7}")
    runs = [f"p1_fs{fs}_np{np}" for fs in sizes for np in (1, 2)] + [f"p2_fs{fs}_np2" for fs in p2_sizes]
    for run in runs:
        path = os.path.join(out, run, "fem.json")
        if not os.path.exists(path):
            continue
        d = load(path)
        st = d["stage_s"]
        tria = st.get("triangulation_s", 0) + st.get("components_pins_s", 0)
        print(f"{run:>16} {d['dofs']:>9} {d['iterations']:>4} {d['E_eff_over_E']:>9.5f} {st['mesh_s']:>6.1f} {tria:>6.1f} "
              f"{st['dofs_constraints_s']:>6.1f} {st['sparsity_s']:>6.1f} {st['assembly_s']:>6.1f} {st['solve_amg_setup_s']:>6.1f} "
              f"{st['solve_cg_s']:>6.1f} {d['wall_s']:>7.1f} {d['cpu_s']:>7.1f}")


if __name__ == "__main__":
    main()
