// Contracts of the shared pieces: the sphere CSV exchange format, the VTK writers, errors.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "demfem/common/error.hpp"
#include "demfem/common/sphere_csv.hpp"
#include "demfem/common/vtk_writer.hpp"

namespace fs = std::filesystem;
using namespace demfem;

namespace {

std::string temp_file(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / "demfem_test_common";
  fs::create_directories(dir);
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
