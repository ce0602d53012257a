// `demfem mesh` and `demfem fem` end to end through the real binary (issue 4 commands).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "demfem/common/run_info.hpp"
#include "demfem/meshing/image.hpp"
#include "support/run_command.hpp"
#include "support/scratch_dir.hpp"

namespace demfem::meshing {
namespace {

int run(const std::string& args) { return demfem::testing::run_command(std::string(DEMFEM_BINARY) + " " + args).status; }

class Commands : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = demfem::testing::scratch_dir();
    // A 12^3 sample with a spherical pore, and a floating solid voxel that cleaning removes.
    VoxelImage image = make_image({12, 12, 12});
    for (int k = 0; k < 12; ++k)
      for (int j = 0; j < 12; ++j)
        for (int i = 0; i < 12; ++i)
          image.data[image.index(i, j, k)] = std::pow(i - 5.5, 2) + std::pow(j - 5.5, 2) + std::pow(k - 5.5, 2) > 16;
    for (int k = 4; k < 8; ++k)
      for (int j = 4; j < 8; ++j)
        for (int i = 4; i < 8; ++i) image.data[image.index(i, j, k)] = 0;
    image.data[image.index(5, 5, 5)] = 1;
    write_raw(path("sample.raw"), image);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

// The demfem front hands mesh and fem to demfem-fem whole: their help, their errors and their exit status.
TEST_F(Commands, MeshAndFemAreHandedToTheFemProgram) {
  for (const char* command : {"mesh", "fem"}) {
    const auto help = demfem::testing::run_command(std::string(DEMFEM_BINARY) + " " + command + " --help");
    EXPECT_EQ(help.status, 0) << help.output;
    EXPECT_NE(help.output.find("--out"), std::string::npos) << help.output;
  }
  const auto missing = demfem::testing::run_command(std::string(DEMFEM_BINARY) + " fem " + path("no_such.msh") + " --out " + path("f"));
  EXPECT_EQ(missing.status, 2) << missing.output;
  EXPECT_NE(missing.output.find("no_such.msh"), std::string::npos) << missing.output;
  EXPECT_FALSE(std::filesystem::exists(path("f/fem.json")));
}

TEST_F(Commands, MeshThenFem) {
  ASSERT_EQ(run(fmt::format("mesh {} --dims 12 12 12 --facet-size 2 --facet-distance 0.35 --cell-size 2.6 --out {} --vtu {} --stats {}",
                            path("sample.raw"), path("mesh.msh"), path("mesh.vtu"), path("mesh.json"))),
            0);
  const auto stats = read_json(path("mesh.json"));
  EXPECT_EQ(stats.at("solid_cleaning").at("solid_voxels_removed"), 1);
  EXPECT_GT(stats.at("mesh").at("quality").at("tets"), 100);
  EXPECT_TRUE(std::filesystem::exists(path("mesh.vtu")));

  std::ofstream(path("case.toml")) << "[points]\nA = [2, 2, 11]\nB = [6, 6, 6]\n[fem]\ndegree = 1\nyoung_modulus = 1.0\n"
                                      "poisson_ratio = 0.25\nstrains = [0.01, 0.03]\n";
  ASSERT_EQ(run(fmt::format("fem {} --case {} --out {}", path("mesh.msh"), path("case.toml"), path("fem"))), 0);
  const auto fem = read_json(path("fem/fem.json"));
  for (const char* key : {"cells", "dofs", "degree", "iterations", "reaction_force", "E_eff", "wall_s", "stage_s"})
    EXPECT_TRUE(fem.contains(key)) << key;
  EXPECT_EQ(fem.at("degree"), 1);
  EXPECT_EQ(fem.at("reaction_force").size(), 2u);
  EXPECT_GT(fem.at("E_eff").get<double>(), 0.3);
  EXPECT_LT(fem.at("E_eff").get<double>(), 1.0);
  EXPECT_EQ(fem.at("points").at(0).at("id"), "A");
  EXPECT_TRUE(fem.at("points").at(0).at("inside").get<bool>());
  EXPECT_FALSE(fem.at("points").at(1).at("inside").get<bool>());  // in the pore
  EXPECT_TRUE(std::filesystem::exists(path("fem/fem.pvd")));
  EXPECT_TRUE(std::filesystem::exists(path("fem/fem_001.vtu")));

  // The image route meshes with the case's [mesh] table; --points overrides the case's points.
  std::ofstream(path("case_image.toml")) << "[mesh]\nfacet_size = 3.0\nfacet_distance = 0.5\ncell_size = 4.0\n[fem]\ndegree = 1\n";
  ASSERT_EQ(run(fmt::format("fem {} --dims 12 12 12 --case {} --points 3,3,3 --bc clamped --no-vtu --out {}", path("sample.raw"),
                            path("case_image.toml"), path("fem_image"))),
            0);
  const auto from_image = read_json(path("fem_image/fem.json"));
  EXPECT_EQ(from_image.at("boundary_condition"), "clamped");
  EXPECT_EQ(from_image.at("points").size(), 1u);
  EXPECT_EQ(from_image.at("mesh").at("solid_cleaning").at("solid_voxels_removed"), 1);
}

TEST_F(Commands, BadInputExitsWithTwo) {
  EXPECT_EQ(run(fmt::format("mesh {} --out {}", path("missing.raw"), path("m.msh"))), 2);
  EXPECT_EQ(run(fmt::format("fem {} --out {}", path("missing.msh"), path("f"))), 2);
  std::ofstream(path("bad.toml")) << "[fem]\ndegre = 2\n";
  EXPECT_EQ(run(fmt::format("fem {} --dims 12 12 12 --case {} --out {}", path("sample.raw"), path("bad.toml"), path("f"))), 2);
  // A solid that does not join the loaded faces (one horizontal slab) cannot be meshed for loading.
  VoxelImage slab = make_image({6, 6, 6});
  for (int j = 0; j < 6; ++j)
    for (int i = 0; i < 6; ++i) slab.data[slab.index(i, j, 2)] = 1;
  write_raw(path("slab.raw"), slab);
  EXPECT_EQ(run(fmt::format("mesh {} --dims 6 6 6 --out {}", path("slab.raw"), path("m.msh"))), 2);
  // Issue 14 item 2: a size far below the voxel once grew past 2.4 GB and kept going; now it is refused at once.
  const auto refused = demfem::testing::run_command(
      fmt::format("{} mesh {} --dims 12 12 12 --cell-size 1e-3 --out {}", DEMFEM_BINARY, path("sample.raw"), path("tiny.msh")));
  EXPECT_EQ(refused.status, 2) << refused.output;
  EXPECT_NE(refused.output.find("cell_size 0.001"), std::string::npos) << refused.output;
  EXPECT_FALSE(std::filesystem::exists(path("tiny.msh")));
  // For CGAL the mesh's facet_distance: one far below the voxel asks for a surface without end.
  EXPECT_EQ(run(fmt::format("mesh {} --dims 12 12 12 --facet-distance 1e-9 --out {}", path("sample.raw"), path("tiny.msh"))), 2);
}

}  // namespace
}  // namespace demfem::meshing
