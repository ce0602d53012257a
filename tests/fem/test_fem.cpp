// FEM correctness (issue 4 "Tests"): patch test P1/P2, solid box E_eff = E and Poisson
// contraction, clamped-clamped stiffer, singular systems refused, GAMG against MUMPS, control
// points in pores, convergence on a box with a spherical pore.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/fem/elasticity.hpp"
#include "demfem/fem/mpi.hpp"
#include "demfem/meshing/image.hpp"
#include "demfem/meshing/image_mesher.hpp"

namespace demfem::fem {
namespace {

using meshing::TetMesh;

// Moves every vertex not on the box boundary by up to `amount` in each direction, so the patch
// test runs on an irregular mesh (vertices on the faces stay put: the box must stay a box).
TetMesh distorted(TetMesh mesh, double amount, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> shift(-amount, amount);
  for (auto& p : mesh.vertices) {
    bool on_boundary = false;
    for (int a = 0; a < 3; ++a) on_boundary = on_boundary || p[a] == mesh.box.lo[a] || p[a] == mesh.box.hi[a];
    if (!on_boundary)
      for (double& x : p) x += shift(rng);
  }
  meshing::finalize_mesh(mesh);
  return mesh;
}

Problem solid_box_problem(int degree) {
  Problem p;
  p.degree = degree;
  p.material = {2.0, 0.3};
  p.strains = {0.01, 0.02};
  p.solver.relative_tolerance = 1e-12;
  p.points = {{0.7, 1.1, 2.9}, {2.2, 0.4, 1.3}, {1.5, 2.6, 0.2}, {0.1, 0.1, 3.9}, {3.0, 3.0, 4.0}};
  return p;
}

class PatchTest : public ::testing::TestWithParam<int> {};

// A linear displacement field is reproduced exactly: under roller-roller loading the exact
// solution of a homogeneous box, centred in x and y, is u = (nu*eps*(x - x_c), nu*eps*(y - y_c), -eps*z)
// with c the centre of the box, reaction -E*eps*A.
TEST_P(PatchTest, SolidBoxRollerIsExact) {
  const TetMesh mesh = distorted(structured_box_mesh({3, 3, 4}, {3, 3, 4}), 0.2, 7);
  const Problem problem = solid_box_problem(GetParam());
  const Result r = solve(mesh, problem);
  EXPECT_EQ(r.components, 1u);
  EXPECT_NEAR(r.height, 4.0, 0);
  EXPECT_NEAR(r.area, 9.0, 0);
  EXPECT_NEAR(r.effective_modulus / problem.material.young_modulus, 1.0, 1e-9);
  ASSERT_EQ(r.reaction_force.size(), 2u);
  EXPECT_NEAR(r.reaction_force[0], -2.0 * 0.01 * 9.0, 1e-10);
  EXPECT_NEAR(r.reaction_force[1], -2.0 * 0.02 * 9.0, 1e-10);
  // The centre of this box is (1.5, 1.5).
  const double nu = problem.material.poisson_ratio;
  ASSERT_EQ(r.points.size(), problem.points.size());
  for (const auto& p : r.points) {
    EXPECT_TRUE(p.inside);
    for (std::size_t s = 0; s < problem.strains.size(); ++s) {
      const double eps = problem.strains[s];
      EXPECT_NEAR(p.displacement[s][0], nu * eps * (p.point[0] - 1.5), 1e-11);
      EXPECT_NEAR(p.displacement[s][1], nu * eps * (p.point[1] - 1.5), 1e-11);
      EXPECT_NEAR(p.displacement[s][2], -eps * p.point[2], 1e-11);
    }
  }
  EXPECT_GT(r.iterations, 0);
  EXPECT_LT(r.relative_residual, 1e-11);
}

// A point outside the mesh is answered for the mesh's nearest point, on its surface, not its nearest vertex:
// the value the displacement field takes where the solid ends (on a box, the exact linear field there). The
// nearest vertex changes from mesh to mesh and made a Berea crop's reference wander (session 22).
TEST(PatchTest, PointOutsideTheMeshIsEvaluatedAtItsNearestPointOnTheSurface) {
  const TetMesh mesh = distorted(structured_box_mesh({3, 3, 4}, {3, 3, 4}), 0.2, 7);
  Problem problem = solid_box_problem(2);
  problem.points = {{-0.8, 1.3, 2.7}, {3.5, 4.2, 1.1}};
  const Result r = solve(mesh, problem);
  const std::vector<std::array<double, 3>> nearest = {{0, 1.3, 2.7}, {3, 3, 1.1}};  // on a face, on an edge
  const double nu = problem.material.poisson_ratio;
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& p = r.points[k];
    EXPECT_FALSE(p.inside);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(p.evaluated_at[a], nearest[k][a], 1e-12) << k;
    const double eps = problem.strains[0];
    EXPECT_NEAR(p.displacement[0][0], nu * eps * (nearest[k][0] - 1.5), 1e-10);
    EXPECT_NEAR(p.displacement[0][1], nu * eps * (nearest[k][1] - 1.5), 1e-10);
    EXPECT_NEAR(p.displacement[0][2], -eps * nearest[k][2], 1e-10);
  }
}

// The pins sit wherever the mesh has a vertex; the lateral displacement must not depend on that choice.
// On a 3 x 2 box of unit hexes the bottom centre (1.5, 1) is no vertex, so the pin lies off the centre,
// yet the reported field has zero mean in-plane translation and rotation: u = nu eps (x - 1.5, y - 1).
TEST_P(PatchTest, LateralFieldIsCentredWhereverThePinsSit) {
  const TetMesh mesh = structured_box_mesh({3, 2, 4}, {3, 2, 4});
  Problem problem = solid_box_problem(GetParam());
  problem.points = {{0.2, 0.3, 3.5}, {2.9, 1.7, 0.5}, {1.5, 1.0, 2.0}};
  const Result r = solve(mesh, problem);
  ASSERT_FALSE(r.pins.empty());
  EXPECT_GT(std::abs(r.pins[0].xyz[0] - 1.5) + std::abs(r.pins[0].xyz[1] - 1.0), 0.1) << "the pin should be off-centre";
  const double nu = problem.material.poisson_ratio;
  for (const auto& p : r.points)
    for (std::size_t s = 0; s < problem.strains.size(); ++s) {
      const double eps = problem.strains[s];
      EXPECT_NEAR(p.displacement[s][0], nu * eps * (p.point[0] - 1.5), 1e-11);
      EXPECT_NEAR(p.displacement[s][1], nu * eps * (p.point[1] - 1.0), 1e-11);
      EXPECT_NEAR(p.displacement[s][2], -eps * p.point[2], 1e-11);
    }
}

INSTANTIATE_TEST_SUITE_P(P1AndP2, PatchTest, ::testing::Values(1, 2));

// Clamped plates stop the Poisson expansion at the faces: the sample is stiffer than E, but
// less stiff than the fully confined (uniaxial-strain) modulus E(1-nu)/((1+nu)(1-2nu)).
TEST(SolidBox, ClampedIsStifferThanRollerButBelowConfined) {
  const TetMesh mesh = structured_box_mesh({3, 3, 3}, {3, 3, 3});
  Problem problem = solid_box_problem(2);
  problem.loading = Loading::clamped_clamped;
  problem.points = {{1.5, 1.5, 1.5}, {3.0, 1.5, 1.5}};
  const Result r = solve(mesh, problem);
  const double E = problem.material.young_modulus, nu = problem.material.poisson_ratio;
  EXPECT_GT(r.effective_modulus, 1.02 * E);
  EXPECT_LT(r.effective_modulus, E * (1 - nu) / ((1 + nu) * (1 - 2 * nu)));
  // By symmetry the centre moves straight down by half the top displacement.
  EXPECT_NEAR(r.points[0].displacement[0][0], 0, 1e-9);
  EXPECT_NEAR(r.points[0].displacement[0][2], -0.01 * 1.5, 1e-9);
  // The mid-height point of a lateral face bulges outwards.
  EXPECT_GT(r.points[1].displacement[0][0], 0);
}

TEST(Solver, GamgAgreesWithMumps) {
  const TetMesh mesh = distorted(structured_box_mesh({2, 3, 4}, {2, 3, 4}), 0.15, 3);
  Problem problem = solid_box_problem(2);
  problem.loading = Loading::clamped_clamped;
  problem.points = {{1.0, 1.5, 2.0}, {0.3, 2.9, 3.1}};
  problem.solver.relative_tolerance = 1e-10;
  const Result gamg = solve(mesh, problem);
  problem.solver.preconditioner = "mumps";
  const Result mumps = solve(mesh, problem);
  EXPECT_EQ(mumps.iterations, 1);
  EXPECT_NEAR(gamg.effective_modulus / mumps.effective_modulus, 1.0, 1e-8);
  for (std::size_t i = 0; i < problem.points.size(); ++i)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(gamg.points[i].displacement[0][c], mumps.points[i].displacement[0][c], 1e-9);
}

// A column [0,2]x[0,2]x[0,4] plus a cube floating beside it.
TetMesh column_with_floating_cube(bool clean) {
  TetMesh column = structured_box_mesh({2, 2, 4}, {2, 2, 4});
  const TetMesh cube = structured_box_mesh({1, 1, 1}, {1, 1, 1});
  const std::size_t offset = column.vertices.size();
  for (auto p : cube.vertices) column.vertices.push_back({p[0] + 3, p[1] + 0.5, p[2] + 1.5});
  for (auto t : cube.tets) column.tets.push_back({t[0] + offset, t[1] + offset, t[2] + offset, t[3] + offset});
  column.box = meshing::bounding_box(column.vertices);
  meshing::FinalizeOptions options;
  options.keep_only_spanning_components = clean;
  meshing::finalize_mesh(column, options);
  return column;
}

TEST(SingularSystem, FloatingComponentIsRefusedUntilCleaned) {
  Problem problem = solid_box_problem(1);
  problem.points.clear();
  EXPECT_THROW(solve(column_with_floating_cube(false), problem), RunError);
  problem.loading = Loading::clamped_clamped;
  EXPECT_THROW(solve(column_with_floating_cube(false), problem), RunError);

  problem.loading = Loading::roller_roller;
  const TetMesh cleaned = column_with_floating_cube(true);
  const Result r = solve(cleaned, problem);
  EXPECT_EQ(r.components, 1u);
  // The box (and so the area that defines E_eff) is still the sample's: [0,4]x[0,2].
  EXPECT_NEAR(r.area, 8.0, 1e-12);
  EXPECT_NEAR(r.effective_modulus, problem.material.young_modulus * 4.0 / 8.0, 1e-8);
}

TEST(Problem, BadInputIsRefused) {
  const TetMesh mesh = structured_box_mesh({1, 1, 1}, {1, 1, 1});
  Problem p = solid_box_problem(3);
  EXPECT_THROW(solve(mesh, p), InputError);
  p = solid_box_problem(1);
  p.material.poisson_ratio = 0.5;
  EXPECT_THROW(solve(mesh, p), InputError);
  p = solid_box_problem(1);
  p.strains = {0.0};
  EXPECT_THROW(solve(mesh, p), InputError);
  EXPECT_THROW(loading_from_name("sliding"), InputError);
}

// --- image meshes ---------------------------------------------------------------------------

meshing::VoxelImage ball_pore_image(int n, double radius) {
  meshing::VoxelImage image = meshing::make_image({n, n, n});
  const double c = n / 2.0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        image.data[image.index(i, j, k)] =
            std::pow(i + 0.5 - c, 2) + std::pow(j + 0.5 - c, 2) + std::pow(k + 0.5 - c, 2) > radius * radius;
  return image;
}

TEST(ImageMesh, PointInPoreIsEvaluatedOnThePoreSurfaceAndVtuIsWritten) {
  meshing::ImageMeshOptions options;
  options.facet_size = 2.5;
  options.facet_distance = 0.4;
  options.cell_size = 3;
  const TetMesh mesh = meshing::mesh_image(ball_pore_image(16, 5), options);
  Problem problem;
  problem.degree = 1;
  problem.points = {{8, 8, 8}, {2, 2, 14}};
  problem.vtu_directory = (std::filesystem::temp_directory_path() / "demfem_test_fem_vtu").string();
  const Result r = solve(mesh, problem);
  EXPECT_FALSE(r.points[0].inside);
  EXPECT_TRUE(r.points[1].inside);
  const auto& at = r.points[0].evaluated_at;
  const auto distance = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return std::sqrt(std::pow(a[0] - b[0], 2) + std::pow(a[1] - b[1], 2) + std::pow(a[2] - b[2], 2));
  };
  EXPECT_NEAR(distance(at, {8, 8, 8}), 5.0, 1.0);
  for (const auto& v : mesh.vertices) EXPECT_LE(distance(at, {8, 8, 8}), distance(v, {8, 8, 8}) + 1e-12);  // no vertex is nearer
  // A pore makes the sample softer than the solid.
  EXPECT_LT(r.effective_modulus, problem.material.young_modulus);
  EXPECT_GT(r.effective_modulus, 0.5 * problem.material.young_modulus);
  ASSERT_EQ(r.vtu_files.size(), 1u);
  EXPECT_TRUE(std::filesystem::exists(problem.vtu_directory + "/fem.pvd"));
  EXPECT_GT(std::filesystem::file_size(problem.vtu_directory + "/" + r.vtu_files[0]), 10000u);
  const nlohmann::json json = to_json(r);
  for (const char* key : {"cells", "dofs", "degree", "iterations", "reaction_force", "E_eff", "wall_s"})
    EXPECT_TRUE(json.contains(key)) << key;
}

