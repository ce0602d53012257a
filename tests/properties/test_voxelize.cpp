// demfem voxelize (properties/voxelize.hpp): DEM frames back to images. The frames are written with the writer
// the DEM uses (vtk_writer.hpp); a model that reproduces its image exactly (eps = 0) must come back as that
// image, and a rigid shift by whole voxels as the shifted image cut to the compressed height.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "../support/run_command.hpp"
#include "../support/scratch_dir.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/vtk_reader.hpp"
#include "demfem/common/vtk_writer.hpp"
#include "demfem/meshing/sphere_model.hpp"
#include "demfem/properties/voxelize.hpp"

namespace demfem::properties {
namespace {

/// Solid blobs in a 16^3 box, every face touched.
meshing::VoxelImage blobs(unsigned seed, int count = 40) {
  meshing::VoxelImage image = meshing::make_image({16, 16, 16});
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> at(0.0, 16.0), radius(2.0, 4.0);
  for (int b = 0; b < count; ++b) {
    const double cx = at(random), cy = at(random), cz = at(random), r = radius(random);
    for (std::int64_t k = 0; k < 16; ++k)
      for (std::int64_t j = 0; j < 16; ++j)
        for (std::int64_t i = 0; i < 16; ++i)
          if ((i + 0.5 - cx) * (i + 0.5 - cx) + (j + 0.5 - cy) * (j + 0.5 - cy) + (k + 0.5 - cz) * (k + 0.5 - cz) < r * r)
            image.data[image.index(i, j, k)] = 1;
  }
  for (std::int64_t k = 0; k < 16; ++k)  // a column through the corner so the extent is the whole box
    for (std::int64_t a = 0; a < 16; ++a) image.data[image.index(a, 0, k)] = image.data[image.index(0, a, k)] = 1;
  return image;
}

/// A frame as the DEM writes it: points and the radius array.
void write_frame(const std::string& path, const std::vector<Sphere>& spheres, double dz) {
  vtk::PolyData data;
  vtk::Array radius{"radius", 1, {}};
  for (const Sphere& s : spheres) {
    data.points.insert(data.points.end(), {s.x, s.y, s.z + dz});
    radius.values.push_back(s.r);
  }
  data.point_data = {radius};
  vtk::write_vtp(path, data);
}

std::vector<std::uint8_t> read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Voxelize, TheRestFrameIsTheImageAndAShiftedFrameTheShiftedImage) {
  const meshing::VoxelImage image = blobs(2);
  meshing::SphereModelParams params;
  params.eps = 0;  // no reduction: the spheres cover the solid voxel centres and no others
  const meshing::SphereModel model = meshing::build_sphere_model(image, params);
  const std::vector<Sphere> spheres = meshing::to_spheres(image, model.kept);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "demfem_test_voxelize";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "dem" / "frames");
  write_frame((dir / "dem/frames/dem_0000.vtp").string(), spheres, 0.0);
  write_frame((dir / "dem/frames/dem_0001.vtp").string(), spheres, -2.0);  // every sphere 2 voxels down
  vtk::write_pvd((dir / "dem/dem.pvd").string(), {{0.0, "frames/dem_0000.vtp"}, {0.125, "frames/dem_0001.vtp"}});

  const testing::CommandResult run = testing::run_command(std::string(DEMFEM_BINARY) + " voxelize " + (dir / "dem").string() +
                                                          " --strains 0.125 --out " + (dir / "vox").string());
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_EQ(read_bytes(dir / "vox/strain_0.0000.raw"), image.data);
  // At strain 0.125 the plate is at 14 voxels: 14 layers, each the rest image's layer two above.
  const std::vector<std::uint8_t> shifted = read_bytes(dir / "vox/strain_0.1250.raw");
  ASSERT_EQ(shifted.size(), 16u * 16u * 14u);
  for (std::int64_t k = 0; k < 14; ++k)
    for (std::int64_t j = 0; j < 16; ++j)
      for (std::int64_t i = 0; i < 16; ++i)
        ASSERT_EQ(shifted[std::size_t(i + 16 * (j + 16 * k))], image.data[image.index(i, j, k + 2)]) << i << " " << j << " " << k;
  const nlohmann::json summary = nlohmann::json::parse(std::ifstream((dir / "vox/voxelize.json").string()));
  EXPECT_EQ(summary["images"].size(), 2u);
  EXPECT_EQ(summary["images"][1]["dims"], nlohmann::json::array({16, 16, 14}));
  EXPECT_TRUE(summary.contains("compressed_height"));
  // Grown by up to half a voxel, the rest frame still gives the image: the radii are floor(EDT) - 1/2.
  const testing::CommandResult grown = testing::run_command(std::string(DEMFEM_BINARY) + " voxelize " + (dir / "dem").string() +
                                                            " --strains 0.125 --sphere-growth 0.49 --out " + (dir / "grown").string());
  ASSERT_EQ(grown.status, 0) << grown.output;
  EXPECT_EQ(read_bytes(dir / "grown/strain_0.0000.raw"), image.data);

