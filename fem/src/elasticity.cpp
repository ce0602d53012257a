// Linear elasticity on the tetrahedral mesh: assembly, plate boundary conditions, PETSc CG + GAMG
// with the rigid-body near-null-space, reaction force, control-point displacements
// (fem-meshing.md §3, §4, §7, §8b).
#include <deal.II/base/function.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_simplex_p.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/petsc_sparse_matrix.h>
#include <deal.II/lac/sparsity_tools.h>
#include <deal.II/numerics/vector_tools_boundary.h>

#include <petscksp.h>
#include <sys/resource.h>
#include <petscversion.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include <fmt/format.h>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "point_location.hpp"
#include "system.hpp"

namespace demfem::fem {
namespace {

using namespace dealii;
using meshing::TetMesh;

// CPU seconds of this process (rank 0's figure is what fem-meshing.md tabulates on the loaded
// machine, where wall time was 1-2.5x the CPU time).
double cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

void petsc_check(PetscErrorCode code, const char* what) {
  if (code != 0) throw RunError(fmt::format("PETSc error {} in {}", static_cast<int>(code), what));
}

// Which loaded planes each face-connected component touches; the rule that decides whether the
// system is singular before PETSc is asked (issue 4: "an uncleaned one is reported as a singular
// system, not solved into nonsense").
struct ComponentSupport {
  std::vector<std::size_t> of_tet;
  std::size_t count = 0;
  std::vector<char> bottom, top;
  std::vector<std::size_t> tets;
};

ComponentSupport component_support(const TetMesh& mesh) {
  ComponentSupport s;
  s.of_tet = meshing::face_connected_components(mesh, s.count);
  s.bottom.assign(s.count, 0);
  s.top.assign(s.count, 0);
  s.tets.assign(s.count, 0);
  std::vector<int> plane_of_vertex(mesh.vertices.size(), -1);
  for (const auto& tri : mesh.boundary)
    if (tri.id == meshing::kBoundaryBottom || tri.id == meshing::kBoundaryTop)
      for (std::size_t v : tri.vertices) plane_of_vertex[v] = tri.id;
  // A tet touches a loaded plane when three of its vertices are vertices of triangles classified
  // on that plane (three such vertices of one tet span a face lying in the plane).
  for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
    int on_bottom = 0, on_top = 0;
    for (std::size_t v : mesh.tets[t]) {
      on_bottom += plane_of_vertex[v] == meshing::kBoundaryBottom;
      on_top += plane_of_vertex[v] == meshing::kBoundaryTop;
    }
    const std::size_t c = s.of_tet[t];
    ++s.tets[c];
    if (on_bottom >= 3) s.bottom[c] = 1;
    if (on_top >= 3) s.top[c] = 1;
  }
  return s;
}

// Pins for roller-roller, per component, on the loaded plane it touches (bottom preferred): A
// nearest the centroid of that plane's vertices gets u_x = u_y = 0; B gets u_y = 0 and is chosen
// far from A in x (removes the rotation about z) and as close to A's y as possible, so the exact
// solution of a solid box needs no rigid rotation (u_x = nu*eps*(x - x_A), u_y = nu*eps*(y - y_A)).
struct Pin {
  std::size_t vertex;
  bool fix_x;
};

std::vector<Pin> choose_pins(const TetMesh& mesh, const ComponentSupport& s) {
  std::vector<Pin> pins;
  for (std::size_t c = 0; c < s.count; ++c) {
    const int plane = s.bottom[c] ? meshing::kBoundaryBottom : meshing::kBoundaryTop;
    // Candidates: vertices on that plane that belong to a tet of component c.
    std::set<std::size_t> candidates;
    for (const auto& tri : mesh.boundary)
      if (tri.id == plane)
        for (std::size_t v : tri.vertices) candidates.insert(v);
    std::vector<char> in_component(mesh.vertices.size(), 0);
    for (std::size_t t = 0; t < mesh.tets.size(); ++t)
      if (s.of_tet[t] == c)
        for (std::size_t v : mesh.tets[t]) in_component[v] = 1;
    std::vector<std::size_t> plane_vertices;
    for (std::size_t v : candidates)
      if (in_component[v]) plane_vertices.push_back(v);
    if (plane_vertices.size() < 2) throw RunError(fmt::format("component {} has fewer than two vertices on its loaded plane", c));
    double cx = 0, cy = 0, x_min = std::numeric_limits<double>::infinity(), x_max = -x_min;
    for (std::size_t v : plane_vertices) {
      cx += mesh.vertices[v][0];
      cy += mesh.vertices[v][1];
      x_min = std::min(x_min, mesh.vertices[v][0]);
      x_max = std::max(x_max, mesh.vertices[v][0]);
    }
    cx /= static_cast<double>(plane_vertices.size());
    cy /= static_cast<double>(plane_vertices.size());
    const auto dist2 = [&](std::size_t v, double x, double y) {
      return std::pow(mesh.vertices[v][0] - x, 2) + std::pow(mesh.vertices[v][1] - y, 2);
    };
    const std::size_t a = *std::min_element(plane_vertices.begin(), plane_vertices.end(), [&](std::size_t p, std::size_t q) {
      return dist2(p, cx, cy) < dist2(q, cx, cy) || (dist2(p, cx, cy) == dist2(q, cx, cy) && p < q);
    });
    const auto& pa = mesh.vertices[a];
    const double far_enough = 0.25 * (x_max - x_min);
    std::size_t b = a;
    for (std::size_t v : plane_vertices) {
      const double dx = std::abs(mesh.vertices[v][0] - pa[0]);
      if (v == a || dx < far_enough || dx == 0) continue;
      if (b == a) {
        b = v;
        continue;
      }
      const double dy = std::abs(mesh.vertices[v][1] - pa[1]), dy_b = std::abs(mesh.vertices[b][1] - pa[1]);
      const double dx_b = std::abs(mesh.vertices[b][0] - pa[0]);
      if (dy < dy_b || (dy == dy_b && dx > dx_b)) b = v;
    }
    if (b == a) throw RunError(fmt::format("component {} is too thin in x to pin its rotation about z", c));
    pins.push_back({a, true});
    pins.push_back({b, false});
  }
  return pins;
}

// The element stiffness matrix of isotropic linear elasticity,
// K_ij = int lambda div(phi_i) div(phi_j) + 2 mu eps(phi_i) : eps(phi_j). Every shape function of
// FESystem(FE_SimplexP, 3) has one nonzero component c(i), so with g_i = grad of that component
// K_ij = int lambda g_i[c_i] g_j[c_j] + mu (g_i[c_j] g_j[c_i] + (c_i == c_j) g_i . g_j)
// (deal.II step-8), which is several times cheaper than contracting symmetric tensors.
void cell_stiffness(FEValues<3>& fe_values, const internal::Lame& lame, FullMatrix<double>& K) {
  const FiniteElement<3>& fe = fe_values.get_fe();
  const unsigned n = fe_values.dofs_per_cell;
  thread_local std::vector<unsigned> component;
  thread_local std::vector<Tensor<1, 3>> grad;
  component.resize(n);
  grad.resize(n);
  for (unsigned i = 0; i < n; ++i) component[i] = fe.system_to_component_index(i).first;
  K = 0;
  for (const unsigned q : fe_values.quadrature_point_indices()) {
    for (unsigned i = 0; i < n; ++i) grad[i] = fe_values.shape_grad(i, q);
    const double JxW = fe_values.JxW(q);
    for (unsigned i = 0; i < n; ++i) {
      const unsigned ci = component[i];
      for (unsigned j = 0; j <= i; ++j) {
        const unsigned cj = component[j];
        double k = lame.lambda * grad[i][ci] * grad[j][cj] + lame.mu * grad[i][cj] * grad[j][ci];
        if (ci == cj) k += lame.mu * (grad[i] * grad[j]);
        K(i, j) += k * JxW;
      }
    }
  }
  for (unsigned i = 0; i < n; ++i)
    for (unsigned j = i + 1; j < n; ++j) K(i, j) = K(j, i);
}

struct KspResult {
  int iterations = 0;
  double relative_residual = 0;
  double setup_s = 0, solve_s = 0;  // preconditioner setup (the AMG hierarchy), then the iterations
};

// CG + GAMG (or MUMPS Cholesky) through raw PETSc: deal.II 9.4 has no GAMG wrapper, and GAMG
// needs block size 3 and the rigid-body modes on the matrix (fem-meshing.md §3).
KspResult solve_with_petsc(PETScWrappers::MPI::SparseMatrix& matrix, PETScWrappers::MPI::Vector& rhs,
                           PETScWrappers::MPI::Vector& solution, const std::vector<double>& owned_coordinates,
                           const Problem& problem, MPI_Comm comm) {
  Mat A = matrix.petsc_matrix();
  petsc_check(MatSetBlockSize(A, 3), "MatSetBlockSize");
  petsc_check(MatSetOption(A, MAT_SYMMETRIC, PETSC_TRUE), "MatSetOption(SYMMETRIC)");
  petsc_check(MatSetOption(A, MAT_SPD, PETSC_TRUE), "MatSetOption(SPD)");

  Vec coordinates = nullptr;
  MatNullSpace near_null_space = nullptr;
  KSP ksp = nullptr;
  KspResult result;
  const auto cleanup = [&] {
    if (ksp) KSPDestroy(&ksp);
    if (near_null_space) MatNullSpaceDestroy(&near_null_space);
    if (coordinates) VecDestroy(&coordinates);
  };
  try {
    petsc_check(VecCreateMPI(comm, static_cast<PetscInt>(owned_coordinates.size()), PETSC_DETERMINE, &coordinates), "VecCreateMPI");
    petsc_check(VecSetBlockSize(coordinates, 3), "VecSetBlockSize");
    PetscScalar* values = nullptr;
    petsc_check(VecGetArray(coordinates, &values), "VecGetArray");
    std::copy(owned_coordinates.begin(), owned_coordinates.end(), values);
    petsc_check(VecRestoreArray(coordinates, &values), "VecRestoreArray");
    petsc_check(MatNullSpaceCreateRigidBody(coordinates, &near_null_space), "MatNullSpaceCreateRigidBody");
    petsc_check(MatSetNearNullSpace(A, near_null_space), "MatSetNearNullSpace");

    petsc_check(KSPCreate(comm, &ksp), "KSPCreate");
    petsc_check(KSPSetOperators(ksp, A, A), "KSPSetOperators");
    PC pc = nullptr;
    petsc_check(KSPGetPC(ksp, &pc), "KSPGetPC");
    if (problem.solver.preconditioner == "mumps") {
      petsc_check(KSPSetType(ksp, KSPPREONLY), "KSPSetType");
      petsc_check(PCSetType(pc, PCCHOLESKY), "PCSetType");
      petsc_check(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS), "PCFactorSetMatSolverType");
    } else {
      petsc_check(KSPSetType(ksp, KSPCG), "KSPSetType");
      petsc_check(KSPSetNormType(ksp, KSP_NORM_UNPRECONDITIONED), "KSPSetNormType");
      petsc_check(KSPSetTolerances(ksp, problem.solver.relative_tolerance, 0.0, PETSC_DEFAULT, problem.solver.max_iterations),
                  "KSPSetTolerances");
      petsc_check(PCSetType(pc, PCGAMG), "PCSetType");
      // Unsmoothed aggregation is the fastest for single P2 solves; for P1 PETSc's smoothed
      // default is as good or better from 250k DoFs on (fem-meshing.md §8b). Never a threshold.
      const int nsmooths = problem.solver.gamg_agg_nsmooths >= 0 ? problem.solver.gamg_agg_nsmooths : (problem.degree == 2 ? 0 : -1);
      if (nsmooths >= 0) petsc_check(PCGAMGSetNSmooths(pc, nsmooths), "PCGAMGSetNSmooths");
    }
    petsc_check(KSPSetFromOptions(ksp), "KSPSetFromOptions");
    const double t_setup = wall_seconds();
    petsc_check(KSPSetUp(ksp), "KSPSetUp");
    const double t_solve = wall_seconds();
    result.setup_s = t_solve - t_setup;
    petsc_check(KSPSolve(ksp, rhs, solution), "KSPSolve");
    result.solve_s = wall_seconds() - t_solve;
    KSPConvergedReason reason;
    petsc_check(KSPGetConvergedReason(ksp, &reason), "KSPGetConvergedReason");
    PetscInt iterations = 0;
    petsc_check(KSPGetIterationNumber(ksp, &iterations), "KSPGetIterationNumber");
    result.iterations = static_cast<int>(iterations);
    if (reason < 0)
      throw RunError(fmt::format("fem: the linear solver failed ({} after {} iterations); a singular or indefinite system?",
                                 KSPConvergedReasons[reason], iterations));
    // True residual, independent of what the KSP monitored.
    PETScWrappers::MPI::Vector residual(rhs);
    matrix.vmult(residual, solution);
    residual -= rhs;
    result.relative_residual = residual.l2_norm() / rhs.l2_norm();
    const double accept = problem.solver.preconditioner == "mumps" ? 1e-8 : 10 * problem.solver.relative_tolerance;
    if (!(result.relative_residual <= accept))
      throw RunError(fmt::format("fem: the solution has relative residual {:.3g} (singular system?)", result.relative_residual));
  } catch (...) {
    cleanup();
    throw;
  }
  cleanup();
  return result;
}

