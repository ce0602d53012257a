// validate as a user and as CI meet it: the quick cases stay inside their tolerances, the
// outputs agree with each other, the FEM reacts to the case, bad case files exit with 2.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "support/run_command.hpp"

#include "demfem/common/run_info.hpp"

namespace fs = std::filesystem;

namespace {

using Result = demfem::testing::CommandResult;

Result run(const std::string& args) { return demfem::testing::run_command(std::string(VALIDATE_BINARY) + " " + args); }

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "demfem_test_validate" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// A small BCC cell (40^3) with one control point in solid and one in pore, cheap enough to run twice.
std::string tiny_case(const fs::path& dir) {
  const fs::path file = dir / "tiny.toml";
  std::ofstream(file) << "name = \"tiny\"\n"
                         "[geometry]\nsource = \"generator\"\nlattice = \"bcc\"\nsize = 40\n"
                         "[points]\nP1 = [3, 3, 30]\nP2 = [20, 20, 1]\n"
                         "[spheres]\neps = 0.9\nr_max = 4.5\nr_min = 1.0\n"
                         "[loading]\nstrains = [0.0, 0.01, 0.02]\n"
                         "[mesh]\nfacet_size = 4.0\nfacet_distance = 0.8\ncell_size = 6.0\n";
  return file.string();
}

/// displacements.csv as (point, strain index) -> {dem_uz, fem_uz}.
std::map<std::pair<std::string, int>, std::pair<double, double>> read_displacements(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  std::map<std::string, int> strain_index;
  std::map<std::pair<std::string, int>, std::pair<double, double>> out;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string cell[8];
    for (auto& c : cell) std::getline(row, c, ',');
    const int s = strain_index[cell[0]]++;
    out[{cell[0], s}] = {std::stod(cell[4]), std::stod(cell[7])};
  }
  return out;
}

void expect_consistent_outputs(const fs::path& dir) {
  const auto summary = demfem::read_json((dir / "summary.json").string());
  const auto rows = read_displacements(dir / "displacements.csv");
  std::size_t n = 0;
  for (const auto& point : summary["points"]) {
    const std::string id = point["id"];
    for (std::size_t s = 0; s < point["strain"].size(); ++s, ++n) {
      const auto& row = rows.at({id, int(s)});
      EXPECT_EQ(row.first, point["dem_uz"][s].get<double>()) << id;
      EXPECT_EQ(row.second, point["fem_uz"][s].get<double>()) << id;
    }
  }
  EXPECT_EQ(n, rows.size());
  for (const char* f : {"displacement_vs_strain.png", "section_uz.png", "run.json", "case.resolved.toml"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  EXPECT_TRUE(fs::exists(dir / "dem" / "dem.pvd"));
  EXPECT_TRUE(fs::exists(dir / "fem" / "fem.pvd"));
  for (const char* key : {"demfem", "deal.II", "PETSc"}) EXPECT_TRUE(summary["versions"].contains(key)) << key;
}

}  // namespace

TEST(Validate, ListNamesTheShippedCases) {
  const Result r = run("list");
  EXPECT_EQ(r.status, 0);
  for (const char* name : {"fcc", "bcc", "sandstone"}) EXPECT_NE(r.output.find(name), std::string::npos);
}

TEST(Validate, QuickFccStaysInsideItsMeasuredTolerance) {
  const fs::path dir = scratch("fcc");
  const Result r = run("fcc --quick --out " + dir.string());
  EXPECT_EQ(r.status, 0) << r.output;
  expect_consistent_outputs(dir);
  const auto summary = demfem::read_json((dir / "summary.json").string());
  ASSERT_TRUE(summary["pass"].is_boolean());
  EXPECT_TRUE(summary["pass"].get<bool>());
  EXPECT_EQ(summary["tolerances"]["rel_rms_uz"]["limit"].get<double>(), 0.15);
  EXPECT_LE(summary["metrics"]["rel_rms_uz"].get<double>(), 0.15);
  EXPECT_EQ(summary["case"], "fcc");
}

TEST(Validate, QuickBccRunsEndToEndWithConsistentOutputs) {
  const fs::path dir = scratch("bcc");
  const Result r = run("bcc --quick --out " + dir.string());
  EXPECT_EQ(r.status, 0) << r.output;
  expect_consistent_outputs(dir);
}

TEST(Validate, PointInPoreIsMovedAndReportedAndPoissonRatioReachesTheFem) {
  const fs::path dir = scratch("tiny");
  const std::string file = tiny_case(dir);
  const Result base = run(file + " --out " + (dir / "base").string());
  ASSERT_EQ(base.status, 0) << base.output;
  EXPECT_NE(base.output.find("point P2"), std::string::npos) << base.output;
  expect_consistent_outputs(dir / "base");
  const auto summary = demfem::read_json((dir / "base" / "summary.json").string());
  ASSERT_EQ(summary["points_moved_from_pore"].size(), 1u);
  EXPECT_EQ(summary["points_moved_from_pore"][0]["id"], "P2");
  EXPECT_GT(summary["points_moved_from_pore"][0]["moved_by"].get<double>(), 0.0);
  EXPECT_TRUE(summary["pass"].is_null());  // no [tolerances]: nothing is judged
  // The FEM displacement field depends on nu (DESIGN.md §5 note), so a different nu must show.
  const Result other = run(file + " --out " + (dir / "nu").string() + " --set fem.poisson_ratio=0.1");
  ASSERT_EQ(other.status, 0) << other.output;
  const auto a = read_displacements(dir / "base" / "displacements.csv");
  const auto b = read_displacements(dir / "nu" / "displacements.csv");
  const double fem_a = a.at({"P1", 2}).second, fem_b = b.at({"P1", 2}).second;
  EXPECT_GT(std::abs(fem_a - fem_b), 1e-4 * std::abs(fem_a));
  EXPECT_EQ(a.at({"P1", 2}).first, b.at({"P1", 2}).first);  // the DEM does not read fem.*
}

TEST(Validate, BadCaseFilesExitWithTwo) {
  const fs::path dir = scratch("bad");
  auto bad = [&](const std::string& text, const std::string& words) {
    const fs::path file = dir / "bad.toml";
    std::ofstream(file) << text;
    const Result r = run(file.string() + " --out " + (dir / "out").string());
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find(words), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir / "out" / "summary.json"));
  };
  const std::string geometry = "[geometry]\nsource = \"generator\"\nlattice = \"fcc\"\nsize = 40\n";
  bad(geometry + "[spheres]\nepsilon = 1\n", "unknown key spheres.epsilon");
  bad(geometry + "[loading]\nstrains = [0, -0.01]\n", "negative strain");
  bad(geometry + "[points]\nP1 = [10, 10, 41]\n", "outside the image box");
  bad("[geometry]\nsource = \"file\"\npath = \"missing.raw\"\n", "does not exist");
  bad(geometry + "[dem]\nbond_modulus = 1\n", "bond_modulus");
  bad(geometry + "[loading]\nboundary = \"clamped\"\n", "roller");
  EXPECT_EQ(run("no_such_case").status, 2);
}