// Convergence under mesh refinement on a curved solid (issue 4): a box with a spherical pore,
// smoothed (sigma = 1.5 voxels) so the meshed surface converges to a smooth one. The error of the
// control-point displacements against the finest P2 solution (h = 1) must fall with h: for P2 at
// second order, the rate the flat-faced tets allow (they approximate the curved pore surface to
// O(h^2); MappingFE of degree 1).
TEST(Convergence, BallPoreControlPointsConverge) {
  const meshing::VoxelImage image = ball_pore_image(20, 6);
  const auto mesh_at = [&](double h) {
    meshing::ImageMeshOptions o;
    o.facet_size = h;
    o.facet_distance = h / 6;
    o.cell_size = 1.3 * h;
    o.smoothing_sigma = 1.5;
    return meshing::mesh_image(image, o);
  };
  Problem problem;
  problem.material = {1.0, 0.3};
  problem.points = {{10, 10, 17.5}, {4, 10, 10}, {15, 15, 4}, {10, 3, 13}};
  const auto solve_at = [&](double h, int degree) {
    problem.degree = degree;
    return solve(mesh_at(h), problem);
  };
  const Result reference = solve_at(1.0, 2);
  // u_z only, the component validate judges (u_x and u_y are centred on each mesh's own volume).
  double scale = 0;
  for (const auto& p : reference.points) scale = std::max(scale, std::abs(p.displacement[0][2]));
  const auto error = [&](const Result& r) {
    double e = 0;
    for (std::size_t i = 0; i < r.points.size(); ++i)
      e = std::max(e, std::abs(r.points[i].displacement[0][2] - reference.points[i].displacement[0][2]));
    return e / scale;
  };
  // P2: geometry-limited second order; observed 2.2 from h = 4 to 2 (before the reference's own
  // error matters).
  const double p2_coarse = error(solve_at(4.0, 2)), p2_fine = error(solve_at(2.0, 2));
  EXPECT_GT(std::log(p2_coarse / p2_fine) / std::log(2.0), 1.5) << p2_coarse << " " << p2_fine;
  // P1: still pre-asymptotic on these meshes (observed slope 1.1 over h = 4 .. 1.41, against 2
  // asymptotically); require at least first order in a least-squares fit and more error than P2.
  const std::vector<double> h{4.0, 2.83, 2.0, 1.41};
  std::vector<double> log_h, log_e;
  for (double size : h) {
    const double e = error(solve_at(size, 1));
    if (size == 4.0) {
      EXPECT_GT(e, p2_coarse);
    }
    if (size == 2.0) {
      EXPECT_GT(e, p2_fine);
    }
    log_h.push_back(std::log(size));
    log_e.push_back(std::log(e));
  }
  const double mean_h = (log_h[0] + log_h[1] + log_h[2] + log_h[3]) / 4, mean_e = (log_e[0] + log_e[1] + log_e[2] + log_e[3]) / 4;
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    sxy += (log_h[i] - mean_h) * (log_e[i] - mean_e);
    sxx += (log_h[i] - mean_h) * (log_h[i] - mean_h);
  }
  EXPECT_GT(sxy / sxx, 0.8);
}

}  // namespace
}  // namespace demfem::fem

int main(int argc, char** argv) {
  demfem::fem::MpiSession mpi(argc, argv);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