/// Roller plates leave each component free to translate in x and y and to turn about z; the pins fixed
/// those modes at two vertices, an arbitrary choice that shows in u_x and u_y. This shifts every
/// component by the in-plane rigid motion with zero mean translation and zero mean rotation over its
/// volume (the least-squares fit of a rigid in-plane motion), the state a free body with no net lateral
/// momentum keeps, as the DEM's does. u_z, strains, stresses and the reaction do not change.
void remove_in_plane_rigid_motion(const DoFHandler<3>& dof, const Mapping<3>& mapping, const Quadrature<3>& quadrature,
                                  const ComponentSupport& support, const IndexSet& owned, const IndexSet& relevant,
                                  PETScWrappers::MPI::Vector& solution, MPI_Comm comm) {
  PETScWrappers::MPI::Vector ghosted(owned, relevant, comm);
  ghosted = solution;
  // Per component: volume, first and second moments of x and y, mean u_x and u_y, and the moment of
  // rotation int (x u_y - y u_x).
  enum { kVolume, kX, kY, kR2, kUx, kUy, kTurn, kMoments };
  std::vector<double> moments(kMoments * support.count, 0.0);
  FEValues<3> values(mapping, dof.get_fe(), quadrature, update_values | update_quadrature_points | update_JxW_values);
  const FEValuesExtractors::Vector displacement(0);
  std::vector<Tensor<1, 3>> u(quadrature.size());
  for (const auto& cell : dof.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    values.reinit(cell);
    values[displacement].get_function_values(ghosted, u);
    double* m = &moments[kMoments * support.of_tet[cell->id().get_coarse_cell_id()]];
    for (unsigned q = 0; q < quadrature.size(); ++q) {
      const Point<3>& x = values.quadrature_point(q);
      const double w = values.JxW(q);
      m[kVolume] += w, m[kX] += w * x[0], m[kY] += w * x[1], m[kR2] += w * (x[0] * x[0] + x[1] * x[1]);
      m[kUx] += w * u[q][0], m[kUy] += w * u[q][1], m[kTurn] += w * (x[0] * u[q][1] - x[1] * u[q][0]);
    }
  }
  Utilities::MPI::sum(moments, comm, moments);
  struct Motion {
    double cx, cy, tx, ty, omega;
  };
  std::vector<Motion> motion(support.count);
  for (std::size_t c = 0; c < support.count; ++c) {
    const double* m = &moments[kMoments * c];
    if (!(m[kVolume] > 0)) continue;
    Motion& r = motion[c];
    r.cx = m[kX] / m[kVolume], r.cy = m[kY] / m[kVolume];
    r.tx = m[kUx] / m[kVolume], r.ty = m[kUy] / m[kVolume];
    const double polar = m[kR2] - m[kVolume] * (r.cx * r.cx + r.cy * r.cy);                // int |x - c|^2
    const double turn = m[kTurn] - r.cx * m[kUy] + r.cy * m[kUx];                            // int (x-c) x u . e_z
    r.omega = polar > 0 ? turn / polar : 0.0;
  }
  // Subtract u_r = (t_x - omega (y - c_y), t_y + omega (x - c_x)) at every owned x and y DoF (node-blocked
  // numbering: the component is the index mod 3), exact for the nodal interpolant of a linear field.
  FEValues<3> at_support(mapping, dof.get_fe(), Quadrature<3>(dof.get_fe().get_unit_support_points()), update_quadrature_points);
  std::vector<types::global_dof_index> dofs(dof.get_fe().n_dofs_per_cell());
  std::vector<char> done(owned.n_elements(), 0);
  std::vector<types::global_dof_index> indices;
  std::vector<double> corrections;
  const types::global_dof_index first = *owned.begin();
  for (const auto& cell : dof.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    at_support.reinit(cell);
    cell->get_dof_indices(dofs);
    const Motion& r = motion[support.of_tet[cell->id().get_coarse_cell_id()]];
    for (unsigned i = 0; i < dofs.size(); ++i) {
      const unsigned component = static_cast<unsigned>(dofs[i] % 3);
      if (component == 2 || !owned.is_element(dofs[i]) || done[dofs[i] - first]) continue;
      done[dofs[i] - first] = 1;
      const Point<3>& x = at_support.quadrature_point(i);
      indices.push_back(dofs[i]);
      corrections.push_back(component == 0 ? -(r.tx - r.omega * (x[1] - r.cy)) : -(r.ty + r.omega * (x[0] - r.cx)));
    }
  }
  solution.add(indices, corrections);
  solution.compress(VectorOperation::add);
}

}  // namespace

