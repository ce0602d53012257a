// Contracts of the shared pieces: the sphere CSV exchange format, the VTK writers, errors.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "demfem/common/bond_network.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/sphere_csv.hpp"
#include "demfem/common/vtk_writer.hpp"
#include "support/scratch_dir.hpp"

namespace fs = std::filesystem;
using namespace demfem;

namespace {

std::string temp_file(const std::string& name, const std::string& text) {
  const fs::path dir = demfem::testing::scratch_dir();
  const fs::path path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

TEST(SphereCsv, RoundTripKeepsEveryBit) {
  const std::vector<Sphere> spheres = {{0.5, 1.5, 2.5, 0.5}, {10.1, 1e-7, 3.0 / 7.0, 4.5}};
  const std::string path = temp_file("round.csv", "");
  write_spheres_csv(path, spheres);
  const std::vector<Sphere> back = read_spheres_csv(path);
  ASSERT_EQ(back.size(), spheres.size());
  for (std::size_t i = 0; i < spheres.size(); ++i) {
    EXPECT_EQ(back[i].x, spheres[i].x);
    EXPECT_EQ(back[i].y, spheres[i].y);
    EXPECT_EQ(back[i].z, spheres[i].z);
    EXPECT_EQ(back[i].r, spheres[i].r);
  }
}

TEST(SphereCsv, BadFilesAreRejectedWithTheReason) {
  auto message = [](const std::string& text) {
    try {
      read_spheres_csv(temp_file("bad.csv", text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("").find("empty"), std::string::npos);
  EXPECT_NE(message("a,b,c,d\n1,2,3,4\n").find("header"), std::string::npos);
  EXPECT_NE(message("x,y,z,r\n").find("no spheres"), std::string::npos);
  EXPECT_NE(message("x,y,z,r\n1,2,3\n").find(":2:"), std::string::npos);
  EXPECT_NE(message("x,y,z,r\n1,2,3,-1\n").find("not positive"), std::string::npos);
  EXPECT_NE(message("x,y,z,r\n1,nan,3,1\n").find("finite"), std::string::npos);
  EXPECT_NE(message("x,y,z,r\n1,2,3,1,5\n").find("trailing"), std::string::npos);
  EXPECT_THROW(read_spheres_csv("/nonexistent/spheres.csv"), InputError);
}

TEST(BondNetworkCsv, RoundTripKeepsEveryBit) {
  BondNetwork network;
  network.necks = {{0, 1, 2.5, {0.5, 1.0 / 3.0, 2.0}}, {0, 2, 1e-3, {4, 5, 6}}, {1, 2, 7.0 / 11.0, {1e-9, 0, 3}}};
  network.plates = {{0, LoadedFace::kBottom, 3, {0.25, 0.75}}, {2, LoadedFace::kBottom, 1, {1, 1}}, {1, LoadedFace::kTop, 4.5, {2, 0}}};
  const std::string path = temp_file("network.csv", "");
  write_bond_network_csv(path, network);
  const BondNetwork back = read_bond_network_csv(path, 3);
  ASSERT_EQ(back.necks.size(), 3u);
  ASSERT_EQ(back.plates.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(back.necks[k].i, network.necks[k].i);
    EXPECT_EQ(back.necks[k].j, network.necks[k].j);
    EXPECT_EQ(back.necks[k].area, network.necks[k].area);
    EXPECT_EQ(back.necks[k].centroid, network.necks[k].centroid);
    EXPECT_EQ(back.plates[k].sphere, network.plates[k].sphere);
    EXPECT_EQ(back.plates[k].face, network.plates[k].face);
    EXPECT_EQ(back.plates[k].area, network.plates[k].area);
    EXPECT_EQ(back.plates[k].centroid, network.plates[k].centroid);
  }
}

TEST(BondNetworkCsv, BadFilesAreRejectedWithTheReason) {
  const std::string header = "kind,sphere_i,sphere_j,area,x,y,z\n";
  auto message = [](const std::string& text, std::size_t spheres) {
    try {
      read_bond_network_csv(temp_file("bad_network.csv", text), spheres);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("kind,i,j,area\n", 2).find("header"), std::string::npos);
  EXPECT_NE(message(header + "neck,0,1,1,0,0\n", 2).find(":2: expected 7"), std::string::npos);
  EXPECT_NE(message(header + "neck,0,2,1,0,0,0\n", 2).find("needs 0 <= i < j < 2"), std::string::npos);
  EXPECT_NE(message(header + "neck,1,0,1,0,0,0\n", 2).find("needs 0 <= i < j"), std::string::npos);
  EXPECT_NE(message(header + "neck,0,1,0,0,0,0\n", 2).find("not a positive number"), std::string::npos);
  EXPECT_NE(message(header + "neck,0,1,nan,0,0,0\n", 2).find("not a positive number"), std::string::npos);
  EXPECT_NE(message(header + "neck,0,1,1,0,inf,0\n", 2).find("not finite"), std::string::npos);
  EXPECT_NE(message(header + "neck,0,1,1,0,0,0\nneck,0,1,2,0,0,0\n", 2).find("repeated"), std::string::npos);
  EXPECT_NE(message(header + "bottom,0,1,1,0,0,\n", 2).find("sphere_j must be empty"), std::string::npos);
  EXPECT_NE(message(header + "top,-1,,1,0,0,\n", 2).find("not a sphere number"), std::string::npos);
  EXPECT_NE(message(header + "wall,0,,1,0,0,\n", 2).find("kind 'wall'"), std::string::npos);
  EXPECT_NE(message(header + "neck,0,1,x,0,0,0\n", 2).find("area 'x' is not a number"), std::string::npos);
  EXPECT_EQ(message(header + "neck,0,1,1,0,0,0\nbottom,0,,2,0.5,0.5,\n", 2), "accepted");
  EXPECT_THROW(read_bond_network_csv("/nonexistent/network.csv", 2), InputError);
}

TEST(Errors, ParametersAreChecked) {
  EXPECT_THROW(require_finite("eps", std::nan("")), InputError);
  EXPECT_THROW(require_positive("dt", 0.0), InputError);
  EXPECT_THROW(require_non_negative("eps", -1e-9), InputError);
  EXPECT_EQ(require_positive("dt", 2.0), 2.0);
  EXPECT_EQ(run_guarded("t", [] () -> int { throw InputError("bad"); }), kExitBadInput);
  EXPECT_EQ(run_guarded("t", [] () -> int { throw RunError("diverged"); }), kExitRunFailed);
  EXPECT_EQ(run_guarded("t", [] { return 0; }), kExitOk);
}

TEST(VtkWriter, PolyDataCarriesPointsLinesAndArrays) {
  vtk::PolyData data;
  data.points = {0, 0, 0, 1, 0, 0, 0, 2, 0};
  data.point_data.push_back({"radius", 1, {0.5, 1.5, 2.5}});
  data.lines = {{0, 1}, {1, 2}};
  data.line_data.push_back({"force", 3, {1, 2, 3, 4, 5, 6}});
  const std::string path = temp_file("p.vtp", "");
  vtk::write_vtp(path, data);
  const std::string text = slurp(path);
  EXPECT_NE(text.find(R"(NumberOfPoints="3")"), std::string::npos);
  EXPECT_NE(text.find(R"(NumberOfLines="2")"), std::string::npos);
  EXPECT_NE(text.find(R"(Name="radius")"), std::string::npos);
  // The appended block holds, for each array, a UInt64 byte count and then the raw values.
  const std::size_t start = text.find("\n_") + 2;
  std::uint64_t bytes = 0;
  std::memcpy(&bytes, text.data() + start, sizeof bytes);
  EXPECT_EQ(bytes, 9 * sizeof(double));
  double y_of_point_2 = 0;
  std::memcpy(&y_of_point_2, text.data() + start + 8 + 7 * sizeof(double), sizeof(double));
  EXPECT_EQ(y_of_point_2, 2.0);
}

TEST(VtkWriter, InconsistentArraysAreRefused) {
  vtk::PolyData data;
  data.points = {0, 0, 0, 1, 0, 0};
  data.point_data.push_back({"radius", 1, {0.5}});
  EXPECT_THROW(vtk::write_vtp(temp_file("bad.vtp", ""), data), InputError);
  vtk::PolyData lines;
  lines.points = {0, 0, 0};
  lines.lines = {{0, 3}};
  EXPECT_THROW(vtk::write_vtp(temp_file("bad2.vtp", ""), lines), InputError);
}

TEST(VtkWriter, PvdListsFrames) {
  const std::string path = temp_file("s.pvd", "");
  vtk::write_pvd(path, {{0.0, "f0.vtp"}, {0.5, "f1.vtp"}});
  const std::string text = slurp(path);
  EXPECT_NE(text.find(R"(timestep="0.5" part="0" file="f1.vtp")"), std::string::npos);
}
