// validate as a user and as CI meet it: the quick cases stay inside their tolerances, the
// outputs agree with each other, the FEM reacts to the case, bad case files exit with 2.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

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
  // The section plane's field figures beside the control points': as many points as section_uz.csv has per model
  // and strain.
  std::ifstream section(dir / "section_uz.csv");
  std::string line;
  std::getline(section, line);
  std::map<std::string, int> per_model_and_strain;
  while (std::getline(section, line)) ++per_model_and_strain[line.substr(0, line.find(',', 4))];
  ASSERT_FALSE(per_model_and_strain.empty());
  for (const auto& [key, count] : per_model_and_strain) EXPECT_EQ(count, summary["section_metrics"]["points"].get<int>()) << key;
  EXPECT_GE(summary["section_metrics"]["rel_rms_uz"].get<double>(), 0.0);
  EXPECT_LT(summary["section_metrics"]["rel_rms_uz"].get<double>(), 1.0);
}

}  // namespace

TEST(Validate, ListNamesTheShippedCases) {
  const Result r = run("list");
  EXPECT_EQ(r.status, 0);
  for (const char* name : {"fcc", "bcc", "bcc_fracture", "sandstone", "berea_deepore", "pang_1_12", "pang_1_29"})
    EXPECT_NE(r.output.find(name), std::string::npos) << name;
}

namespace {

/// A quick case run end to end: exit 0, consistent outputs, every judged figure within its limit.
void expect_quick_case_passes(const std::string& name) {
  const fs::path dir = scratch(name);
  const Result r = run(name + " --quick --out " + dir.string());
  EXPECT_EQ(r.status, 0) << r.output;
  expect_consistent_outputs(dir);
  const auto summary = demfem::read_json((dir / "summary.json").string());
  ASSERT_TRUE(summary["pass"].is_boolean()) << name << " has no quick tolerance";
  EXPECT_TRUE(summary["pass"].get<bool>());
  EXPECT_EQ(summary["case"], name);
  for (const auto& [figure, judged] : summary["tolerances"].items())
    EXPECT_LE(summary["metrics"][figure].get<double>(), judged["limit"].get<double>()) << name << " " << figure;
  EXPECT_TRUE(summary["fem"]["discretisation_error"].contains("rel_rms_uz"));
  EXPECT_TRUE(summary["fem"]["self_contact"].contains("strain"));
}

}  // namespace

TEST(Validate, QuickFccStaysInsideItsMeasuredTolerance) { expect_quick_case_passes("fcc"); }

TEST(Validate, QuickBccStaysInsideItsMeasuredTolerance) { expect_quick_case_passes("bcc"); }

TEST(Validate, ReducedSandstoneStaysInsideItsMeasuredTolerance) { expect_quick_case_passes("sandstone"); }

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

TEST(Validate, ClampedPlatesReachBothModelsAndStiffenThem) {
  const fs::path dir = scratch("clamped");
  const std::string file = tiny_case(dir);
  const std::string quiet = " --set reference_check.mesh_scale=0";
  const Result roller = run(file + " --out " + (dir / "roller").string() + quiet);
  const Result clamped = run(file + " --out " + (dir / "clamped").string() + quiet + " --set 'loading.boundary=\"clamped\"'");
  ASSERT_LE(roller.status, 1) << roller.output;
  ASSERT_LE(clamped.status, 1) << clamped.output;
  const auto r = demfem::read_json((dir / "roller" / "summary.json").string());
  const auto c = demfem::read_json((dir / "clamped" / "summary.json").string());
  // Holding the plates' lateral motion can only stiffen the sample, in both models (DESIGN.md §5).
  EXPECT_GT(c["fem"]["effective_modulus"].get<double>(), r["fem"]["effective_modulus"].get<double>());
  EXPECT_GT(c["modulus"]["dem_effective_modulus"].get<double>(), r["modulus"]["dem_effective_modulus"].get<double>());
  const auto dem_run = demfem::read_json((dir / "clamped" / "dem" / "run.json").string());
  EXPECT_EQ(dem_run["parameters"]["plates"], "clamped");
  EXPECT_GT(dem_run["plate_spheres"]["top"].get<int>(), 0);
}