void check_problem(const Problem& p) {
  if (p.degree != 1 && p.degree != 2) throw InputError("fem: degree must be 1 or 2");
  require_positive("young_modulus", p.material.young_modulus);
  if (!(p.material.poisson_ratio > -1 && p.material.poisson_ratio < 0.5))
    throw InputError("fem: poisson_ratio must lie in (-1, 0.5)");
  if (p.strains.empty()) throw InputError("fem: no strain level given");
  // The same strain levels the DEM and validate take: compression positive, below 1.
  for (double e : p.strains) {
    require_non_negative("strain", e);
    if (e >= 1) throw InputError(fmt::format("fem: strain {} is not below 1", e));
  }
  if (std::all_of(p.strains.begin(), p.strains.end(), [](double e) { return e == 0; }))
    throw InputError("fem: every strain level is zero");
  require_positive("relative_tolerance", p.solver.relative_tolerance);
  if (p.solver.max_iterations <= 0) throw InputError("fem: max_iterations must be positive");
  if (p.solver.preconditioner != "gamg" && p.solver.preconditioner != "mumps")
    throw InputError("fem: preconditioner must be gamg or mumps");
  for (const auto& x : p.points)
    for (double c : x) require_finite("point coordinate", c);
}

const char* loading_name(Loading loading) { return loading == Loading::roller_roller ? "roller" : "clamped"; }

