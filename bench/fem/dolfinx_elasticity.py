"""FEniCSx (dolfinx 0.5, Debian python3-dolfinx) peer of `demfem fem` for bench/fem.sh.

Solves the same mesh with the same boundary conditions, pins, material, degree and PETSc
GAMG settings as the demfem run described by its fem.json, then prints the time ratio and the
largest displacement difference at the demfem run's evaluation points (fem-meshing.md §5).
Run with /usr/bin/python3 (the pyenv python on PATH does not see dist-packages).

usage: dolfinx_elasticity.py MESH.msh DEMFEM_FEM.json OUT.json
"""
import json
import sys
import time

import gmsh
import numpy as np
import ufl
from dolfinx import fem, geometry, mesh as dmesh
from dolfinx.io import gmshio
from dolfinx.fem.petsc import apply_lifting, assemble_matrix, assemble_vector, set_bc
from mpi4py import MPI
from petsc4py import PETSc


def main():
    msh_path, ref_path, out_path = sys.argv[1:4]
    comm = MPI.COMM_WORLD
    with open(ref_path) as f:
        ref = json.load(f)
    t0 = time.perf_counter()
    # gmshio.read_from_msh is broken in 0.5.2 (NameError); model_to_mesh works (fem-meshing.md §5).
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    if comm.rank == 0:
        gmsh.merge(msh_path)
    msh, _, _ = gmshio.model_to_mesh(gmsh.model, comm, 0, gdim=3)
    gmsh.finalize()
    t_mesh = time.perf_counter() - t0
    # dolfinx 0.5.2 on more than one rank gives a pinch vertex (one whose tets form two
    # face-connected groups touching only there, common in non-manifold CGAL meshes) one copy per
    # rank when the partition boundary passes through it: the mesh then has extra vertices and
    # is cut at that pinch, a different problem (measured here: 2-3 extra vertices, E_eff off by
    # 1e-5, displacements by up to 3e-4). Counted, so the comparison says when it does not hold.
    split_vertices = msh.topology.index_map(0).size_global - ref["vertices"]

    E, nu, degree = ref["young_modulus"], ref["poisson_ratio"], ref["degree"]
    lo, hi = ref["box"]["lo"], ref["box"]["hi"]
    strains = ref["strains"]
    strain = max(strains, key=abs)
    height = hi[2] - lo[2]
    area = (hi[0] - lo[0]) * (hi[1] - lo[1])
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))

    t0 = time.perf_counter()
    V = fem.VectorFunctionSpace(msh, ("Lagrange", degree))
    fdim = 2
    tol = 1e-6 * height
    bottom = dmesh.locate_entities_boundary(msh, fdim, lambda x: np.abs(x[2] - lo[2]) < tol)
    top = dmesh.locate_entities_boundary(msh, fdim, lambda x: np.abs(x[2] - hi[2]) < tol)
    bcs = []
    if ref["boundary_condition"] == "roller":
        for facets, value in ((bottom, 0.0), (top, -strain * height)):
            dofs = fem.locate_dofs_topological(V.sub(2), fdim, facets)
            bcs.append(fem.dirichletbc(PETSc.ScalarType(value), dofs, V.sub(2)))
        # The same pinned vertices as demfem (the in-plane rigid modes).
        for pin in ref["pins"]:
            px, py, pz = pin["xyz"]
            at_pin = lambda x, px=px, py=py, pz=pz: (np.abs(x[0] - px) < tol) & (np.abs(x[1] - py) < tol) & (np.abs(x[2] - pz) < tol)
            for component, flag in ((0, pin["u_x"]), (1, pin["u_y"])):
                if not flag:
                    continue
                sub = V.sub(component)
                collapsed, _ = sub.collapse()
                dofs = fem.locate_dofs_geometrical((sub, collapsed), at_pin)
                zero = fem.Function(collapsed)
                bcs.append(fem.dirichletbc(zero, dofs, sub))
    else:
        for facets, value in ((bottom, 0.0), (top, -strain * height)):
            dofs = fem.locate_dofs_topological(V, fdim, facets)
            bcs.append(fem.dirichletbc(np.array([0.0, 0.0, value], dtype=PETSc.ScalarType), dofs, V))

    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)

    def sigma(w):
        eps = ufl.sym(ufl.grad(w))
        return lam * ufl.tr(eps) * ufl.Identity(3) + 2 * mu * eps

    a = fem.form(ufl.inner(sigma(u), ufl.sym(ufl.grad(v))) * ufl.dx)
    L = fem.form(ufl.inner(fem.Constant(msh, PETSc.ScalarType((0.0, 0.0, 0.0))), v) * ufl.dx)
    A = assemble_matrix(a, bcs=bcs)
    A.assemble()
    b = assemble_vector(L)
    apply_lifting(b, [a], [bcs])
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    set_bc(b, bcs)
    t_assembly = time.perf_counter() - t0

    t0 = time.perf_counter()
    # Rigid-body near-null-space from the owned node coordinates (block size 3).
    owned_nodes = V.dofmap.index_map.size_local
    coords = V.tabulate_dof_coordinates()[:owned_nodes].reshape(-1)
    coord_vec = PETSc.Vec().createWithArray(coords.copy(), bsize=3, comm=comm)
    A.setNearNullSpace(PETSc.NullSpace().createRigidBody(coord_vec))
    A.setOption(PETSc.Mat.Option.SPD, True)
    ksp = PETSc.KSP().create(comm)
    ksp.setOperators(A)
    ksp.setType("cg")
    ksp.setNormType(PETSc.KSP.NormType.UNPRECONDITIONED)
    ksp.setTolerances(rtol=1e-8, atol=0.0, max_it=5000)
    pc = ksp.getPC()
    pc.setType("gamg")
    if degree == 2:
        PETSc.Options()["pc_gamg_agg_nsmooths"] = 0
    ksp.setFromOptions()
    uh = fem.Function(V)
    ksp.solve(b, uh.vector)
    uh.x.scatter_forward()
    if ksp.getConvergedReason() < 0:
        raise RuntimeError(f"dolfinx CG failed: reason {ksp.getConvergedReason()}")
    t_solve = time.perf_counter() - t0

    # Reaction: (K u) summed over the top z-DoFs, K without boundary conditions.
    residual = assemble_vector(fem.form(ufl.action(ufl.inner(sigma(u), ufl.sym(ufl.grad(v))) * ufl.dx, uh)))
    residual.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    top_z = fem.locate_dofs_topological(V.sub(2), fdim, top)
    owned = top_z[top_z < owned_nodes * 3]
    force = comm.allreduce(residual.array[owned].sum(), op=MPI.SUM)
    e_eff = (-force / area) / strain

    # Displacements at demfem's evaluation points.
    points = np.array([p["evaluated_at"] for p in ref["points"]], dtype=np.float64).reshape(-1, 3)
    tree = geometry.BoundingBoxTree(msh, 3)
    colliding = geometry.compute_colliding_cells(msh, geometry.compute_collisions(tree, points), points)
    values = np.zeros((len(points), 3))
    found = np.zeros(len(points))
    for i, p in enumerate(points):
        cells = colliding.links(i)
        if len(cells) > 0:
            values[i] = uh.eval(p, cells[:1])
            found[i] = 1
    values = comm.allreduce(values, op=MPI.SUM) / np.maximum(comm.allreduce(found, op=MPI.SUM), 1)[:, None]

    if comm.rank == 0:
        demfem_u = np.array([p["u"][strains.index(strain)] for p in ref["points"]])
        scale = np.abs(demfem_u).max()
        # demfem reports u_x, u_y without the in-plane rigid motion the pins choose (zero mean translation
        # and rotation per component), dolfinx with the pins' choice: the two differ by an in-plane rigid
        # motion per component. With one component it is the least-squares rigid fit of the difference at
        # the points, removed before comparing; u_z does not depend on it.
        diff = values - demfem_u
        if ref["components"] == 1 and len(points) >= 3:
            centre = points[:, :2].mean(axis=0)
            dx, dy = points[:, 0] - centre[0], points[:, 1] - centre[1]
            rows = np.block([[np.ones((len(points), 1)), np.zeros((len(points), 1)), -dy[:, None]],
                             [np.zeros((len(points), 1)), np.ones((len(points), 1)), dx[:, None]]])
            fit, *_ = np.linalg.lstsq(rows, np.concatenate([diff[:, 0], diff[:, 1]]), rcond=None)
            diff[:, 0] -= fit[0] - fit[2] * dy
            diff[:, 1] -= fit[1] + fit[2] * dx
        max_diff = np.abs(diff).max() / scale
        st = ref["stage_s"]
        # The same work as dolfinx's timed part: DoFs and constraints, sparsity, assembly, solve.
        demfem_time = sum(st.get(k, 0) for k in ("dofs_constraints_s", "sparsity_s", "assembly_s", "solve_s"))
        dolfinx_time = t_assembly + t_solve
        result = {"dofs": V.dofmap.index_map.size_global * 3, "iterations": ksp.getIterationNumber(), "E_eff": e_eff,
                  "E_eff_demfem": ref["E_eff"], "max_rel_displacement_difference": max_diff, "mesh_s": t_mesh,
                  "assembly_s": t_assembly, "solve_s": t_solve, "ranks": comm.size, "split_vertices": split_vertices}
        with open(out_path, "w") as f:
            json.dump(result, f, indent=2)
        print(f"dolfinx {ref_path}: {result['dofs']} DoFs, {result['iterations']} its, E_eff {e_eff:.6g} "
              f"(demfem {ref['E_eff']:.6g}), assembly+solve {dolfinx_time:.2f} s vs demfem {demfem_time:.2f} s "
              f"(ratio demfem/dolfinx {demfem_time / dolfinx_time:.2f}), max displacement difference {max_diff:.2e} (relative)")
        if split_vertices != 0:
            print(f"  not the same problem: dolfinx 0.5.2 split {split_vertices} pinch vertices between its {comm.size} ranks "
                  f"(a dolfinx bug on non-manifold meshes); compare displacements with its 1-rank run")


if __name__ == "__main__":
    main()