TEST(Validate, PropertiesMeasureTheDeformedStatesBesideTheImage) {
  const fs::path dir = scratch("properties");
  const std::string file = tiny_case(dir);
  std::ofstream(file, std::ios::app) << "[properties]\nstrains = [0.02]\nmeasure = \"porosity,specific_surface_area\"\n";
  const Result r = run(file + " --out " + (dir / "out").string() + " --set reference_check.mesh_scale=0");
  ASSERT_LE(r.status, 1) << r.output;
  // The image, the model at rest and at 0.02, two scalars each; the model's rest state normalises to 1.
  std::ifstream csv(dir / "out" / "properties" / "properties.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "state,strain,property,value,normalised_by_model_rest,normalised_by_image");
  std::vector<std::string> rows;
  while (std::getline(csv, line)) rows.push_back(line);
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(rows[0].rfind("image,,porosity,", 0), 0u) << rows[0];
  EXPECT_EQ(rows[2].rfind("dem,0,porosity,", 0), 0u) << rows[2];
  EXPECT_NE(rows[2].find(",1,"), std::string::npos) << rows[2];
  // At strain 0.02 the 40-voxel box keeps the 39 layers below the plate (at 39.2).
  std::ifstream mhd(dir / "out" / "properties" / "strain_0.0200.mhd");
  const std::string header((std::istreambuf_iterator<char>(mhd)), std::istreambuf_iterator<char>());
  EXPECT_NE(header.find("DimSize = 40 40 39"), std::string::npos) << header;
  const auto summary = demfem::read_json((dir / "out" / "summary.json").string());
  EXPECT_EQ(summary["properties"]["strains"], nlohmann::json::array({0.0, 0.02}));
  // A strain the DEM does not record, or a name it does not know: exit 2 before any model runs.
  for (const char* bad : {"properties.strains=[0.015]", "'properties.measure=\"porosity,permeance\"'",
                          "'properties.voxel_rule=\"corner\"'", "'properties.lbm_walls=\"curved\"'"}) {
    const Result refused = run(file + " --out " + (dir / "bad").string() + " --set " + std::string(bad));
    EXPECT_EQ(refused.status, 2) << bad << ": " << refused.output;
    EXPECT_FALSE(fs::exists(dir / "bad" / "dem")) << bad;
  }
}

TEST(Validate, NoVerdictStandsOnAnUnconvergedReference) {
  // A tolerance so tight that no mesh of the budget can get the reference to a tenth of it: the run ends with
  // exit 4, "pass": null and the reason, without solving a refinement that cannot end converged (each divides
  // the estimate by 0.8^-2 here). A limit one refinement can reach is refined to; with the finer check mesh
  // adopted the same pair passes a looser limit.
  const fs::path dir = scratch("unconverged");
  const std::string file = tiny_case(dir);
  const std::string check = " --set reference_check.mesh_scale=0.8";
  const Result once = run(file + " --out " + (dir / "once").string() + check +
                          " --set reference_check.max_refinements=0 --set tolerances.rel_rms_uz=1e-5");
  EXPECT_EQ(once.status, 4) << once.output;
  EXPECT_NE(once.output.find("NOT JUDGED"), std::string::npos) << once.output;
  const auto once_summary = demfem::read_json((dir / "once" / "summary.json").string());
  EXPECT_TRUE(once_summary["pass"].is_null());
  EXPECT_EQ(once_summary["verdict"], "not judged: reference not converged");
  const auto& first = once_summary["fem"]["discretisation_error"];
  EXPECT_FALSE(first["converged"].get<bool>());
  EXPECT_NE(first["stopped_by"].get<std::string>().find("max_refinements"), std::string::npos);
  const double coarse = first["finest_pair_difference_rel_rms_uz"].get<double>() / (1 - 0.64);
  const double fine = 0.64 * coarse;
  EXPECT_NEAR(first["rel_rms_uz"].get<double>(), fine, 1e-12);  // the finest is reported when nothing converges

  const std::string one_refinement = check + " --set reference_check.max_refinements=1";
  const Result hopeless = run(file + " --out " + (dir / "hopeless").string() + one_refinement + " --set tolerances.rel_rms_uz=1e-5");
  EXPECT_EQ(hopeless.status, 4) << hopeless.output;
  const auto search = demfem::read_json((dir / "hopeless" / "summary.json").string())["fem"]["discretisation_error"];
  EXPECT_EQ(search["levels"].size(), 2u);  // the case's mesh and the check at x0.8: the refinement could not converge
  EXPECT_NE(search["stopped_by"].get<std::string>().find("above the limit"), std::string::npos) << search.dump();

  // A tenth of 8 fine: above the finer mesh's estimate, within reach of one refinement (0.64 fine).
  const Result reachable = run(file + " --out " + (dir / "reachable").string() + one_refinement +
                               " --set tolerances.rel_rms_uz=" + std::to_string(8 * fine));
  const auto refined = demfem::read_json((dir / "reachable" / "summary.json").string())["fem"]["discretisation_error"];
  ASSERT_EQ(refined["levels"].size(), 3u) << reachable.output;  // one refinement at x0.64
  EXPECT_NEAR(refined["levels"][2]["mesh_scale"].get<double>(), 0.64, 1e-12);
  EXPECT_NEAR(refined["reference_mesh_scale"].get<double>(), 0.64, 1e-12) << refined.dump();
  EXPECT_EQ(refined["reference_dofs"], refined["levels"][2]["dofs"]);
#ifdef MPIEXEC
  // The same search on two ranks: only rank 0 holds the control points, so the other rank must follow its
  // decision into the refinement (before session 22 it stopped alone and the run crashed under mpirun).
  const Result parallel = demfem::testing::run_command(std::string("OMP_NUM_THREADS=1 timeout 600 ") + MPIEXEC +
                                                       " --allow-run-as-root -np 2 " + VALIDATE_BINARY + " " + file + " --out " +
                                                       (dir / "reachable_np2").string() + one_refinement +
                                                       " --set tolerances.rel_rms_uz=" + std::to_string(8 * fine));
  ASSERT_EQ(parallel.status, reachable.status) << parallel.output;
  const auto on_two = demfem::read_json((dir / "reachable_np2" / "summary.json").string());
  const auto& two_ranks = on_two["fem"]["discretisation_error"];
  ASSERT_EQ(two_ranks["levels"].size(), 3u) << parallel.output;
  EXPECT_EQ(demfem::read_json((dir / "reachable_np2" / "run.json").string())["fem"]["ranks"], 2);
  for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(two_ranks["levels"][k]["dofs"], refined["levels"][k]["dofs"]) << k;
  EXPECT_EQ(two_ranks["reference_dofs"], refined["reference_dofs"]);
  // The same meshes solved to CG's relative residual 1e-6 on one rank and on two.
  EXPECT_NEAR(two_ranks["rel_rms_uz"].get<double>(), refined["rel_rms_uz"].get<double>(), 1e-3 * refined["rel_rms_uz"].get<double>() + 1e-6);
#endif

  // A tenth of 5.2 fine: two steps of 0.8 away (0.64^2 fine = 0.41 fine); the mesh two steps finer is solved,
  // not the one between.
  const Result two_steps = run(file + " --out " + (dir / "two_steps").string() + check + " --set reference_check.max_refinements=2" +
                               " --set tolerances.rel_rms_uz=" + std::to_string(5.2 * fine));
  const auto jumped = demfem::read_json((dir / "two_steps" / "summary.json").string())["fem"]["discretisation_error"];
  ASSERT_GE(jumped["levels"].size(), 3u) << two_steps.output;
  EXPECT_NEAR(jumped["levels"][2]["mesh_scale"].get<double>(), 0.512, 1e-12) << jumped.dump();
  EXPECT_EQ(jumped["levels"].size(), 3u) << jumped.dump();  // the budget ends at 0.8 x 0.64

  const double limit = 10 * 0.5 * (coarse + fine);  // a tenth of it lies between the two
  const Result adopted = run(file + " --out " + (dir / "adopted").string() + check +
                             " --set reference_check.max_refinements=0 --set tolerances.rel_rms_uz=" + std::to_string(limit));
  EXPECT_LE(adopted.status, 1) << adopted.output;
  const auto judged = demfem::read_json((dir / "adopted" / "summary.json").string());
  EXPECT_TRUE(judged["pass"].is_boolean());
  EXPECT_TRUE(judged["fem"]["discretisation_error"]["converged"].get<bool>());
  EXPECT_NEAR(judged["fem"]["discretisation_error"]["reference_mesh_scale"].get<double>(), 0.8, 1e-12);
  EXPECT_EQ(judged["fem"]["dofs"], judged["fem"]["discretisation_error"]["levels"][1]["dofs"]);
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
  bad(geometry + "[loading]\nboundary = \"glued\"\n", "loading.boundary");
  // Tables the FEM and the mesher read are checked before the DEM runs: nothing of a model is left behind.
  for (const auto& [table, words] : {std::pair<std::string, std::string>{"[fem]\npoisson_ratio = 0.5\n", "poisson_ratio"},
                                     {"[fem]\ndegree = 3\n", "degree"},
                                     {"[fem]\ndegree = \"two\"\n", "fem.degree"},
                                     {"[fem]\nvtu = 1\n", "must be true or false"},
                                     {"[mesh]\nexude = 1\n", "mesh.exude must be true or false"},
                                     // Keys the run sets from [loading] and the image box would be dropped: refused.
                                     {"[dem]\nplates = \"clamped\"\n", "dem.plates is set by the validate run"},
                                     {"[dem]\ntop_wall = 50\n", "dem.top_wall is set by the validate run"},
                                     {"[fem]\nstrains = [0.01]\n", "fem.strains is set by the validate run"},
                                     {"[fem]\nboundary = \"clamped\"\n", "fem.boundary is set by the validate run"},
                                     {"[fem]\nyoungs_modulus = 1e9\n", "fem.youngs_modulus is now fem.young_modulus"}}) {
    fs::remove_all(dir / "out");
    bad(geometry + table, words);
    EXPECT_FALSE(fs::exists(dir / "out" / "dem")) << table;
  }
  EXPECT_EQ(run("no_such_case").status, 2);
  // --quick on a case without a [quick] table would run the full case: refused, and the message names the file.
  std::ofstream(dir / "no_quick.toml") << geometry;
  const Result quick = run((dir / "no_quick.toml").string() + " --quick --out " + (dir / "out").string());
  EXPECT_EQ(quick.status, 2) << quick.output;
  EXPECT_NE(quick.output.find("no_quick.toml: --quick needs a [quick] table"), std::string::npos) << quick.output;
}

namespace {

std::vector<std::map<std::string, std::string>> read_csv_rows(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream head(line);
  for (std::string h; std::getline(head, h, ',');) header.push_back(h);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::map<std::string, std::string> values;
    for (const std::string& h : header) std::getline(row, values[h], ',');
    rows.push_back(values);
  }
  return rows;
}

}  // namespace