Loading loading_from_name(const std::string& name) {
  if (name == "roller" || name == "roller_roller" || name == "roller-roller") return Loading::roller_roller;
  if (name == "clamped" || name == "clamped_clamped" || name == "clamped-clamped") return Loading::clamped_clamped;
  throw InputError(fmt::format("fem: unknown boundary condition '{}' (roller or clamped)", name));
}

namespace {

/// One solve in the shape of deal.II's step-8: the mesh and the problem in, `run()` out. Each stage is a method,
/// timed into result_.stage_seconds; every rank holds the mesh and builds its own part of the triangulation.
class ElasticityProblem {
 public:
  ElasticityProblem(const TetMesh& mesh, const Problem& problem)
      : mesh_(mesh),
        problem_(checked(problem)),  // before the finite element of its degree is made
        comm_(MPI_COMM_WORLD),
        tria_(comm_),
        fe_(FE_SimplexP<3>(static_cast<unsigned>(problem.degree)), 3),
        mapping_(FE_SimplexP<3>(1)),
        // The stiffness integrand has degree 2(p-1): one point is exact for P1, QGaussSimplex(2)
        // (exact to degree 3) for P2. Fewer points than fem-meshing.md's p+1 with the same matrix.
        quadrature_(static_cast<unsigned>(problem.degree)),
        dof_(tria_),
        lame_(internal::lame(problem.material)) {}

