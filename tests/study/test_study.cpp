// `demfem study` (issue 17) end to end on the shipped quick study (four 40^3 subvolumes of the 100^3 Berea crop,
// two strains): the long-form CSV and its normalisation, the figures, a resumed run that repeats nothing, two
// shards that together give the one-shard study, and the refusals and failures a user meets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "demfem/common/run_info.hpp"
#include "demfem/study/study.hpp"
#include "support/run_command.hpp"
#include "support/scratch_dir.hpp"

namespace {

namespace fs = std::filesystem;
using demfem::testing::run_command;

std::string study(const std::string& args) { return std::string(DEMFEM_BINARY) + " study " + args + " --quiet"; }

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::vector<std::string>> csv_rows(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream cells_of(line);
    for (std::string cell; std::getline(cells_of, cell, ',');) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}

TEST(Study, QuickStudyWritesTheLongFormTableResumesAndShards) {
  const fs::path dir = demfem::testing::scratch_dir();
  const std::string quick = std::string(DEMFEM_CASES_DIR) + "/studies/study_quick.toml";
  const auto run = run_command(study(quick + " --out " + (dir / "one").string()));
  ASSERT_EQ(run.status, 0) << run.output;

  const auto rows = csv_rows(dir / "one" / "study.csv");
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows[0], (std::vector<std::string>{"sample", "rock", "origin_x", "origin_y", "origin_z", "strain", "property", "value",
                                                "normalised"}));
  std::set<std::string> samples, properties;
  std::map<std::string, int> per_strain;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    ASSERT_EQ(rows[r].size(), 9u) << r;
    samples.insert(rows[r][0]);
    properties.insert(rows[r][6]);
    ++per_strain[rows[r][5]];
    // Each sample is normalised by its own strain-0 state: exactly 1 there.
    if (rows[r][5] == "0") {
      EXPECT_EQ(rows[r][8], "1") << rows[r][0] << " " << rows[r][6];
    }
  }
  EXPECT_EQ(samples.size(), 4u);
  for (const char* p : {"porosity", "porosity_of_sphere_union", "specific_surface_area", "permeability_voxel2"})
    EXPECT_TRUE(properties.count(p)) << p;
  EXPECT_EQ(per_strain.size(), 3u);  // 0 and the study's two strains
  EXPECT_EQ(per_strain["0"], per_strain["0.02"]);
  for (const char* figure : {"porosity.png", "permeability_voxel2.png", "porosity_of_sphere_union.png"})
    EXPECT_TRUE(fs::exists(dir / "one" / "figures" / figure)) << figure;
  const nlohmann::json summary = demfem::read_json((dir / "one" / "study.json").string());
  EXPECT_EQ(summary["samples"]["complete"], 4);
  const nlohmann::json& porosity = summary["properties"]["porosity"]["series"];
  ASSERT_EQ(porosity.size(), 3u);
  EXPECT_EQ(summary["properties"]["porosity"]["paper_trend"], "biphasic_linear");
  EXPECT_TRUE(summary["properties"]["permeability_voxel2"]["trends"].contains("exponential"));
  EXPECT_EQ(porosity[0]["normalised"]["mean"], 1.0);
  EXPECT_LE(porosity[2]["value"]["lower"].get<double>(), porosity[2]["value"]["median"].get<double>());
  EXPECT_LE(porosity[2]["value"]["median"].get<double>(), porosity[2]["value"]["upper"].get<double>());

  // The study's states are held equilibria, so its DEM scales the light spheres' masses to the median stable step;
  // its LBM stops at 1e-5 per 100 steps. Both are written where a user reads the run's settings.
  const fs::path sample = dir / "one" / "samples" / "s0000";
  const nlohmann::json dem_run = demfem::read_json((sample / "dem" / "run.json").string());
  EXPECT_EQ(dem_run["parameters"]["density_scaling_quantile"], 0.5);
  const nlohmann::json states = demfem::read_json((sample / "properties" / "properties.json").string());
  EXPECT_EQ(states["states"][0]["properties"]["lbm"]["tolerance"], 1e-5);

  // A rerun into the same folder repeats no sample and writes the same table.
  const fs::path result = dir / "one" / "samples" / "s0000" / "result.json";
  const auto written = fs::last_write_time(result);
  const std::string table = read_text(dir / "one" / "study.csv");
  const auto again = run_command(study(quick + " --out " + (dir / "one").string()));
  ASSERT_EQ(again.status, 0) << again.output;
  EXPECT_EQ(fs::last_write_time(result), written);
  EXPECT_EQ(read_text(dir / "one" / "study.csv"), table);

  // Two shards into one folder: the first leaves the second's samples to run (exit 0: its own are done), and
  // together they are the one-shard study, sample for sample.
  const auto first = run_command(study(quick + " --out " + (dir / "two").string() + " --shard 1/2"));
  ASSERT_EQ(first.status, 0) << first.output;
  EXPECT_EQ(demfem::read_json((dir / "two" / "study.json").string())["samples"]["missing"], 2);
  const auto second = run_command(study(quick + " --out " + (dir / "two").string() + " --shard 2/2 --jobs 1"));
  ASSERT_EQ(second.status, 0) << second.output;
  EXPECT_EQ(read_text(dir / "two" / "study.csv"), table);

  // Under an MPI launcher each rank takes its own shard (the launcher's environment, as Open MPI sets it).
  for (int rank = 0; rank < 2; ++rank) {
    const auto ranked = run_command("OMPI_COMM_WORLD_RANK=" + std::to_string(rank) + " OMPI_COMM_WORLD_SIZE=2 " +
                                    study(quick + " --out " + (dir / "ranks").string()));
    ASSERT_EQ(ranked.status, 0) << ranked.output;
  }
  EXPECT_EQ(read_text(dir / "ranks" / "study.csv"), table);
  const auto bad_rank = run_command("OMPI_COMM_WORLD_RANK=2 OMPI_COMM_WORLD_SIZE=2 " + study(quick + " --out " + (dir / "r").string()));
  EXPECT_EQ(bad_rank.status, 2) << bad_rank.output;
  if (run_command("command -v mpirun").status == 0) {
    const auto mpi = run_command("mpirun --allow-run-as-root --oversubscribe -np 2 " + study(quick + " --out " + (dir / "mpi").string()));
    ASSERT_EQ(mpi.status, 0) << mpi.output;
    EXPECT_EQ(read_text(dir / "mpi" / "study.csv"), table);
  }

  // Another study into a folder that holds this one's samples is refused.
  const auto other = run_command(study(quick + " --out " + (dir / "one").string() + " --set subvolumes.count=5"));
  EXPECT_EQ(other.status, 2) << other.output;
  EXPECT_NE(other.output.find("holds another study's samples"), std::string::npos) << other.output;
}