TEST(Validate, FractureReportsItsPeakBreaksFragmentsAndConvergence) {
  // The quick BCC fracture case (50^3, the paper's weak bonds): the summary agrees with the DEM's own files, the
  // pieces only ever split, the time step is converged, and the exit status follows the rate search.
  const fs::path dir = scratch("bcc_fracture");
  const Result r = run("bcc_fracture --quick --out " + dir.string());
  const auto summary = demfem::read_json((dir / "summary.json").string());
  ASSERT_EQ(summary["mode"], "fracture") << r.output;
  const bool converged = summary["convergence"]["converged"].get<bool>();
  EXPECT_EQ(r.status, converged ? 0 : 4) << r.output;
  EXPECT_EQ(summary["pass"].get<bool>(), converged);

  const auto& fracture = summary["fracture"];
  double peak = 0;
  for (const auto& row : read_csv_rows(dir / "dem" / "stress_strain.csv")) peak = std::max(peak, std::stod(row.at("stress_zz")));
  EXPECT_EQ(fracture["peak_stress"].get<double>(), peak);
  const auto breaks = read_csv_rows(dir / "dem" / "breaks.csv");
  const auto tension = std::count_if(breaks.begin(), breaks.end(), [](const auto& b) { return b.at("mode") == "tension"; });
  EXPECT_EQ(fracture["bonds_broken"].get<std::size_t>(), breaks.size());
  EXPECT_EQ(fracture["bonds_broken_tension"].get<long>(), tension);
  EXPECT_GT(breaks.size(), fracture["bonds"].get<std::size_t>() / 4) << "the quick case should fall apart";
  EXPECT_LT(fracture["peak_stress"].get<double>(), 5e4) << "weaker than the paper's bonds allow (see the case file)";
  // The regression of the quick peak: 2,318 Pa at strain 0.0065 measured in session 13 (200 transit times; the
  // run is the same on any thread count). A change of the bond law, the damping or the integrator that moves it
  // by more than 10 % has to say why here.
  EXPECT_NEAR(fracture["peak_stress"].get<double>(), 2318.0, 232.0);

  // Clusters of intact bonds only split: the largest never grows, and the frames are those of [loading].
  double largest = 1.0;
  std::size_t frames = 0;
  for (const auto& frame : fracture["frames"]) {
    EXPECT_LE(frame["largest_fragment_share"].get<double>(), largest) << frame;
    largest = frame["largest_fragment_share"].get<double>();
    EXPECT_GE(frame["fragments"].get<int>(), 1);
    ++frames;
  }
  EXPECT_EQ(frames, 7u);  // the strains after 0
  EXPECT_EQ(fracture["fragments"], fracture["frames"].back()["fragments"]);

  // The search: every rate twice as slow as the one before, the slowest reported; half the time step moves the
  // peak by less than the tolerance (measured 0.0 % and 0.15 % on the full case, 0.8 % on this one).
  const auto& runs = summary["convergence"]["runs"];
  ASSERT_GE(runs.size(), 3u);
  for (std::size_t k = 1; k + 1 < runs.size(); ++k)
    EXPECT_EQ(runs[k]["loading_transit_times"].get<double>(), 2 * runs[k - 1]["loading_transit_times"].get<double>());
  EXPECT_EQ(summary["convergence"]["reported_run"], runs[runs.size() - 2]["run"]);
  EXPECT_EQ(summary["dem"]["loading_transit_times"], runs[runs.size() - 2]["loading_transit_times"]);
  EXPECT_LT(summary["convergence"]["peak_change_half_time_step"].get<double>(), summary["convergence"]["peak_tolerance"].get<double>());
  EXPECT_EQ(read_csv_rows(dir / "fracture_convergence.csv").size(), runs.size());
  for (const char* f : {"stress_strain.png", "fracture_frames.csv", "run.json", "dem/dem.pvd", "fracture_frames/strain_0.0120.png"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  EXPECT_FALSE(fs::exists(dir / "convergence" / "rate_100" / "frames"));  // only the reported run keeps its frames
  // The ParaView state names the reported run's frames by their absolute path.
  std::ifstream state(dir / "fracture_state.py");
  const std::string state_text((std::istreambuf_iterator<char>(state)), std::istreambuf_iterator<char>());
  EXPECT_NE(state_text.find("DEM_PVD = \"" + fs::absolute(dir / "dem" / "dem.pvd").lexically_normal().string() + "\""), std::string::npos);

  // What a fracture case cannot use is refused before anything runs.
  const fs::path bad = dir / "bad.toml";
  for (const auto& [extra, words] :
       {std::pair<std::string, std::string>{"[fem]\ndegree = 1\n", "[fem] has no use in a fracture case"},
        {"[tolerances]\nrel_rms_uz = 0.1\n", "[tolerances] has no use in a fracture case"}}) {
    std::ofstream(bad) << "[geometry]\nsource = \"generator\"\nlattice = \"bcc\"\nsize = 30\n[dem]\nrecord_hold = false\n"
                          "[fracture]\n"
                       << extra;
    const Result refused = run(bad.string() + " --out " + (dir / "bad").string());
    EXPECT_EQ(refused.status, 2) << refused.output;
    EXPECT_NE(refused.output.find(words), std::string::npos) << refused.output;
  }
  std::ofstream(bad) << "[geometry]\nsource = \"generator\"\nlattice = \"bcc\"\nsize = 30\n[fracture]\n";
  const Result held = run(bad.string() + " --out " + (dir / "bad").string());
  EXPECT_EQ(held.status, 2) << held.output;
  EXPECT_NE(held.output.find("record_hold = false"), std::string::npos) << held.output;
  // A case without `name` is named by its file (not by the resolved copy the run reads); without the convergence
  // check the run is not judged and exits 0.
  const fs::path nameless = dir / "nameless_fracture.toml";
  std::ofstream(nameless) << "[geometry]\nsource = \"generator\"\nlattice = \"bcc\"\nsize = 30\n[spheres]\neps = 1.0\n"
                             "r_max = 3.5\nr_min = 1.0\n[dem]\nrecord_hold = false\n[loading]\nstrains = [0.0, 0.01]\n"
                             "[fracture]\nconvergence_check = false\n";
  const Result unchecked = run(nameless.string() + " --out " + (dir / "nameless").string());
  EXPECT_EQ(unchecked.status, 0) << unchecked.output;
  const auto unchecked_summary = demfem::read_json((dir / "nameless" / "summary.json").string());
  EXPECT_EQ(unchecked_summary["case"], "nameless_fracture");
  EXPECT_TRUE(unchecked_summary["pass"].is_null());
  const Result sweep = run("bcc_fracture --sweep --out " + (dir / "bad").string());
  EXPECT_EQ(sweep.status, 2) << sweep.output;
  EXPECT_NE(sweep.output.find("runs the DEM alone"), std::string::npos) << sweep.output;
}

TEST(Validate, SweepJudgesEveryRunAgainstTheFinestFemAndAgreesWithValidate) {
  const fs::path dir = scratch("sweep");
  const std::string file = tiny_case(dir);
  const std::string sets = " --set tolerances.rel_rms_uz=0.5 --set 'sweep.mesh_scales=[1.5, 1.0]' --set 'sweep.degrees=[1, 2]'"
                           " --set 'sweep.spheres=[{eps = 0.9}, {eps = 2.0}]'";
  const Result sweep = run(file + " --sweep --out " + (dir / "sweep").string() + sets);
  ASSERT_EQ(sweep.status, 0) << sweep.output;
  const Result single = run(file + " --out " + (dir / "single").string() + sets);
  ASSERT_LE(single.status, 1) << single.output;
  EXPECT_TRUE(fs::exists(dir / "sweep" / "pareto.png"));

  std::ifstream in(dir / "sweep" / "sweep.csv");
  std::string line;
  std::getline(in, line);
  std::map<std::string, double> error;
  std::size_t references = 0;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::vector<std::string> cell;
    for (std::string c; std::getline(row, c, ',');) cell.push_back(c);
    ASSERT_GE(cell.size(), 19u) << line;
    error[cell[0] + " " + cell[1]] = std::stod(cell[13]);
    if (cell[18] == "true") {
      ++references;
      EXPECT_EQ(cell[1], "P2 mesh x1");  // the finest mesh at the highest degree
    }
  }
  EXPECT_EQ(error.size(), 6u);  // 2 meshes x 2 degrees + 2 sphere models
  EXPECT_EQ(references, 1u);
  EXPECT_EQ(error.at("FEM P2 mesh x1"), 0.0);
  EXPECT_GT(error.at("FEM P1 mesh x1"), 0.0);
  EXPECT_GT(error.at("FEM P2 mesh x1.5"), 0.0);
  // The sweep's reference is validate's FEM (same mesh, degree and points), and the DEM is deterministic:
  // the sweep's row of the case's own sphere model is validate's discrepancy, and its coarse P2 row is the
  // reference check of validate's summary.
  const auto summary = demfem::read_json((dir / "single" / "summary.json").string());
  EXPECT_NEAR(error.at("DEM eps 0.9 r_max 4.5 r_min 1"), summary["metrics"]["rel_rms_uz"].get<double>(), 1e-12);
  const auto& check = summary["fem"]["discretisation_error"];
  EXPECT_NEAR(error.at("FEM P2 mesh x1.5"), check["finest_pair_difference_rel_rms_uz"].get<double>(), 1e-12);
  // Richardson with p = 2 and the coarser check mesh (r = 1 / 1.5): the case's mesh is r^2 / (1 - r^2) = 1 / 1.25
  // of the difference off.
  EXPECT_NEAR(check["rel_rms_uz"].get<double>(), check["finest_pair_difference_rel_rms_uz"].get<double>() / 1.25, 1e-12);
  EXPECT_TRUE(check["converged"].get<bool>());
  EXPECT_EQ(check["reference_mesh_scale"], 1.0);
  // The sweep states its own reference's error the same way (its two finest P2 meshes are these two).
  const auto sweep_summary = demfem::read_json((dir / "sweep" / "sweep.json").string());
  EXPECT_NEAR(sweep_summary["reference"]["discretisation_error"]["rel_rms_uz"].get<double>(), check["rel_rms_uz"].get<double>(),
              1e-12);
  // The cheapest DEM within the tolerance is the one the sweep names.
  const auto picked = demfem::read_json((dir / "sweep" / "sweep.json").string());
  ASSERT_FALSE(picked["cheapest_DEM"].is_null());
  EXPECT_LE(picked["cheapest_DEM"]["rel_rms_uz"].get<double>(), 0.5);
  for (const auto& r : picked["runs"])
    if (r["model"] == "DEM" && r["rel_rms_uz"].get<double>() <= 0.5) {
      EXPECT_GE(r["wall_s"].get<double>(), picked["cheapest_DEM"]["wall_s"].get<double>());
    }
  // A bad sweep entry is an input error.
  const Result bad = run(file + " --sweep --out " + (dir / "bad").string() + " --set 'sweep.degrees=[3]'");
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_NE(bad.output.find("sweep.degrees"), std::string::npos) << bad.output;
}

TEST(Validate, SplitSeparatesTheSphereGeometryFromTheBondNetwork) {
  // --split solves the FEM on the union of the DEM's spheres: the DEM - FEM discrepancy splits into the sphere
  // model's geometry (sphere FEM vs voxel FEM) and the network's mechanics (DEM vs sphere FEM), which bound it by
  // the triangle inequality: total <= network (1 + geometry) + geometry.
  const fs::path dir = scratch("split");
  const Result r = run(tiny_case(dir) + " --split --set dem.bond_rule=surface_gap --set reference_check.mesh_scale=0 --out " +
                       (dir / "out").string());
  ASSERT_LE(r.status, 1) << r.output;
  EXPECT_NE(r.output.find("split (FEM on the union of the spheres"), std::string::npos) << r.output;
  const auto summary = demfem::read_json((dir / "out" / "summary.json").string());
  const auto& split = summary["split"];
  ASSERT_TRUE(split.contains("geometry_rel_rms_uz")) << split.dump();
  const double geometry = split["geometry_rel_rms_uz"], network = split["network_rel_rms_uz"];
  const double total = summary["metrics"]["rel_rms_uz"];
  EXPECT_GT(geometry, 0.0);
  EXPECT_LT(geometry, 0.2);  // the union of the spheres is most of the solid
  EXPECT_GT(network, 0.0);
  EXPECT_LE(total, network * (1 + geometry) + geometry + 1e-12);
  EXPECT_GT(split["union_iou"].get<double>(), 0.7);
  EXPECT_LE(split["union_iou"].get<double>(), 1.0);
  EXPECT_TRUE(summary["stage_wall_s"].contains("split"));
  // With bonds on the solid's necks the DEM's geometry is the voxel solid: the split says so and solves nothing.
  const Result neck = run(tiny_case(dir) + " --split --set reference_check.mesh_scale=0 --out " + (dir / "neck").string());
  ASSERT_LE(neck.status, 1) << neck.output;
  const auto neck_summary = demfem::read_json((dir / "neck" / "summary.json").string());
  EXPECT_FALSE(neck_summary["split"]["applies"].get<bool>());
  EXPECT_FALSE(neck_summary["stage_wall_s"].contains("split"));
}

TEST(Validate, CropsReportTheDistributionOverSeededCubesOfTheImage) {
  // The quick pang_1_29: two 48^3 crops at seeded origins, each a validation of its own with the case's points at
  // their fractional place; crops.json's distribution is that of the crops' own summaries.
  const fs::path dir = scratch("crops");
  const Result r = run("pang_1_29 --quick --crops --out " + dir.string());
  ASSERT_TRUE(r.status == 0 || r.status == 1) << r.output;
  const auto crops = demfem::read_json((dir / "crops.json").string());
  ASSERT_EQ(crops["runs"].size(), 2u);
  EXPECT_EQ(crops["crops"]["size"], 48);
  std::vector<double> values;
  for (const auto& run : crops["runs"]) {
    for (int a = 0; a < 3; ++a) {
      EXPECT_GE(run["origin"][a].get<int>(), 0);
      EXPECT_LE(run["origin"][a].get<int>(), 100 - 48);
    }
    const fs::path crop_dir = dir / run["crop"].get<std::string>();
    const auto summary = demfem::read_json((crop_dir / "summary.json").string());
    EXPECT_EQ(summary["case"], "pang_1_29_" + run["crop"].get<std::string>());
    EXPECT_EQ(summary["metrics"]["rel_rms_uz"], run["rel_rms_uz"]);
    if (run["status"] != 4) values.push_back(run["rel_rms_uz"].get<double>());  // a crop not judged is listed apart
    // The crop and the points the crop's run was given: the origin in crops.json, P1 = 75 of 100 -> 36 of 48.
    const auto overrides = demfem::read_json((crop_dir / "run.json").string())["overrides"];
    const std::string crop = "geometry.crop=[" + std::to_string(run["origin"][0].get<int>()) + "," +
                             std::to_string(run["origin"][1].get<int>()) + "," + std::to_string(run["origin"][2].get<int>()) +
                             ",48,48,48]";
    EXPECT_NE(std::find(overrides.begin(), overrides.end(), crop), overrides.end()) << overrides.dump();
    EXPECT_NE(std::find(overrides.begin(), overrides.end(), "points.P1=[36,36,36]"), overrides.end()) << overrides.dump();
  }
  ASSERT_FALSE(values.empty()) << r.output;  // the quick crops' references converge (x1.5 check)
  EXPECT_EQ(crops["section_pre_contact_rel_rms_uz"]["crops"].get<std::size_t>(), values.size());
  const auto& d = crops["rel_rms_uz"];
  EXPECT_EQ(d["crops"].get<std::size_t>() + d["not_judged"].size(), 2u);
  ASSERT_EQ(d["crops"].get<std::size_t>(), values.size());
  if (values.size() == 2) {
    EXPECT_EQ(d["max"].get<double>(), std::max(values[0], values[1]));
    EXPECT_EQ(d["median"].get<double>(), std::min(values[0], values[1]));  // nearest rank of two
  }
  std::ifstream csv(dir / "crops.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "crop,x0,y0,z0,size,status,quantity,value");
  int rel_rows = 0;
  while (std::getline(csv, line)) rel_rows += line.find(",rel_rms_uz,") != std::string::npos;
  EXPECT_EQ(rel_rows, 2);
}

namespace {

/// stability.csv as rows of named cells (its text cells are quoted and may hold commas).
std::vector<std::map<std::string, std::string>> read_quoted_csv(const fs::path& file) {
  std::ifstream in(file);
  const auto split = [](const std::string& line) {
    std::vector<std::string> cells(1);
    bool quoted = false;
    for (char ch : line) {
      if (ch == '"') quoted = !quoted;
      else if (ch == ',' && !quoted) cells.emplace_back();
      else cells.back() += ch;
    }
    return cells;
  };
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = split(line);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    EXPECT_EQ(cells.size(), header.size()) << line;
    std::map<std::string, std::string> row;
    for (std::size_t k = 0; k < std::min(cells.size(), header.size()); ++k) row[header[k]] = cells[k];
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

TEST(Validate, StabilityMapFindsWhereEachMethodFails) {
  // The quick FCC's map with the default knobs. Each failure mode is detected: the DEM blows up past some multiple of
  // its stable estimate (never above 1: the estimate is conservative), loads too fast to stay within the numerical
  // tolerance of the slowest run (or so fast that the driver refuses), loses the plates at a large eps; the FEM's P1
  // is too stiff on the case's mesh, and its solid penetrates itself near the strain the T-S gap closes.
  const fs::path dir = scratch("stability");
  const Result r = run("fcc --quick --stability --out " + dir.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "stability.png"));
  const auto summary = demfem::read_json((dir / "stability.json").string());
  EXPECT_TRUE(summary["case_settings_safe"].get<bool>());
  const double limit = summary["numerical_tolerance"].get<double>();
  EXPECT_NEAR(limit, 0.015, 1e-12);  // a tenth of the quick case's tolerance
  std::map<std::string, std::vector<std::map<std::string, std::string>>> by_knob;
  for (const auto& row : read_quoted_csv(dir / "stability.csv")) by_knob[row.at("knob")].push_back(row);
  for (const char* knob : {"time_step_factor", "loading_transit_times", "damping_ratio", "eps", "min_dihedral_deg", "degree", "strain"})
    EXPECT_FALSE(by_knob[knob].empty()) << knob;
  // Every judged row is safe exactly when it ran, its records were at rest and its error is within the knob's limit.
  for (const auto& [knob, rows] : by_knob)
    for (const auto& row : rows) {
      if (row.at("rel_rms_uz").empty() || row.at("limit").empty() || row.at("reference") == "true") continue;
      const bool within = std::stod(row.at("rel_rms_uz")) <= std::stod(row.at("limit"));
      const bool rested = row.at("records_not_at_rest").empty() || row.at("records_not_at_rest") == "0";
      EXPECT_EQ(row.at("status") == "safe", within && rested && row.at("reason").empty()) << knob << " " << row.at("setting");
    }
  // The summary's first failing value is the first failing row of each knob, and the safe values are the ones before it.
  for (const auto& knob : summary["knobs"]) {
    const auto& rows = by_knob[knob["knob"].get<std::string>()];
    const auto first = std::find_if(rows.begin(), rows.end(), [](const auto& row) { return row.at("status") == "fails"; });
    EXPECT_EQ(knob["safe_values"].size(), std::size_t(first - rows.begin())) << knob["knob"];
    if (first == rows.end()) {
      EXPECT_TRUE(knob["first_failing"].is_null());
    } else {
      EXPECT_EQ(knob["first_failing"]["setting"].get<std::string>(), first->at("setting"));
    }
  }
  const auto first_failing = [&](const std::string& knob) {
    for (const auto& k : summary["knobs"])
      if (k["knob"] == knob) return k["first_failing"];
    return nlohmann::json();
  };
  const auto time_step = first_failing("time_step_factor");
  ASSERT_FALSE(time_step.is_null());
  EXPECT_NE(time_step["reason"].get<std::string>().find("blow-up"), std::string::npos);
  EXPECT_GT(time_step["value"].get<double>(), 1.0);
  EXPECT_EQ(by_knob["time_step_factor"].back().at("status"), "fails");  // the sweep stops at the blow-up
  const auto rate = first_failing("loading_transit_times");
  ASSERT_FALSE(rate.is_null());
  EXPECT_LT(rate["value"].get<double>(), 10.0);  // the case's own rate is safe
  EXPECT_NE(by_knob["loading_transit_times"].back().at("reason").find("refused"), std::string::npos);
  const auto eps = first_failing("eps");
  ASSERT_FALSE(eps.is_null());
  EXPECT_NE(eps["reason"].get<std::string>().find("loaded faces"), std::string::npos);
  EXPECT_EQ(first_failing("degree")["setting"], "P1");
  const auto contact = first_failing("strain");
  ASSERT_FALSE(contact.is_null());
  EXPECT_GT(contact["value"].get<double>(), 0.08);  // T meets S: the rigid-sphere estimate 0.078, the FEM's spheres deform
  EXPECT_LT(contact["value"].get<double>(), 0.12);
  // Bad knobs are refused before any model runs, naming the key.
  const Result bad = run("fcc --quick --stability --out " + (dir / "bad").string() + " --set 'stability.time_step_factors=[20]'");
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_NE(bad.output.find("stability.time_step_factors"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(dir / "bad" / "stability.csv"));
  const Result fracture = run("bcc_fracture --stability --out " + (dir / "fracture").string());
  EXPECT_EQ(fracture.status, 2) << fracture.output;
}