  Result run() {
    const double t_start = wall_seconds(), cpu_start = cpu_seconds();
    stage_start_ = t_start;
    describe_problem();
    check_supports();
    make_grid();
    setup_system();
    assemble_system();
    solve();
    compute_reaction();
    evaluate_points();
    output_results();
    result_.wall_s = wall_seconds() - t_start;
    result_.cpu_s = cpu_seconds() - cpu_start;
    return std::move(result_);
  }

 private:
  static const Problem& checked(const Problem& problem) {
    check_problem(problem);
    return problem;
  }

  void stage(const char* name) {
    const double now = wall_seconds();
    result_.stage_seconds[name] = now - stage_start_;
    stage_start_ = now;
  }

  void describe_problem() {
    result_.degree = problem_.degree;
    result_.loading = problem_.loading;
    result_.material = problem_.material;
    result_.strains = problem_.strains;
    result_.ranks = Utilities::MPI::n_mpi_processes(comm_);
    result_.cells = mesh_.tets.size();
    result_.vertices = mesh_.vertices.size();
    result_.height = mesh_.box.extent(2);
    result_.area = mesh_.box.extent(0) * mesh_.box.extent(1);
    result_.box = mesh_.box;
    if (!(result_.height > 0 && result_.area > 0)) throw InputError("fem: the mesh box is empty");
    // Boundary conditions at the reference strain (the largest in magnitude); the other strain
    // levels are exact multiples of this solution.
    reference_strain_ = *std::max_element(problem_.strains.begin(), problem_.strains.end(),
                                          [](double a, double b) { return std::abs(a) < std::abs(b); });
  }

  /// Singular-system check before any solve, and the pins of the roller plates.
  void check_supports() {
    support_ = component_support(mesh_);
    result_.components = support_.count;
    for (std::size_t c = 0; c < support_.count; ++c)
      if (!support_.bottom[c] && !support_.top[c])
        throw RunError(fmt::format("fem: singular system: a face-connected component of {} tets touches neither loaded plane "
                                   "(clean the solid first: it is not held by either plate)",
                                   support_.tets[c]));
    if (problem_.loading == Loading::roller_roller) pins_ = choose_pins(mesh_, support_);
    for (const Pin& pin : pins_) result_.pins.push_back({mesh_.vertices[pin.vertex], pin.fix_x, true});
    stage("components_pins_s");
  }

  // Fully distributed: each rank builds only its part (plus ghosts) straight from the mesh that
  // every rank holds. A parallel::shared triangulation (the whole mesh on every rank, then METIS)
  // took 66 s at 1.2M tets on 2 ranks of the loaded machine, this 17 s in the same conditions.
  void make_grid() {
    global_vertex_ = internal::build_triangulation(mesh_, tria_);
    // deal.II 9.4 accepts inverted tets silently (fem-meshing.md §2); checked on all ranks together.
    unsigned inverted = 0;
    for (const auto& cell : tria_.active_cell_iterators())
      if (cell->is_locally_owned() && !(cell->measure() > 0)) ++inverted;
    if (Utilities::MPI::sum(inverted, comm_) > 0) throw RunError("fem: the mesh has cells of non-positive volume (inverted tetrahedra)");
    stage("triangulation_s");
  }