// The paper's §3.2 (Tables 2-3) as a study: a grid of sphere models on one subvolume, the DEM alone. The quick grid
// (two eps at R_max 5, R_min 1 on a 30^3 crop) with the paper's bonds: the finer model holds more bonds per sphere
// and is the stiffer, as both of the paper's tables have it, and the reference cell's ratio is exactly 1.
TEST(Study, ModulusGridRunsEveryModelAndDividesByTheReferenceCell) {
  const fs::path dir = demfem::testing::scratch_dir();
  const auto run = run_command(study("modulus_grid --quick --out " + (dir / "grid").string()));
  ASSERT_EQ(run.status, 0) << run.output;
  const auto rows = csv_rows(dir / "grid" / "models.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"sample", "rock", "origin_x", "origin_y", "origin_z", "eps", "r_max", "r_min", "auto_model",
                                                "spheres", "volume_loss", "iou", "bonds", "modulus", "modulus_ratio", "affine_modulus"}));
  std::map<std::string, std::vector<std::string>> by_eps;
  for (std::size_t r = 1; r < rows.size(); ++r) by_eps[rows[r][5]] = rows[r];
  ASSERT_EQ(by_eps.size(), 2u);
  const std::vector<std::string>& fine = by_eps.at("0.6");
  const std::vector<std::string>& coarse = by_eps.at("1.4");
  EXPECT_EQ(fine[0], "s0000_m00");
  EXPECT_EQ(coarse[14], "1");  // the reference cell
  EXPECT_EQ(fine[1], coarse[1]);
  EXPECT_EQ(fine[2], coarse[2]);  // one subvolume, both models
  EXPECT_GT(std::stod(fine[9]), std::stod(coarse[9]));
  EXPECT_GT(std::stod(fine[12]) / std::stod(fine[9]), std::stod(coarse[12]) / std::stod(coarse[9]));
  EXPECT_GT(std::stod(fine[14]), 2.0);
  EXPECT_NEAR(std::stod(fine[14]), std::stod(fine[13]) / std::stod(coarse[13]), 1e-6 * std::stod(fine[14]));
  // The bonds' affine estimate moves with the model as the modulus does.
  EXPECT_GT(std::stod(fine[15]) / std::stod(coarse[15]), 2.0);
  const nlohmann::json grid = demfem::read_json((dir / "grid" / "study.json").string())["sphere_model_grid"];
  ASSERT_EQ(grid["cells"].size(), 2u);
  EXPECT_EQ(grid["reference"]["eps"], 1.4);
  EXPECT_EQ(grid["cells"][1]["modulus_ratio"], 1.0);
  EXPECT_TRUE(fs::exists(dir / "grid" / "figures" / "modulus_grid.png"));
  EXPECT_EQ(csv_rows(dir / "grid" / "study.csv").size(), 1u);  // measure = "none": no state measured
}