  // A strain without a frame, a folder without frames, a truncated frame: one line, exit 2, nothing written.
  const std::string voxelize = std::string(DEMFEM_BINARY) + " voxelize ";
  const testing::CommandResult missing = testing::run_command(voxelize + (dir / "dem").string() + " --strains 0.01 --out " + (dir / "a").string());
  EXPECT_EQ(missing.status, 2) << missing.output;
  EXPECT_NE(missing.output.find("no frame at strain 0.01 (frames at 0, 0.125)"), std::string::npos) << missing.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "a"));
  const testing::CommandResult none = testing::run_command(voxelize + dir.string() + " --strains 0.01 --out " + (dir / "b").string());
  EXPECT_EQ(none.status, 2) << none.output;
  EXPECT_NE(none.output.find("no DEM frames"), std::string::npos) << none.output;
  std::filesystem::resize_file(dir / "dem/frames/dem_0001.vtp", 500);
  const testing::CommandResult cut = testing::run_command(voxelize + (dir / "dem").string() + " --strains 0.125 --out " + (dir / "c").string());
  EXPECT_EQ(cut.status, 2) << cut.output;
  EXPECT_NE(cut.output.find("truncated"), std::string::npos) << cut.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "c"));
}

TEST(Voxelize, DemPropertiesMeasureTheStatesTheRunRecords) {
  // `demfem dem --properties`: the run records the states asked for and measures them as demfem properties does;
  // an eps = 0 model's rest state is its image, so its porosity is the image's.
  const meshing::VoxelImage image = blobs(3);
  const std::filesystem::path dir = demfem::testing::scratch_dir();
  std::ofstream((dir / "rock.raw").string(), std::ios::binary)
      .write(reinterpret_cast<const char*>(image.data.data()), std::streamsize(image.data.size()));
  const std::string demfem = std::string(DEMFEM_BINARY);
  const testing::CommandResult spheres = testing::run_command(demfem + " spheres " + (dir / "rock.raw").string() +
                                                              " --dims 16 16 16 --eps 0 --out " + (dir / "s.csv").string() +
                                                              " --network " + (dir / "n.csv").string());
  ASSERT_EQ(spheres.status, 0) << spheres.output;
  const std::string dem = demfem + " dem " + (dir / "s.csv").string() + " --network " + (dir / "n.csv").string() +
                          " --strain-to 0.01 --quiet --properties-only porosity --out ";
  const testing::CommandResult run = testing::run_command(dem + (dir / "out").string() + " --properties 0.01");
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_EQ(read_bytes(dir / "out/properties/strain_0.0000.raw"), image.data);
  EXPECT_TRUE(std::filesystem::exists(dir / "out/properties/strain_0.0100.mhd"));
  std::ifstream csv(dir / "out/properties/properties.csv");
  std::string line, rows;
  std::getline(csv, line);
  EXPECT_EQ(line, "state,strain,property,value,normalised_by_model_rest,normalised_by_image");
  std::size_t porosity_rows = 0;
  while (std::getline(csv, line)) porosity_rows += line.find(",porosity,") != std::string::npos, rows += line + "\n";
  EXPECT_EQ(porosity_rows, 2u) << rows;  // strain 0 and 0.01, nothing else measured
  const std::size_t solid = image.count_solid();
  EXPECT_NE(rows.find(fmt::format("dem,0,porosity,{:.9g},1,", 1.0 - double(solid) / double(image.size()))), std::string::npos) << rows;
  const nlohmann::json props = nlohmann::json::parse(std::ifstream((dir / "out/properties/properties.json").string()));
  EXPECT_EQ(props["states"].size(), 2u);
  EXPECT_TRUE(props.contains("demfem")) << props.dump().substr(0, 300);  // what the run used (run_info)

  // A strain beyond the run, an unknown property: one line, exit 2, before the DEM writes anything.
  const testing::CommandResult beyond = testing::run_command(dem + (dir / "beyond").string() + " --properties 0.02");
  EXPECT_EQ(beyond.status, 2) << beyond.output;
  EXPECT_NE(beyond.output.find("--properties strain 0.02"), std::string::npos) << beyond.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "beyond"));
  const testing::CommandResult unknown =
      testing::run_command(demfem + " dem " + (dir / "s.csv").string() + " --network " + (dir / "n.csv").string() +
                           " --strain-to 0.01 --quiet --properties 0.01 --properties-only poro --out " + (dir / "unknown").string());
  EXPECT_EQ(unknown.status, 2) << unknown.output;
  EXPECT_NE(unknown.output.find("poro"), std::string::npos) << unknown.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "unknown"));
}