  void setup_system() {
    dof_.distribute_dofs(fe_);  // no renumbering: keeps the node-blocked order GAMG's block size needs
    result_.dofs = dof_.n_dofs();
    owned_ = dof_.locally_owned_dofs();
    DoFTools::extract_locally_relevant_dofs(dof_, relevant_);
    require_node_blocked_dofs();
    make_constraints();
    stage("dofs_constraints_s");

    DynamicSparsityPattern dsp(relevant_);
    DoFTools::make_sparsity_pattern(dof_, dsp, constraints_, false);
    SparsityTools::distribute_sparsity_pattern(dsp, owned_, comm_, relevant_);
    matrix_.reinit(owned_, owned_, dsp, comm_);
    rhs_.reinit(owned_, comm_);
    solution_.reinit(owned_, comm_);
    stage("sparsity_s");
  }

  void require_node_blocked_dofs() const {
    int blocked = owned_.is_contiguous() && owned_.n_elements() % 3 == 0;
    std::vector<types::global_dof_index> dofs(fe_.n_dofs_per_cell());
    for (const auto& cell : dof_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      cell->get_dof_indices(dofs);
      for (unsigned i = 0; i < dofs.size(); ++i) blocked = blocked && dofs[i] % 3 == fe_.system_to_component_index(i).first;
    }
    if (Utilities::MPI::min(blocked, comm_) == 0)
      throw RunError("fem: DoF numbering is not in contiguous node blocks (dof % 3 == component); GAMG's block size 3 would be wrong");
  }

  void make_constraints() {
    const double top_displacement = -reference_strain_ * result_.height;
    constraints_.reinit(relevant_);
    const FEValuesExtractors::Scalar uz(2);
    if (problem_.loading == Loading::roller_roller) {
      VectorTools::interpolate_boundary_values(mapping_, dof_, meshing::kBoundaryBottom, Functions::ZeroFunction<3>(3), constraints_,
                                               fe_.component_mask(uz));
      VectorTools::interpolate_boundary_values(mapping_, dof_, meshing::kBoundaryTop,
                                               Functions::ConstantFunction<3>(std::vector<double>{0, 0, top_displacement}),
                                               constraints_, fe_.component_mask(uz));
      std::vector<char> pin_x(mesh_.vertices.size(), 0), pin_y(mesh_.vertices.size(), 0);
      for (const Pin& pin : pins_) {
        pin_y[pin.vertex] = 1;
        if (pin.fix_x) pin_x[pin.vertex] = 1;
      }
      for (const auto& cell : dof_.active_cell_iterators()) {
        if (!cell->is_locally_owned() && !cell->is_ghost()) continue;
        for (const unsigned v : cell->vertex_indices()) {
          const std::size_t index = global_vertex_[cell->vertex_index(v)];
          for (unsigned component = 0; component < 2; ++component) {
            if (!(component == 0 ? pin_x[index] : pin_y[index])) continue;
            const auto d = cell->vertex_dof_index(v, component);
            if (!constraints_.is_constrained(d)) constraints_.add_line(d);
          }
        }
      }
    } else {
      VectorTools::interpolate_boundary_values(mapping_, dof_, meshing::kBoundaryBottom, Functions::ZeroFunction<3>(3), constraints_);
      VectorTools::interpolate_boundary_values(mapping_, dof_, meshing::kBoundaryTop,
                                               Functions::ConstantFunction<3>(std::vector<double>{0, 0, top_displacement}),
                                               constraints_);
    }
    constraints_.close();
  }

  void assemble_system() {
    FEValues<3> fe_values(mapping_, fe_, quadrature_, update_gradients | update_JxW_values);
    FullMatrix<double> K(fe_.n_dofs_per_cell(), fe_.n_dofs_per_cell());
    Vector<double> f(fe_.n_dofs_per_cell());
    std::vector<types::global_dof_index> dofs(fe_.n_dofs_per_cell());
    for (const auto& cell : dof_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      fe_values.reinit(cell);
      cell_stiffness(fe_values, lame_, K);
      f = 0;
      cell->get_dof_indices(dofs);
      constraints_.distribute_local_to_global(K, f, dofs, matrix_, rhs_);  // also moves the prescribed values to the rhs
    }
    matrix_.compress(VectorOperation::add);
    rhs_.compress(VectorOperation::add);
    stage("assembly_s");
  }

  /// Node coordinates of the owned DoFs, interleaved like the DoFs, for the rigid-body modes
  /// (from the support points of each owned cell; faster than a std::map of all DoFs).
  std::vector<double> owned_coordinates() const {
    std::vector<double> coordinates(owned_.n_elements());
    const types::global_dof_index first = *owned_.begin();
    std::vector<types::global_dof_index> dofs(fe_.n_dofs_per_cell());
    FEValues<3> at_support(mapping_, fe_, Quadrature<3>(fe_.get_unit_support_points()), update_quadrature_points);
    for (const auto& cell : dof_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      at_support.reinit(cell);
      cell->get_dof_indices(dofs);
      for (unsigned i = 0; i < dofs.size(); ++i)
        if (owned_.is_element(dofs[i])) coordinates[dofs[i] - first] = at_support.quadrature_point(i)[static_cast<unsigned>(dofs[i] % 3)];
    }
    return coordinates;
  }

