#pragma once
// Linear-elastic FEM of the meshed sample (DESIGN.md §5, issue 4): deal.II 9.4 FE_SimplexP
// (degree 1 or 2) on tetrahedra, PETSc CG + GAMG, MPI. No deal.II or PETSc types here.
#include <array>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "demfem/meshing/tet_mesh.hpp"

namespace demfem::fem {

/// Plate boundary conditions matching the DEM walls (DESIGN.md §5).
enum class Loading {
  /// bottom u_z = 0, top u_z = -strain*H, lateral faces and in-plane motion free; the rigid-body
  /// modes left free (x, y translation, rotation about z) are pinned per component.
  roller_roller,
  /// bottom u = 0, top u = (0, 0, -strain*H).
  clamped_clamped,
};
const char* loading_name(Loading loading);
Loading loading_from_name(const std::string& name);  // "roller" | "clamped"; InputError otherwise

struct Material {
  double young_modulus = 50e9;  // Pa (the paper's validation value)
  double poisson_ratio = 0.3;
};

/// Solver settings from fem-meshing.md §8b: CG on the unpreconditioned residual, rtol 1e-8,
/// GAMG with block size 3 and the six rigid-body modes as near-null-space; unsmoothed
/// aggregation for P2 (single solves), PETSc's smoothed default for P1. "mumps" is a direct
/// Cholesky reference for small problems. PETSC_OPTIONS can override anything (KSPSetFromOptions).
struct SolverOptions {
  std::string preconditioner = "gamg";  // "gamg" | "mumps"
  double relative_tolerance = 1e-8;
  int max_iterations = 5000;
  int gamg_agg_nsmooths = -1;           // -1: 0 for degree 2, PETSc default for degree 1
};

struct Problem {
  Material material;
  int degree = 2;
  Loading loading = Loading::roller_roller;
  SolverOptions solver;
  /// Strain levels (positive = compression: the top moves down by strain*H).
  std::vector<double> strains{0.01};
  /// Points (voxel units) where the displacement is reported.
  std::vector<std::array<double, 3>> points;
  /// Directory for fem.pvd + one .vtu per strain (displacement, strain, stress, von Mises);
  /// empty: no ParaView output.
  std::string vtu_directory;
};

struct PointDisplacement {
  std::array<double, 3> point{};
  /// A point outside the mesh (in a pore) is evaluated at the mesh's nearest point (on its boundary) instead.
  bool inside = true;
  std::array<double, 3> evaluated_at{};
  std::vector<std::array<double, 3>> displacement;  // one per strain
};

/// A vertex whose in-plane displacement is pinned (roller-roller only): u_x = u_y = 0 at the
/// first pin of each component, u_y = 0 at the second.
struct PinnedVertex {
  std::array<double, 3> xyz{};
  bool x = false, y = false;
};

struct Result {
  std::size_t cells = 0, vertices = 0, dofs = 0, components = 0, ranks = 1;
  int degree = 0;
  Loading loading = Loading::roller_roller;
  Material material;
  double height = 0, area = 0;  // H and A of the loading box, taken from the mesh
  meshing::Box box;
  std::vector<PinnedVertex> pins;
  std::vector<double> strains;
  /// One linear solve at the reference strain (the largest in magnitude); every other strain is that
  /// solution scaled (exact: the problem is linear and every prescribed displacement is
  /// proportional to the strain).
  int iterations = 0;
  double relative_residual = 0;  // ||b - A x|| / ||b|| after the solve (unpreconditioned)
  std::vector<double> reaction_force;  // z force of the top plate on the sample per strain (< 0 in compression)
  double effective_modulus = 0;        // E_eff = (-F/A) / strain
  std::vector<PointDisplacement> points;
  std::map<std::string, double> stage_seconds;  // wall seconds per stage (rank 0)
  double wall_s = 0;
  double cpu_s = 0;  // CPU seconds of this rank's process during solve()
  std::vector<std::string> vtu_files;
};

/// Throws InputError naming the first bad field of problem (degree, material, strains, solver); solve()
/// calls it, and a caller can call it before it starts anything else.
void check_problem(const Problem& problem);

/// Solves the problem on mesh (identical on every rank; see broadcast_mesh). Collective over
/// MPI_COMM_WORLD; an MpiSession must be alive. Throws RunError for a singular system (a
/// face-connected component that touches neither loaded plane, or that only a rigid-body pin
/// would hold), for non-convergence, or for an inverted cell; InputError for a bad problem.
Result solve(const meshing::TetMesh& mesh, const Problem& problem);

/// fem.json content: cells, dofs, degree, iterations, reaction_force, E_eff, wall_s, stage
/// times, points, versions of deal.II / PETSc.
nlohmann::json to_json(const Result& result);

/// A structured box [0,lx]x[0,ly]x[0,lz] of n[0]*n[1]*n[2] hexahedra, each split into tets by
/// deal.II (GridGenerator::subdivided_hyper_rectangle + convert_hypercube_to_simplex_mesh), as a
/// finalized TetMesh. Used for the patch and solid-box tests and the benchmark.
meshing::TetMesh structured_box_mesh(const std::array<unsigned, 3>& n, const std::array<double, 3>& lengths);

}  // namespace demfem::fem