TEST(Voxelize, DemPropertiesCanBounceBackAtTheStatesSpheres) {
  // `--lbm-walls spheres`: every state's LBM bounces back at the surfaces of that state's spheres, so k differs
  // from the halfway run's on the same images; the half-volume rule (whose image is not the spheres' union) is
  // refused before the DEM runs.
  meshing::VoxelImage image = blobs(3, 12);
  for (std::int64_t k = 0; k < 16; ++k)  // the x = 0 face opened (the y = 0 one still spans the box): a flow along x
    for (std::int64_t j = 1; j < 16; ++j) image.data[image.index(0, j, k)] = image.data[image.index(1, j, k)];
  const std::filesystem::path dir = demfem::testing::scratch_dir();
  std::ofstream((dir / "rock.raw").string(), std::ios::binary)
      .write(reinterpret_cast<const char*>(image.data.data()), std::streamsize(image.data.size()));
  const std::string demfem = std::string(DEMFEM_BINARY);
  ASSERT_EQ(testing::run_command(demfem + " spheres " + (dir / "rock.raw").string() + " --dims 16 16 16 --eps 0 --out " +
                                 (dir / "s.csv").string() + " --network " + (dir / "n.csv").string())
                .status,
            0);
  const std::string dem = demfem + " dem " + (dir / "s.csv").string() + " --network " + (dir / "n.csv").string() +
                          " --strain-to 0.01 --quiet --properties 0.01 --properties-only permeability --out ";
  const auto states = [&](const std::string& name, const std::string& walls) {
    const testing::CommandResult run = testing::run_command(dem + (dir / name).string() + " --lbm-walls " + walls);
    EXPECT_EQ(run.status, 0) << run.output;
    return nlohmann::json::parse(std::ifstream((dir / name / "properties/properties.json").string()))["states"];
  };
  const nlohmann::json halfway = states("halfway", "halfway"), spheres = states("spheres", "spheres");
  ASSERT_EQ(spheres.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const nlohmann::json& at_spheres = spheres[i]["properties"];
    const nlohmann::json& between_voxels = halfway[i]["properties"];
    EXPECT_GT(at_spheres["lbm"]["interpolated_links"].get<std::size_t>(), 0u) << i;
    EXPECT_EQ(between_voxels["lbm"]["interpolated_links"].get<std::size_t>(), 0u) << i;
    const double k = at_spheres["permeability_voxel2"]["value"].get<double>(),
                 k_halfway = between_voxels["permeability_voxel2"]["value"].get<double>();
    EXPECT_GT(k_halfway, 0.0);
    EXPECT_GT(std::abs(k / k_halfway - 1), 1e-3) << i;
  }
  const testing::CommandResult refused =
      testing::run_command(dem + (dir / "refused").string() + " --lbm-walls spheres --voxel-rule half_volume");
  EXPECT_EQ(refused.status, 2) << refused.output;
  EXPECT_NE(refused.output.find("centre voxel rule"), std::string::npos) << refused.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "refused"));
}