  void solve() {
    const KspResult ksp = solve_with_petsc(matrix_, rhs_, solution_, owned_coordinates(), problem_, comm_);
    result_.iterations = ksp.iterations;
    result_.relative_residual = ksp.relative_residual;
    result_.stage_seconds["solve_amg_setup_s"] = ksp.setup_s;
    result_.stage_seconds["solve_cg_s"] = ksp.solve_s;
    constraints_.distribute(solution_);
    if (problem_.loading == Loading::roller_roller)
      // x u_y has degree p + 1: QGaussSimplex(p + 1) integrates it exactly.
      remove_in_plane_rigid_motion(dof_, mapping_, QGaussSimplex<3>(static_cast<unsigned>(problem_.degree) + 1), support_, owned_,
                                   relevant_, solution_, comm_);
    displacement_.reinit(owned_, relevant_, comm_);
    displacement_ = solution_;
    stage("solve_s");
  }

  // Reaction: F = sum over the top z-DoFs of (K u)_i with K assembled without constraints; the
  // traction integral is badly wrong with P1 (fem-meshing.md §3, §8b item 5).
  void compute_reaction() {
    const FEValuesExtractors::Scalar uz(2);
    const IndexSet top_z = DoFTools::extract_boundary_dofs(dof_, fe_.component_mask(uz), {meshing::kBoundaryTop});
    FEValues<3> fe_values(mapping_, fe_, quadrature_, update_gradients | update_JxW_values);
    FullMatrix<double> K(fe_.n_dofs_per_cell(), fe_.n_dofs_per_cell());
    Vector<double> f(fe_.n_dofs_per_cell()), u_cell(fe_.n_dofs_per_cell());
    std::vector<types::global_dof_index> dofs(fe_.n_dofs_per_cell());
    double reaction = 0;
    for (const auto& cell : dof_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      cell->get_dof_indices(dofs);
      if (std::none_of(dofs.begin(), dofs.end(), [&](types::global_dof_index d) { return top_z.is_element(d); })) continue;
      fe_values.reinit(cell);
      cell_stiffness(fe_values, lame_, K);
      cell->get_dof_values(displacement_, u_cell);
      K.vmult(f, u_cell);
      for (unsigned i = 0; i < dofs.size(); ++i)
        if (top_z.is_element(dofs[i])) reaction += f[i];
    }
    reaction = Utilities::MPI::sum(reaction, comm_);
    for (double e : problem_.strains) result_.reaction_force.push_back(reaction * e / reference_strain_);
    result_.effective_modulus = (-reaction / result_.area) / reference_strain_;
    stage("reaction_s");
  }

  // Control points by a cached exact search (fem-meshing.md §4: VectorTools::point_value without
  // a cache picks wrong cells on tets in 9.4.1; RemotePointEvaluation is correct but its reinit
  // took 23 s at 1.2M cells here). Every rank holds the mesh, a local cell's coarse cell id is its
  // tet number, and deal.II keeps the vertex order of each cell, so the containing tet and its
  // barycentric coordinates give the deal.II cell and the reference point (MappingFE of degree 1
  // is affine). A point outside the mesh (in a pore, or on the solid's surface beyond the meshed one) is evaluated at
  // the mesh's nearest point, on its boundary.
  void evaluate_points() {
    if (problem_.points.empty()) return;
    const internal::TetLocator locator(mesh_);
    std::vector<internal::LocatedPoint> located;
    for (const auto& p : problem_.points) {
      PointDisplacement pd;
      pd.point = p;
      pd.evaluated_at = p;
      auto found = locator.locate(p);
      if (!found) {
        pd.inside = false;
        found = locator.nearest_point(p, pd.evaluated_at);
      }
      result_.points.push_back(pd);
      located.push_back(*found);
    }
    // The owned deal.II cells of the located tets, in one pass over the owned cells.
    std::vector<std::size_t> needed;
    for (const auto& l : located) needed.push_back(l.tet);
    std::sort(needed.begin(), needed.end());
    needed.erase(std::unique(needed.begin(), needed.end()), needed.end());
    std::vector<DoFHandler<3>::active_cell_iterator> owned_cell(needed.size(), dof_.end());
    for (const auto& cell : dof_.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      const auto it = std::lower_bound(needed.begin(), needed.end(), cell->id().get_coarse_cell_id());
      if (it != needed.end() && *it == cell->id().get_coarse_cell_id()) owned_cell[static_cast<std::size_t>(it - needed.begin())] = cell;
    }
    // Exactly one rank owns each point's cell; the others contribute zeros to one sum at the end.
    std::vector<double> u(3 * problem_.points.size(), 0.0);
    int order_matches = 1;
    std::vector<Vector<double>> values(1, Vector<double>(3));
    for (std::size_t i = 0; i < located.size(); ++i) {
      const auto& cell = owned_cell[static_cast<std::size_t>(std::lower_bound(needed.begin(), needed.end(), located[i].tet) - needed.begin())];
      if (cell == dof_.end()) continue;
      const auto& b = located[i].barycentric;
      FEValues<3> at_point(mapping_, fe_, Quadrature<3>(std::vector<Point<3>>{Point<3>(b[1], b[2], b[3])}),
                           update_values | update_quadrature_points);
      at_point.reinit(cell);
      const auto& x = result_.points[i].evaluated_at;
      order_matches = order_matches && at_point.quadrature_point(0).distance(Point<3>(x[0], x[1], x[2])) <= 1e-8 * result_.height;
      at_point.get_function_values(displacement_, values);
      for (unsigned c = 0; c < 3; ++c) u[3 * i + c] = values[0][c];
    }
    if (Utilities::MPI::min(order_matches, comm_) == 0)
      throw RunError("fem: deal.II's cell order differs from the mesh's (point evaluation would be wrong)");
    Utilities::MPI::sum(u, comm_, u);
    for (std::size_t i = 0; i < result_.points.size(); ++i)
      for (double e : problem_.strains) {
        const double s = e / reference_strain_;
        result_.points[i].displacement.push_back({s * u[3 * i], s * u[3 * i + 1], s * u[3 * i + 2]});
      }
    stage("points_s");
  }

