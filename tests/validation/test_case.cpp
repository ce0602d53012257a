// Case files: the shipped cases load and agree with the generators they document; bad case
// files fail with a message naming the key; control points in pore are moved and reported.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "demfem/common/error.hpp"
#include "demfem/meshing/generators.hpp"
#include "demfem/validation/case.hpp"
#include "support/scratch_dir.hpp"

namespace fs = std::filesystem;
using namespace demfem;
using namespace demfem::validation;

namespace {

std::string cases_dir() { return DEMFEM_CASES_DIR; }

std::string write_case(const std::string& name, const std::string& text) {
  const fs::path dir = demfem::testing::scratch_dir();
  const fs::path path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

std::string error_of(const std::string& text) {
  try {
    load_case(write_case("bad.toml", text));
  } catch (const InputError& e) {
    return e.what();
  }
  return "accepted";
}

const char* kMinimal = "[geometry]\nsource = \"generator\"\nlattice = \"bcc\"\nsize = 20\n";

}  // namespace

TEST(Case, ShippedCasesLoadAndMatchTheGeneratorDefaults) {
  EXPECT_EQ(list_cases(cases_dir()),
            (std::vector<std::string>{"bcc", "bcc_fracture", "berea_deepore", "fcc", "pang_1_12", "pang_1_29", "sandstone"}));
  // The fracture case is the bcc case's lattice with the paper's weak bonds (paper §4.4).
  const Case fracture = load_case(cases_dir() + "/bcc_fracture.toml");
  EXPECT_TRUE(fracture.fracture.enabled);
  EXPECT_EQ(fracture.fracture.paper.at("peak_stress"), 5e4);
  EXPECT_EQ(fracture.loading.strains.back(), 0.05);
  for (const char* rock : {"berea_deepore", "pang_1_12", "pang_1_29"}) {  // rocks the defaults were not tuned on
    const Case c = load_case(cases_dir() + "/" + rock + ".toml");
    EXPECT_TRUE(c.spheres_auto.enabled) << rock;
    EXPECT_GT(c.tolerances.pre_contact_rel_rms_uz, 0) << rock;
  }
  const Case fcc = load_case(cases_dir() + "/fcc.toml");
  const meshing::FccRadii fcc_defaults;
  EXPECT_EQ(fcc.geometry.fcc.corner, fcc_defaults.corner);
  EXPECT_EQ(fcc.geometry.fcc.top_bottom_face, fcc_defaults.top_bottom_face);
  EXPECT_EQ(fcc.geometry.fcc.side_face, fcc_defaults.side_face);
  ASSERT_EQ(fcc.points.size(), 4u);
  EXPECT_EQ(fcc.points[1].id, "P2");
  EXPECT_EQ(fcc.points[1].xyz, (std::array<double, 3>{21, 50, 82}));
  // The documented contact strains are the ones the geometry gives.
  for (const auto& pair : meshing::lattice_pairs(meshing::fcc_sites(100), meshing::fcc_site_kinds(100))) {
    auto it = fcc.geometry.predicted_contact_strain.find(pair.kind);
    if (it != fcc.geometry.predicted_contact_strain.end()) {
      EXPECT_NEAR(it->second, pair.affine_contact_strain, 5e-5) << pair.kind;
    }
  }
  EXPECT_EQ(fcc.geometry.predicted_contact_strain.size(), 2u);
  const Case bcc = load_case(cases_dir() + "/bcc.toml");
  EXPECT_NEAR(bcc.geometry.predicted_contact_strain.at("C-C"), 0.04, 1e-12);
  // The shipped model is the sweep's cheapest; the sweep keeps the paper's model (eps 0.9, R_max 4.5) and the
  // shipped one, so `validate bcc --sweep` always shows what the default was chosen against.
  const auto in_sweep = [&](double eps, double r_max) {
    return std::any_of(bcc.sweep.spheres.begin(), bcc.sweep.spheres.end(), [&](const meshing::SphereModelParams& s) {
      return s.eps == eps && s.r_max && *s.r_max == r_max && s.r_min == bcc.spheres.r_min;
    });
  };
  EXPECT_TRUE(in_sweep(0.9, 4.5));
  EXPECT_TRUE(in_sweep(bcc.spheres.eps, *bcc.spheres.r_max));
  const Case sandstone = load_case(cases_dir() + "/sandstone.toml");
  EXPECT_TRUE(fs::exists(sandstone.geometry.path));
  EXPECT_EQ(case_image(sandstone).count_solid(), 784697u);
  EXPECT_EQ(case_image(sandstone).voxel_size_m, 5.345e-6);
}

TEST(Case, PaperPointsLieInTheSolidOfTheLattices) {
  for (const char* name : {"fcc", "bcc"}) {
    const Case c = load_case(cases_dir() + "/" + name + ".toml");
    for (const ResolvedPoint& p : resolve_points(c.points, case_image(c), 0.0)) EXPECT_FALSE(p.moved) << name << " " << p.point.id;
  }
}

TEST(Case, PointInPoreMovesToTheNearestSolidVoxelWhereNoneIsDeeper) {
  meshing::VoxelImage image = meshing::make_image({5, 5, 5});
  image.data[image.index(4, 2, 2)] = 1;
  image.data[image.index(0, 0, 0)] = 1;
  const auto resolved = resolve_points({{"A", {3.2, 2.5, 2.5}}, {"B", {4.5, 2.5, 2.5}}}, image, 1.0);
  EXPECT_TRUE(resolved[0].moved);
  EXPECT_EQ(resolved[0].point.xyz, (std::array<double, 3>{4.5, 2.5, 2.5}));
  EXPECT_NEAR(resolved[0].moved_by, 1.3, 1e-12);
  EXPECT_EQ(resolved[0].requested, (std::array<double, 3>{3.2, 2.5, 2.5}));
  EXPECT_FALSE(resolved[1].moved);  // on the surface, but no voxel is deeper
  EXPECT_THROW(resolve_points({{"C", {6, 0, 0}}}, image, 0.0), InputError);
}

TEST(Case, PointInPoreMovesIntoTheSolidNotOntoItsSurface) {
  // A block of solid voxels 2..9 in a 12^3 box of pore: from (1.5, 6.5, 6.5) the nearest solid voxel is the
  // surface voxel at x = 2.5; the point goes to x = 3.5, the nearest two voxels from the pore.
  meshing::VoxelImage image = meshing::make_image({12, 12, 12});
  for (int k = 2; k < 10; ++k)
    for (int j = 2; j < 10; ++j)
      for (int i = 2; i < 10; ++i) image.data[image.index(i, j, k)] = 1;
  const auto resolved = resolve_points({{"A", {1.5, 6.5, 6.5}}, {"B", {2.5, 6.5, 6.5}}}, image, 0.0);
  ASSERT_TRUE(resolved[0].moved);
  EXPECT_TRUE(resolved[0].in_pore);
  EXPECT_EQ(resolved[0].point.xyz, (std::array<double, 3>{3.5, 6.5, 6.5}));
  EXPECT_DOUBLE_EQ(resolved[0].moved_by, 2.0);
  EXPECT_DOUBLE_EQ(resolved[0].depth, 2.0);
  EXPECT_FALSE(resolved[1].moved);  // clearance 0: a point the user put in the solid stays, on the surface or not
}

TEST(Case, PointNearerThanTheClearanceToThePoreMovesIntoTheSolid) {
  // The same block: with clearance 1, a surface voxel's centre (0.5 from the pore) and a point on a voxel corner
  // of the surface (0 from it) move 2 voxels deep; a point exactly 1 from the pore and one deeper stay.
  meshing::VoxelImage image = meshing::make_image({12, 12, 12});
  for (int k = 2; k < 10; ++k)
    for (int j = 2; j < 10; ++j)
      for (int i = 2; i < 10; ++i) image.data[image.index(i, j, k)] = 1;
  const auto resolved =
      resolve_points({{"A", {2.5, 6.5, 6.5}}, {"B", {6.0, 2.0, 6.0}}, {"C", {3.0, 6.5, 6.5}}, {"D", {5.5, 6.5, 6.5}}}, image, 1.0);
  ASSERT_TRUE(resolved[0].moved);
  EXPECT_FALSE(resolved[0].in_pore);
  EXPECT_DOUBLE_EQ(resolved[0].surface_distance, 0.5);
  EXPECT_EQ(resolved[0].point.xyz, (std::array<double, 3>{3.5, 6.5, 6.5}));
  ASSERT_TRUE(resolved[1].moved);
  EXPECT_DOUBLE_EQ(resolved[1].surface_distance, 0.0);
  EXPECT_EQ(resolved[1].point.xyz, (std::array<double, 3>{5.5, 3.5, 5.5}));  // of the nearest 2 deep, the first in index order
  EXPECT_NEAR(resolved[1].moved_by, std::sqrt(0.25 + 2.25 + 0.25), 1e-12);
  EXPECT_FALSE(resolved[2].moved);
  EXPECT_DOUBLE_EQ(resolved[2].surface_distance, 1.0);
  EXPECT_FALSE(resolved[3].moved);
  EXPECT_DOUBLE_EQ(resolved[3].surface_distance, 1.0);  // the scan stops at the clearance
}

TEST(Case, PointsClearanceIsReadAndChecked) {
  const Case c = load_case(write_case("clearance.toml", std::string(kMinimal) + "[points]\nclearance = 0.5\nP1 = [15, 10, 5]\n"));
  ASSERT_TRUE(c.point_clearance.has_value());
  EXPECT_EQ(*c.point_clearance, 0.5);
  ASSERT_EQ(c.points.size(), 1u);  // clearance is no point
  EXPECT_FALSE(load_case(write_case("no_clearance.toml", std::string(kMinimal) + "[points]\nP1 = [15, 10, 5]\n")).point_clearance);
  for (const char* bad : {"-1", "2", "nan"})
    EXPECT_NE(error_of(std::string(kMinimal) + "[points]\nclearance = " + bad + "\nP1 = [1, 1, 1]\n").find("points.clearance"),
              std::string::npos)
        << bad;
}

TEST(Case, PointsAsBoxFractionsFollowTheBoxAndAreChecked) {
  // The same case on a 20^3 lattice and on a 40^3 one keeps its points at the same place of the box.
  const std::string points = "[points]\nunits = \"box_fraction\"\nP1 = [0.75, 0.5, 0.25]\n";
  for (const int size : {20, 40}) {
    const Case c = load_case(write_case("fractions.toml", "[geometry]\nsource = \"generator\"\nlattice = \"bcc\"\nsize = " +
                                                              std::to_string(size) + "\n" + points));
    ASSERT_EQ(c.points.size(), 1u);
    EXPECT_EQ(c.points[0].id, "P1");
    EXPECT_EQ(c.points[0].xyz, (std::array<double, 3>{0.75 * size, 0.5 * size, 0.25 * size}));
  }
  const Case voxels = load_case(write_case("voxels.toml", std::string(kMinimal) + "[points]\nunits = \"voxels\"\nP1 = [15, 10, 5]\n"));
  EXPECT_EQ(voxels.points[0].xyz, (std::array<double, 3>{15, 10, 5}));
  const std::string error = error_of(std::string(kMinimal) + "[points]\nunits = \"box_fraction\"\nP1 = [0.5, 1.5, 0.5]\n");
  EXPECT_NE(error.find("box fractions lie from 0 to 1"), std::string::npos) << error;
  ASSERT_NE(error.find("bad.toml: "), std::string::npos) << error;  // the file named once
  EXPECT_EQ(error.find("bad.toml", error.find("bad.toml") + 1), std::string::npos) << error;
  EXPECT_NE(error_of(std::string(kMinimal) + "[points]\nunits = \"mm\"\nP1 = [1, 1, 1]\n").find("\"voxels\" or \"box_fraction\""),
            std::string::npos);
  // A headered image's box is not in the case file: the fractions cannot be resolved when the case is read.
  write_case("tiny.raw", std::string(64, '\1'));
  const std::string header = write_case("tiny.mhd", "NDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = tiny.raw\n");
  const std::string headered = error_of("[geometry]\nsource = \"file\"\npath = \"" + header +
                                        "\"\n[points]\nunits = \"box_fraction\"\nP1 = [0.5, 0.5, 0.5]\n");
  EXPECT_NE(headered.find("needs the image box"), std::string::npos) << headered;
}

TEST(Case, BadCaseFilesNameTheProblem) {
  EXPECT_NE(error_of("colour = 3\n" + std::string(kMinimal)).find("unknown table or key [colour]"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[spheres]\nepsilon = 0.9\n").find("unknown key spheres.epsilon"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[spheres]\neps = nan\n").find("eps"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[spheres]\neps = -1\n").find("eps"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[spheres]\neps = \"big\"\n").find("spheres.eps must be a number"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[points]\nP1 = [1, 2, 30]\n").find("outside the image box"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[points]\nP1 = [1, 2]\n").find("three coordinates"), std::string::npos);
  EXPECT_NE(error_of("[geometry]\nsource = \"file\"\npath = \"nothing.raw\"\n").find("does not exist"), std::string::npos);
  EXPECT_NE(error_of("[geometry]\nsource = \"generator\"\nlattice = \"hcp\"\n").find("fcc"), std::string::npos);
  EXPECT_NE(error_of("name = \"x\"\n").find("[geometry]"), std::string::npos);
  EXPECT_NE(error_of("[geometry\n").find("bad.toml:"), std::string::npos);
  EXPECT_NE(error_of("dem = 3\n" + std::string(kMinimal)).find("dem must be a table"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[loading]\nstrains = [0, -0.01]\n").find("negative strain"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[loading]\nstrains = [0, 0.02, 0.01]\n").find("increase"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[loading]\nboundary = \"glued\"\n").find("roller"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[tolerances]\nrms = 0.1\n").find("unknown key tolerances.rms"), std::string::npos);
  // Issue 14 item 7: a negative limit was read as "not judged" and the run exited 0.
  EXPECT_NE(error_of(std::string(kMinimal) + "[tolerances]\nrel_rms_uz = -0.1\n").find("tolerances.rel_rms_uz"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[tolerances]\nmax_abs_uz = nan\n").find("tolerances.max_abs_uz"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[crops]\nsize = 4.5\n").find("crops.size"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[section]\naxis = \"w\"\n").find("section.axis"), std::string::npos);
  // [fracture] (issue 18): its own keys checked, and the tables a DEM-only run would ignore refused.
  EXPECT_NE(error_of(std::string(kMinimal) + "[fracture]\npeak_tolerance = 0\n").find("fracture.peak_tolerance"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[fracture]\npeak_tolerance = nan\n").find("fracture.peak_tolerance"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[fracture]\nmax_rate_halvings = 0\n").find("fracture.max_rate_halvings"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[fracture]\nrate = 1\n").find("unknown key fracture.rate"), std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[fracture.paper]\npeak_stress = \"big\"\n").find("fracture.paper.peak_stress"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kMinimal) + "[fracture]\n[mesh]\n").find("[mesh] has no use in a fracture case"), std::string::npos);
  EXPECT_THROW(load_case("/nonexistent/case.toml"), InputError);
  const Case ok = load_case(write_case("ok.toml", std::string(kMinimal) + "[dem]\n[fem]\n"));
  EXPECT_EQ(ok.geometry.size, 20);
  ASSERT_EQ(ok.loading.strains.size(), 21u);  // the default 0, 0.005, ..., 0.1
  EXPECT_NEAR(ok.loading.strains.back(), 0.1, 1e-15);
  EXPECT_EQ(ok.loading.boundary, "roller");
}

TEST(Case, SphereModelIsAutoForImagesUnlessGiven) {
  const std::string rock = "[geometry]\nsource = \"file\"\npath = \"" + cases_dir() +
                           "/sandstone/berea_icl_100.raw\"\ndims = [100, 100, 100]\n";
  EXPECT_TRUE(load_case(write_case("rock.toml", rock)).spheres_auto.enabled);
  EXPECT_FALSE(load_case(write_case("given.toml", rock + "[spheres]\neps = 0.9\n")).spheres_auto.enabled);
  const Case budget = load_case(write_case("budget.toml", rock + "[spheres]\nauto_spheres_per_solid_voxel = 0.05\n"));
  EXPECT_TRUE(budget.spheres_auto.enabled);
  EXPECT_EQ(budget.spheres_auto.spheres_per_solid_voxel, 0.05);
  EXPECT_FALSE(load_case(write_case("lattice.toml", kMinimal)).spheres_auto.enabled);
  EXPECT_NE(error_of(rock + "[spheres]\nauto = true\nr_max = 4.5\n").find("spheres.auto = true picks"), std::string::npos);
  EXPECT_NE(error_of(rock + "[spheres]\nauto = 1\n").find("spheres.auto must be true or false"), std::string::npos);
  EXPECT_NE(error_of(rock + "[spheres]\nauto_spheres_per_solid_voxel = -1\n").find("auto_spheres_per_solid_voxel"),
            std::string::npos);
}
