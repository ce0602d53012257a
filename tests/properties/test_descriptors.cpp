// The descriptors of properties/descriptors.hpp on images whose values are known exactly, and against direct
// (brute-force) evaluations of their definitions on a random image.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "../support/run_command.hpp"
#include "demfem/properties/descriptors.hpp"

namespace demfem::properties {
namespace {

meshing::VoxelImage image_of(std::int64_t nx, std::int64_t ny, std::int64_t nz, std::uint8_t value) {
  meshing::VoxelImage image;
  image.dims = {nx, ny, nz};
  image.data.assign(image.size(), value);
  return image;
}

meshing::VoxelImage random_image(std::int64_t n, double solid_fraction, unsigned seed) {
  meshing::VoxelImage image = image_of(n, n, n, 0);
  std::mt19937 rng(seed);
  std::bernoulli_distribution solid(solid_fraction);
  for (auto& v : image.data) v = solid(rng) ? 1 : 0;
  return image;
}

bool pore(const meshing::VoxelImage& image, std::int64_t i, std::int64_t j, std::int64_t k) { return !image.solid(i, j, k); }

TEST(Descriptors, OnePoreVoxelInASolidCube) {
  meshing::VoxelImage image = image_of(3, 3, 3, 1);
  image.data[image.index(1, 1, 1)] = 0;
  EXPECT_DOUBLE_EQ(porosity(image), 1.0 / 27);
  EXPECT_DOUBLE_EQ(specific_surface_area(image), 6.0 / 27);  // its six faces
}

TEST(Descriptors, TwoPointCorrelationIsTheDirectCountAveragedOverTheAxes) {
  const meshing::VoxelImage image = random_image(9, 0.6, 3);
  const std::vector<double> s2 = two_point_correlation(image, 8);
  EXPECT_DOUBLE_EQ(s2[0], porosity(image));
  for (std::size_t r = 1; r <= 8; ++r) {
    double sum = 0;
    for (int a = 0; a < 3; ++a) {
      double both = 0, pairs = 0;
      for (std::int64_t k = 0; k < 9; ++k)
        for (std::int64_t j = 0; j < 9; ++j)
          for (std::int64_t i = 0; i < 9; ++i) {
            std::int64_t q[3] = {i, j, k};
            q[a] += std::int64_t(r);
            if (q[a] >= 9) continue;
            pairs += 1;
            both += pore(image, i, j, k) && pore(image, q[0], q[1], q[2]);
          }
      sum += both / pairs;
    }
    EXPECT_NEAR(s2[r], sum / 3, 1e-15) << "r " << r;
  }
}

TEST(Descriptors, CharacteristicLengthsIntegrateToTheFirstZeroOfTheCovariance) {
  // phi = 0.5: S2 - phi^2 = 0.25, 0.1, -0.1 falls to zero at r = 1.5.
  const CharacteristicLengths l = characteristic_lengths({0.5, 0.35, 0.15, 0.3});
  EXPECT_NEAR(l.first, (0.25 + 0.1) / 2 + 0.1 * 0.5 / 2, 1e-15);
  EXPECT_NEAR(l.second, std::sqrt(0.1 / 2 + 0.1 * (0.5 / 2 + 0.25 / 6)), 1e-15);
  EXPECT_EQ(l.zero_crossing, 2u);
  const CharacteristicLengths none = characteristic_lengths({1.0, 1.0});  // all pore
  EXPECT_EQ(none.first, 0.0);
}

TEST(Descriptors, LacunarityIsOneOverPorosityAtOneVoxelAndTheBoxMomentsBeyond) {
  const meshing::VoxelImage image = random_image(10, 0.7, 5);
  const double phi = porosity(image);
  EXPECT_NEAR(lacunarity(image, 1).value, 1.0 / phi, 1e-12);
  EXPECT_NEAR(lacunarity(image, 1).normalised, 1.0, 1e-12);
  for (const std::size_t r : {2u, 3u, 5u}) {
    double sum = 0, sum2 = 0, n = 0;
    const auto s = std::int64_t(r);
    for (std::int64_t k = 0; k + s <= 10; ++k)
      for (std::int64_t j = 0; j + s <= 10; ++j)
        for (std::int64_t i = 0; i + s <= 10; ++i) {
          double m = 0;
          for (std::int64_t c = k; c < k + s; ++c)
            for (std::int64_t b = j; b < j + s; ++b)
              for (std::int64_t a = i; a < i + s; ++a) m += pore(image, a, b, c);
          sum += m, sum2 += m * m, n += 1;
        }
    const double expected = (sum2 / n) / ((sum / n) * (sum / n));
    EXPECT_NEAR(lacunarity(image, r).value, expected, 1e-12) << "box " << r;
    EXPECT_NEAR(lacunarity(image, r).normalised, (expected - 1) * phi / (1 - phi), 1e-12);
  }
  // A checkerboard puts exactly half a 2-box in pore wherever the box is: no variance.
  meshing::VoxelImage checker = image_of(8, 8, 8, 0);
  for (std::int64_t k = 0; k < 8; ++k)
    for (std::int64_t j = 0; j < 8; ++j)
      for (std::int64_t i = 0; i < 8; ++i) checker.data[checker.index(i, j, k)] = (i + j + k) % 2;
  EXPECT_NEAR(lacunarity(checker, 2).value, 1.0, 1e-15);
}

TEST(Descriptors, FractalDimensionOfAPlaneIsTwoAndOfAFilledMixtureThree) {
  // A plane interface between x = 6 and 7: N(s) = (20 / s)^2 for these sides.
  meshing::VoxelImage plane = image_of(20, 20, 20, 0);
  for (std::int64_t k = 0; k < 20; ++k)
    for (std::int64_t j = 0; j < 20; ++j)
      for (std::int64_t i = 0; i < 7; ++i) plane.data[plane.index(i, j, k)] = 1;
  const FractalDimension d2 = fractal_dimension(plane, {2, 4, 5, 10, 20});
  EXPECT_EQ(d2.boxes, (std::vector<std::size_t>{100, 25, 16, 4, 1}));
  EXPECT_NEAR(d2.value, 2.0, 1e-12);
  meshing::VoxelImage checker = image_of(20, 20, 20, 0);
  for (std::int64_t k = 0; k < 20; ++k)
    for (std::int64_t j = 0; j < 20; ++j)
      for (std::int64_t i = 0; i < 20; ++i) checker.data[checker.index(i, j, k)] = (i + j + k) % 2;
  EXPECT_NEAR(fractal_dimension(checker, {2, 4, 5, 10, 20}).value, 3.0, 1e-12);
  // PoreSpy's default sides for a 200-voxel image (properties.md §4.4).
  EXPECT_EQ(fractal_dimension(image_of(200, 200, 200, 0)).sides,
            (std::vector<std::size_t>{10, 13, 19, 27, 37, 52, 73, 102, 143, 200}));
}

// A compressed DEM state is one layer lower than its rest state (measure_deformed_states). Box-counted with sides
// from its own height, the largest boxes tile the full faces with one-voxel slivers and D falls; with the rest
// state's sides (what the deformed states use) one layer less leaves D as it was.
TEST(Descriptors, OneLayerLessKeepsTheFractalDimensionWithTheRestStatesSides) {
  meshing::VoxelImage rest = image_of(100, 100, 100, 0);
  for (std::int64_t k = 0; k < 100; ++k)
    for (std::int64_t j = 0; j < 100; ++j)
      for (std::int64_t i = 0; i < 100; ++i)
        rest.data[rest.index(i, j, k)] = std::sin(i / 5.0) + std::sin(j / 7.0) + std::sin(k / 6.0) + 0.4 * std::sin((i + 2 * j) / 3.0) > 0.3;
  meshing::VoxelImage lower = rest;
  lower.dims[2] = 99;
  lower.data.resize(lower.size());
  const double d_rest = fractal_dimension(rest).value;
  const double d_own = fractal_dimension(lower).value;
  const double d_rest_sides = fractal_dimension(lower, box_counting_sides(100)).value;
  EXPECT_EQ(box_counting_sides(100), fractal_dimension(rest).sides);
  EXPECT_NEAR(d_rest_sides, d_rest, 0.005) << d_own;
  EXPECT_GT(std::abs(d_own - d_rest), 4 * std::abs(d_rest_sides - d_rest)) << d_own << " " << d_rest << " " << d_rest_sides;
}

TEST(Descriptors, SuccolarityWeighsTheWetBoxesByTheirDepth) {
  meshing::VoxelImage open = image_of(10, 10, 10, 0);
  EXPECT_NEAR(succolarity(open).value, 1.0, 1e-15);
  EXPECT_NEAR(succolarity(open).wet_porosity, 1.0, 1e-15);
  // A solid wall at x = 5: the boxes before it are wet (depth 2.5), those behind it dry (depth 7.5).
  for (std::int64_t k = 0; k < 10; ++k)
    for (std::int64_t j = 0; j < 10; ++j) open.data[open.index(5, j, k)] = 1;
  const Succolarity walled = succolarity(open);
  EXPECT_NEAR(walled.value, 4 * 2.5 / (4 * 2.5 + 4 * 7.5), 1e-15);
  EXPECT_NEAR(walled.wet_porosity, 0.5, 1e-15);
}

TEST(Descriptors, ThePropertiesCommandWritesEachDescriptorWithItsDefinition) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "demfem_test_properties";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const meshing::VoxelImage image = random_image(12, 0.7, 9);
  std::ofstream((dir / "rock.raw").string(), std::ios::binary)
      .write(reinterpret_cast<const char*>(image.data.data()), std::streamsize(image.data.size()));
  const std::string base = std::string(DEMFEM_BINARY) + " properties " + (dir / "rock.raw").string() + " --dims 12 12 12 --out ";
  const testing::CommandResult ok = testing::run_command(base + (dir / "props.json").string());
  ASSERT_EQ(ok.status, 0) << ok.output;
  // The velocity field of an open pore space: the .vti, the section as long-form CSV (one row per voxel of z = 6) and its PNG.
  const meshing::VoxelImage open = random_image(12, 0.2, 9);
  std::ofstream((dir / "open.raw").string(), std::ios::binary)
      .write(reinterpret_cast<const char*>(open.data.data()), std::streamsize(open.data.size()));
  const testing::CommandResult flow = testing::run_command(std::string(DEMFEM_BINARY) + " properties " + (dir / "open.raw").string() +
                                                           " --dims 12 12 12 --only permeability --out " + (dir / "k.json").string() +
                                                           " --lbm-field " + (dir / "flow").string());
  ASSERT_EQ(flow.status, 0) << flow.output;
  EXPECT_TRUE(std::filesystem::exists(dir / "flow.vti"));
  EXPECT_TRUE(std::filesystem::exists(dir / "flow_section.png")) << flow.output;
  std::ifstream section((dir / "flow_section.csv").string());
  std::string line;
  std::getline(section, line);
  EXPECT_EQ(line, "x,y,z,flowing,u_x,u_y,u_z,speed");
  int rows = 0, flowing = 0;
  while (std::getline(section, line)) ++rows, flowing += line.find(",6,1,") != std::string::npos ? 1 : 0;
  EXPECT_EQ(rows, 144);
  EXPECT_GT(flowing, 0);
  const nlohmann::json props = nlohmann::json::parse(std::ifstream((dir / "props.json").string()))["properties"];
  EXPECT_DOUBLE_EQ(props["porosity"]["value"].get<double>(), porosity(image));
  for (const char* key : {"specific_surface_area", "characteristic_length_1", "characteristic_length_2", "lacunarity",
                          "fractal_dimension", "succolarity", "permeability_voxel2", "permeability_m2", "tortuosity"}) {
    EXPECT_TRUE(props[key].contains("value")) << key;
    EXPECT_TRUE(props[key].contains("definition")) << key;
  }
  // --only picks; a name it does not know is refused with exit 2 and nothing written.
  ASSERT_EQ(testing::run_command(base + (dir / "phi.json").string() + " --only porosity").status, 0);
  EXPECT_EQ(nlohmann::json::parse(std::ifstream((dir / "phi.json").string()))["properties"].size(), 1u);
  const testing::CommandResult bad = testing::run_command(base + (dir / "bad.json").string() + " --only permeance");
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_NE(bad.output.find("'permeance' is not one of"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.json"));
}

TEST(Descriptors, ThePropertiesCommandBouncesBackAtTheWallSpheresItIsGiven) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "demfem_test_properties_walls";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  // One period of a simple-cubic array: a sphere of radius 4.3 at the centre of 12^3 voxels.
  meshing::VoxelImage image = image_of(12, 12, 12, 0);
  for (std::int64_t k = 0; k < 12; ++k)
    for (std::int64_t j = 0; j < 12; ++j)
      for (std::int64_t i = 0; i < 12; ++i)
        image.data[image.index(i, j, k)] = (i - 5.5) * (i - 5.5) + (j - 5.5) * (j - 5.5) + (k - 5.5) * (k - 5.5) < 4.3 * 4.3;
  std::ofstream((dir / "sc.raw").string(), std::ios::binary)
      .write(reinterpret_cast<const char*>(image.data.data()), std::streamsize(image.data.size()));
  std::ofstream((dir / "sc.csv").string()) << "x,y,z,r\n6,6,6,4.3\n";
  std::ofstream((dir / "small.csv").string()) << "x,y,z,r\n6,6,6,3.3\n";
  const std::string base = std::string(DEMFEM_BINARY) + " properties " + (dir / "sc.raw").string() +
                           " --dims 12 12 12 --only permeability --lbm-periodic-sides --lbm-wall-spheres ";
  const testing::CommandResult ok = testing::run_command(base + (dir / "sc.csv").string() + " --out " + (dir / "k.json").string());
  ASSERT_EQ(ok.status, 0) << ok.output;
  const nlohmann::json lbm = nlohmann::json::parse(std::ifstream((dir / "k.json").string()))["properties"]["lbm"];
  EXPECT_GT(lbm["interpolated_links"].get<std::size_t>(), 0u);
  EXPECT_NE(lbm["solid_walls"].get<std::string>().find("interpolated"), std::string::npos);
  // Spheres that are not the image's solid: exit 2, the reason, no file.
  const testing::CommandResult bad = testing::run_command(base + (dir / "small.csv").string() + " --out " + (dir / "bad.json").string());
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_NE(bad.output.find("lies in no sphere"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.json"));
}

TEST(Descriptors, ThePropertiesCommandSaysWhatItCannotMeasure) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "demfem_test_properties_bad";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto write = [&](const std::string& name, const meshing::VoxelImage& image) {
    std::ofstream((dir / name).string(), std::ios::binary)
        .write(reinterpret_cast<const char*>(image.data.data()), std::streamsize(image.data.size()));
    return std::string(DEMFEM_BINARY) + " properties " + (dir / name).string() + " --dims 12 12 12 --out ";
  };
  // All solid: nothing to measure, exit 2, no file.
  const testing::CommandResult solid = testing::run_command(write("solid.raw", image_of(12, 12, 12, 1)) + (dir / "s.json").string());
  EXPECT_EQ(solid.status, 2) << solid.output;
  EXPECT_NE(solid.output.find("no pore voxels"), std::string::npos) << solid.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "s.json"));
  // A solid wall across x: k = 0 and said so; the other descriptors measured.
  meshing::VoxelImage walled = random_image(12, 0.3, 4);
  for (std::int64_t k = 0; k < 12; ++k)
    for (std::int64_t j = 0; j < 12; ++j) walled.data[walled.index(6, j, k)] = 1;
  const testing::CommandResult closed = testing::run_command(write("closed.raw", walled) + (dir / "c.json").string());
  ASSERT_EQ(closed.status, 0) << closed.output;
  EXPECT_NE(closed.output.find("no pore path joins"), std::string::npos) << closed.output;
  const nlohmann::json c = nlohmann::json::parse(std::ifstream((dir / "c.json").string()))["properties"];
  EXPECT_EQ(c["permeability_voxel2"]["value"].get<double>(), 0.0);
  EXPECT_FALSE(c["lbm"]["percolates"].get<bool>());
  EXPECT_GT(c["specific_surface_area"]["value"].get<double>(), 0.0);
  // A step limit the flow cannot settle in: the file says so and the exit is 3 with one line.
  const testing::CommandResult short_run = testing::run_command(write("rock.raw", random_image(12, 0.3, 5)) + (dir / "r.json").string() +
                                                                " --only permeability --lbm-max-steps 100");
  EXPECT_EQ(short_run.status, 3) << short_run.output;
  EXPECT_NE(short_run.output.find("did not converge in 100 steps"), std::string::npos) << short_run.output;
  EXPECT_FALSE(nlohmann::json::parse(std::ifstream((dir / "r.json").string()))["properties"]["lbm"]["converged"].get<bool>());
}

}  // namespace
}  // namespace demfem::properties