  void output_results() {
    if (problem_.vtu_directory.empty()) return;
    internal::SolvedFields fields;
    fields.dof = &dof_;
    fields.mapping = &mapping_;
    fields.displacement = &displacement_;
    fields.reference_strain = reference_strain_;
    fields.lame = lame_;
    result_.vtu_files = internal::write_fields(fields, problem_.strains, problem_.vtu_directory, comm_);
    stage("output_s");
  }

  const TetMesh& mesh_;
  const Problem& problem_;
  const MPI_Comm comm_;
  parallel::fullydistributed::Triangulation<3> tria_;
  const FESystem<3> fe_;
  const MappingFE<3> mapping_;
  const QGaussSimplex<3> quadrature_;
  DoFHandler<3> dof_;
  const internal::Lame lame_;
  Result result_;
  double stage_start_ = 0, reference_strain_ = 0;
  ComponentSupport support_;
  std::vector<Pin> pins_;
  std::vector<std::size_t> global_vertex_;  // mesh vertex of each triangulation vertex
  IndexSet owned_, relevant_;
  AffineConstraints<double> constraints_;
  PETScWrappers::MPI::SparseMatrix matrix_;
  PETScWrappers::MPI::Vector rhs_, solution_, displacement_;
};

}  // namespace

Result solve(const TetMesh& mesh, const Problem& problem) { return ElasticityProblem(mesh, problem).run(); }

nlohmann::json to_json(const Result& r) {
  nlohmann::json pins = nlohmann::json::array();
  for (const auto& p : r.pins) pins.push_back({{"xyz", p.xyz}, {"u_x", p.x}, {"u_y", p.y}});
  nlohmann::json points = nlohmann::json::array();
  for (const auto& p : r.points)
    points.push_back({{"xyz", p.point}, {"inside", p.inside}, {"evaluated_at", p.evaluated_at}, {"u", p.displacement}});
  return {{"cells", r.cells},
          {"vertices", r.vertices},
          {"dofs", r.dofs},
          {"degree", r.degree},
          {"components", r.components},
          {"ranks", r.ranks},
          {"boundary_condition", loading_name(r.loading)},
          {"young_modulus", r.material.young_modulus},
          {"poisson_ratio", r.material.poisson_ratio},
          {"height", r.height},
          {"area", r.area},
          {"box", {{"lo", r.box.lo}, {"hi", r.box.hi}}},
          {"pins", pins},
          {"strains", r.strains},
          {"solve", "one solve at the largest strain; other strains scaled (linear problem, proportional loading)"},
          {"iterations", r.iterations},
          {"relative_residual", r.relative_residual},
          {"reaction_force", r.reaction_force},
          {"E_eff", r.effective_modulus},
          {"E_eff_over_E", r.effective_modulus / r.material.young_modulus},
          {"points", points},
          {"stage_s", r.stage_seconds},
          {"wall_s", r.wall_s},
          {"cpu_s", r.cpu_s},
          {"vtu", r.vtu_files},
          {"versions",
           {{"deal.II", DEAL_II_PACKAGE_VERSION},
            {"PETSc", fmt::format("{}.{}.{}", PETSC_VERSION_MAJOR, PETSC_VERSION_MINOR, PETSC_VERSION_SUBMINOR)}}}};
}

}  // namespace demfem::fem