TEST(Study, FitsRecoverTheTrendsTheyModel) {
  const std::vector<double> e = {0, 0.005, 0.01, 0.015, 0.02, 0.025, 0.03};
  std::vector<double> decay, two_lines;
  for (double x : e) {
    decay.push_back(std::exp(-12.0 * x));
    two_lines.push_back(1 - 6.0 * std::min(x, 0.01) - 1.5 * std::max(x - 0.01, 0.0));  // the paper's porosity shape
  }
  const nlohmann::json exponential = demfem::study::fitted_trends(e, decay);
  EXPECT_NEAR(exponential["exponential"]["rate"].get<double>(), 12.0, 1e-9);
  EXPECT_LT(exponential["exponential"]["rms_residual"].get<double>(), 1e-12);
  EXPECT_GT(exponential["linear"]["rms_residual"].get<double>(), 1e-3);
  const nlohmann::json biphasic = demfem::study::fitted_trends(e, two_lines)["biphasic_linear"];
  EXPECT_EQ(biphasic["breakpoint"], 0.01);
  EXPECT_NEAR(biphasic["slope_before"].get<double>(), -6.0, 1e-9);
  EXPECT_NEAR(biphasic["slope_after"].get<double>(), -1.5, 1e-9);
  EXPECT_LT(biphasic["rms_residual"].get<double>(), 1e-12);
  EXPECT_TRUE(demfem::study::fitted_trends({0}, {1}).is_null());
}

TEST(Study, BadStudiesAreRefusedBeforeAnythingIsWrittenAndAFailedSampleSaysWhy) {
  const fs::path dir = demfem::testing::scratch_dir();
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream((dir / name).string()) << text;
    return (dir / name).string();
  };
  // Solid only in the lower half of a 24^3 rock: no subvolume has solid that joins the loaded faces.
  std::string bytes(24 * 24 * 24, '\0');
  for (std::size_t v = 0; v < bytes.size() / 2; ++v) bytes[v] = 1;
  std::ofstream((dir / "half.raw").string(), std::ios::binary) << bytes;
  const std::string rock = "[rocks.half]\npath = \"half.raw\"\ndims = [24, 24, 24]\n[subvolumes]\nsize = 20\ncount = 2\n";
  const auto failed = run_command(study(write("half.toml", rock) + " --out " + (dir / "half").string()));
  EXPECT_EQ(failed.status, 3) << failed.output;
  EXPECT_NE(failed.output.find("failed"), std::string::npos) << failed.output;
  const nlohmann::json result = demfem::read_json((dir / "half" / "samples" / "s0000" / "result.json").string());
  EXPECT_EQ(result["status"], "failed");
  EXPECT_NE(result["reason"].get<std::string>().find("loaded faces"), std::string::npos) << result.dump();
  EXPECT_EQ(demfem::read_json((dir / "half" / "study.json").string())["samples"]["failed"].size(), 2u);

  const std::vector<std::pair<std::string, std::string>> bad = {
      {"[rocks.gone]\npath = \"gone.raw\"\ndims = [24, 24, 24]\n", "gone.raw"},
      {rock + "[loading]\nstrains = [0.02, 0.01]\n", "increase"},
      {rock + "[properties]\nmeasure = \"poro\"\n", "poro"},
      {rock + "[properties]\nlbm_walls = \"spheres\"\nvoxel_rule = \"half_volume\"\n", "centre voxel rule"},
      {rock + "[dem]\ndensity = nan\n", "density"},
      {rock + "[dem]\ndensity_scaling_quantile = 1.0\n", "density_scaling_quantile must be below 1"},
      {rock + "[properties]\nlbm_tolerance = 0\n", "properties.lbm_tolerance must lie in (0, 1)"},
      {rock + "[rockz]\n", "bad.toml: unknown table or key [rockz]"},
      {rock + "[spheres]\neps = [0.6, 0.6]\n", "spheres.eps lists 0.6 twice"},
      {rock + "[spheres]\neps = []\n", "spheres.eps is an empty list"},
      {rock + "[spheres]\neps = [0.6, 1.0]\nreference = {eps = 0.8}\n", "spheres.reference is not a cell"},
      {rock + "[spheres]\nreference = {eps = 0.8}\n", "which [spheres] does not give"},
      {"[rocks.half]\npath = \"half.raw\"\ndims = [24, 24, 24]\n[subvolumes]\nsize = 30\n", "smaller than subvolumes.size"},
      {"[rocks.half]\npath = \"half.raw\"\ndims = [24, 24, 23]\n", "half.raw"},
  };
  for (std::size_t k = 0; k < bad.size(); ++k) {
    const fs::path out = dir / ("bad" + std::to_string(k));
    const auto refused = run_command(study(write("bad.toml", bad[k].first) + " --out " + out.string()));
    EXPECT_EQ(refused.status, 2) << bad[k].first << refused.output;
    EXPECT_NE(refused.output.find(bad[k].second), std::string::npos) << refused.output;
    EXPECT_FALSE(fs::exists(out)) << bad[k].first;
  }
}

}  // namespace