TEST(Voxelize, TheUnionPorosityIsTheBoxOutsideTheSpheresUpToThePlate) {
  // One ball of radius 5 well inside a 16^3 grid: the box outside it, at rest and with the plate at 12 (strain
  // 0.25, the ball still below it); 4^3 sub-samples per voxel put a ball of 524 voxels within 0.5 % of its volume.
  SphereFrame frame;
  frame.centres = {8.0, 8.0, 6.0};
  frame.radii = {5.0};
  SampleGrid grid;
  grid.dims = {16, 16, 16};
  const double ball = 4.0 / 3.0 * M_PI * 125.0;
  for (const VoxelRule rule : {VoxelRule::centre, VoxelRule::half_volume}) {
    const VoxelizedState rest = voxelize(frame, grid, 0.0, {rule, 0.0});
    EXPECT_NEAR(rest.union_porosity, 1.0 - ball / 4096.0, 0.005 * ball / 4096.0);
    const VoxelizedState pressed = voxelize(frame, grid, 0.25, {rule, 0.0});
    EXPECT_EQ(pressed.image.nz(), 12);
    EXPECT_NEAR(pressed.union_porosity, 1.0 - ball / 3072.0, 0.005 * ball / 3072.0);
    // Either rule's image holds the ball's volume to within its surface voxels.
    EXPECT_NEAR(double(rest.image.count_solid()), ball, 0.1 * ball) << to_string(rule);
  }
  // The half-volume rule counts a voxel by its part below the plate: with the plate at 15.6 (strain 0.025) the top
  // layer keeps 2 of its 4 sub-sample levels, both in the spheres, so it is solid though the spheres fill only half
  // of the whole voxel; and a radius-1/2 sphere at a voxel centre fills exactly half of the voxel's 64
  // sub-samples, so it is pore under that rule and solid under the centre rule.
  SphereFrame slab;
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 16; ++i) slab.centres.insert(slab.centres.end(), {i + 0.5, j + 0.5, 15.0}), slab.radii.push_back(1.2);
  const VoxelizedState cut = voxelize(slab, grid, 0.025, {VoxelRule::half_volume, 0.0});
  ASSERT_EQ(cut.image.nz(), 16);
  EXPECT_EQ(cut.image.data[cut.image.index(5, 5, 15)], 1);
  EXPECT_EQ(cut.image.data[cut.image.index(5, 5, 12)], 0);  // 2.5 below the centres: outside the spheres
  SphereFrame small;
  small.centres = {4.5, 4.5, 4.5};
  small.radii = {0.5};
  EXPECT_EQ(voxelize(small, grid, 0.0, {VoxelRule::half_volume, 0.0}).image.count_solid(), 0u);
  EXPECT_EQ(voxelize(small, grid, 0.0, {VoxelRule::centre, 0.0}).image.count_solid(), 1u);
  EXPECT_EQ(parse_voxel_rule("half_volume", "x"), VoxelRule::half_volume);
  EXPECT_THROW(parse_voxel_rule("corner", "x"), InputError);
}

TEST(Voxelize, TheCompressedHeightKeepsTheLayersWhoseCentresLieBelowThePlate) {
  SampleGrid grid;
  grid.dims = {10, 10, 100};
  EXPECT_EQ(compressed_layers(grid, 0.0), 100);
  EXPECT_EQ(compressed_layers(grid, 0.003), 100);  // plate at 99.7: the top centre (99.5) is below it
  EXPECT_EQ(compressed_layers(grid, 0.005), 99);   // plate at 99.5: on the top centre, which is left out
  EXPECT_EQ(compressed_layers(grid, 0.03), 97);
}

TEST(VtkReader, ReadsBackWhatTheWriterWrote) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "demfem_test_vtk_reader.vtp";
  vtk::PolyData data;
  data.points = {0, 1, 2, 3.5, -4, 5e-300};
  data.point_data = {{"radius", 1, {0.5, 2.25}}, {"displacement", 3, {1, 2, 3, 4, 5, 6}}};
  data.lines = {{0, 1}};
  data.line_data = {{"bond_state", 1, {1}}};
  vtk::write_vtp(path.string(), data);
  const vtk::PolyData back = vtk::read_vtp_points(path.string());
  EXPECT_EQ(back.points, data.points);
  ASSERT_EQ(back.point_data.size(), 2u);
  EXPECT_EQ(back.point_data[1].name, "displacement");
  EXPECT_EQ(back.point_data[1].components, 3);
  EXPECT_EQ(back.point_data[1].values, data.point_data[1].values);
}

}  // namespace
}  // namespace demfem::properties
