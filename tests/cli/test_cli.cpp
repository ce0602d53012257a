// The demfem program as a user meets it: exit status 0/2, a one-line error naming the problem,
// and no output file that looks like success when the input is bad.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/run_command.hpp"

#include "demfem/common/run_info.hpp"
#include "demfem/common/sphere_csv.hpp"
#include "support/scratch_dir.hpp"

namespace fs = std::filesystem;

namespace {

using Result = demfem::testing::CommandResult;

Result run(const std::string& args) { return demfem::testing::run_command(std::string(DEMFEM_BINARY) + " " + args); }

fs::path scratch() {
  return demfem::testing::scratch_dir();
}

std::string write_bytes(const std::string& name, const std::vector<unsigned char>& bytes) {
  const fs::path path = scratch() / name;
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  return path.string();
}

std::string berea() { return std::string(DEMFEM_CASES_DIR) + "/sandstone/berea_icl_100.raw"; }

int lines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

/// Runs `demfem spheres` on bad input and checks the contract: exit 2, one line naming the problem, no CSV.
void expect_bad_input(const std::string& image_args, const std::string& expected_words) {
  const fs::path out = scratch() / "should_not_exist.csv";
  fs::remove(out);
  const Result r = run("spheres " + image_args + " --out " + out.string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_EQ(lines(r.output), 1) << r.output;
  EXPECT_NE(r.output.find(expected_words), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace

TEST(Cli, HelpOnEveryCommand) {
  for (const char* command : {"", "generate", "convert", "spheres", "sweep-spheres"}) {
    const Result r = run(std::string(command) + " --help");
    EXPECT_EQ(r.status, 0) << command;
    EXPECT_NE(r.output.find("Usage"), std::string::npos) << command;
  }
  EXPECT_EQ(run("no-such-command").status, 2);
  EXPECT_EQ(run("").status, 2);
}

// Issue 15 item 4: the front holds the image, sphere and DEM commands only; mesh and fem run in demfem-fem.
TEST(Cli, TheFrontLoadsNeitherDealIINorPetscNorCgal) {
  const Result r = demfem::testing::run_command("ldd " + std::string(DEMFEM_BINARY));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("libc.so"), std::string::npos) << r.output;
  for (const char* library : {"libdeal", "petsc", "libmpi", "CGAL", "libgmp", "libtbb"})
    EXPECT_EQ(r.output.find(library), std::string::npos) << library << " in\n" << r.output;
}

TEST(Cli, SpheresOnTheSandstoneCase) {
  const fs::path dir = scratch();
  const Result r = run("spheres " + berea() + " --dims 100 100 100 --clean --eps 0.9 --rmax 4.5 --rmin 1 --mc-samples 200000 --seed 7 --out " +
                       (dir / "s.csv").string() + " --stats " + (dir / "s.json").string() + " --vtp " + (dir / "s.vtp").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const auto spheres = demfem::read_spheres_csv((dir / "s.csv").string());
  const auto stats = demfem::read_json((dir / "s.json").string());
  EXPECT_EQ(stats["n_final"].get<std::size_t>(), spheres.size());
  // --clean removes the solid that does not connect z = 0 with z = 100 before the model is built.
  const std::size_t kept = stats["n_solid_voxels"].get<std::size_t>();
  EXPECT_EQ(stats["solid_cleaning"]["solid_voxels_before"].get<std::size_t>(), 784697u);
  EXPECT_EQ(stats["solid_cleaning"]["solid_voxels_removed"].get<std::size_t>(), 784697u - kept);
  EXPECT_GT(kept, 784000u);
  EXPECT_EQ(stats["n_initial"].get<std::size_t>(), kept);
  EXPECT_EQ(stats["volume_loss"]["seed"].get<int>(), 7);
  EXPECT_EQ(stats["volume_loss"]["samples"].get<int>(), 200000);
  std::size_t histogram_total = 0;
  for (const auto& bin : stats["radius_histogram"]) {
    EXPECT_GE(bin["r"].get<double>(), 1.0);  // R_min = 1
    EXPECT_LE(bin["r"].get<double>(), 4.5);  // R_max = 4.5
    histogram_total += bin["count"].get<std::size_t>();
  }
  EXPECT_EQ(histogram_total, spheres.size());
  for (const auto& s : spheres) {
    EXPECT_EQ(s.x - std::floor(s.x), 0.5);  // centres on voxel centres
    EXPECT_GE(s.r, 1.0);
  }
  EXPECT_DOUBLE_EQ(stats["porosity_image"].get<double>(), 1.0 - double(kept) / 1e6);
  EXPECT_GT(stats["iou"].get<double>(), 0.8);
  EXPECT_TRUE(fs::exists(dir / "s.vtp"));
}

TEST(Cli, BadImagesGiveOneLineAndExitTwo) {
  expect_bad_input("/nonexistent/image.raw --dims 10 10 10", "/nonexistent/image.raw");
  expect_bad_input(berea() + " --dims 100 100 99", "bytes");
  const std::string grey = write_bytes("grey.raw", {0, 1, 255, 0, 1, 0, 0, 1});
  expect_bad_input(grey + " --dims 2 2 2", "not binary");
  const std::string empty = write_bytes("empty.raw", std::vector<unsigned char>(27, 0));
  expect_bad_input(empty + " --dims 3 3 3", "no solid");
  expect_bad_input(berea() + " --dims 100 100 100 --eps nan", "eps");
  expect_bad_input(berea() + " --dims 100 100 100 --rmax 0.2", "r_max");
  // Issue 14 items 6 and 8: a negative count no longer wraps to 2^64 - 5, NaN no longer passes for a number.
  expect_bad_input(berea() + " --dims 100 100 100 --mc-samples -5", "--mc-samples");
  expect_bad_input(berea() + " --dims 100 100 100 --threshold nan", "--threshold");
  expect_bad_input(berea() + " --dims 100 100 100 --voxel-size nan", "--voxel-size");
  // Item 11: an output that cannot be written is refused before the sphere CSV is.
  expect_bad_input(berea() + " --dims 100 100 100 --stats /nonexistent/stats.json", "--stats /nonexistent/stats.json");
  expect_bad_input(berea() + " --dims 100 100 100 --vtp " + scratch().string(), "is a directory");
}

TEST(Cli, HugeEpsKeepsOnlyWhatNoLargerSphereRemoves) {
  // eps 1e18 once overflowed the search half-width (float -> int64) and skipped the reduction. With every sphere
  // in reach of every larger one, a kept sphere is one no larger kept sphere removes: on a solid 6^3 cube, whose
  // distance map peaks in the middle, far fewer than the 216 voxels.
  const std::string cube = write_bytes("cube.raw", std::vector<unsigned char>(216, 1));
  const fs::path out = scratch() / "huge_eps.csv";
  const Result huge = run("spheres " + cube + " --dims 6 6 6 --eps 1e18 --mc-samples 1000 --out " + out.string());
  ASSERT_EQ(huge.status, 0) << huge.output;
  const std::size_t kept = demfem::read_spheres_csv(out.string()).size();
  const Result two = run("spheres " + cube + " --dims 6 6 6 --eps 1000 --mc-samples 1000 --out " + out.string());
  ASSERT_EQ(two.status, 0) << two.output;
  EXPECT_EQ(kept, demfem::read_spheres_csv(out.string()).size());  // beyond the image's size eps changes nothing
  EXPECT_LT(kept, 216u / 4);
}

TEST(Cli, RunInfoSaysHowManyThreadsTheRunHad) {
  // Issue 14 item 9: the run-info unit was compiled without OpenMP and always said 1.
  const fs::path out = scratch() / "threads.csv", stats = scratch() / "threads.json";
  const Result r = demfem::testing::run_command("OMP_NUM_THREADS=2 " + std::string(DEMFEM_BINARY) + " spheres " + berea() +
                                                " --dims 100 100 100 --eps 1 --mc-samples 1000 --out " + out.string() +
                                                " --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(demfem::read_json(stats.string())["run"]["openmp_threads"], 2);
}

TEST(Cli, ThresholdSelectsTheSolidOfAGreyImage) {
  const std::string grey = write_bytes("grey2.raw", {0, 200, 255, 10, 130, 0, 0, 90});
  const fs::path out = scratch() / "grey.csv";
  const Result r = run("spheres " + grey + " --dims 2 2 2 --threshold 128 --eps 0 --mc-samples 1000 --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(demfem::read_spheres_csv(out.string()).size(), 3u);  // 200, 255, 130
}

TEST(Cli, GenerateWritesTheLatticeAndItsPredictions) {
  const fs::path out = scratch() / "fcc40.mhd";
  const Result r = run("generate fcc --size 40 --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("S-T"), std::string::npos);
  EXPECT_NE(r.output.find("closes at strain 0.0783"), std::string::npos);
  EXPECT_TRUE(fs::exists(scratch() / "fcc40.raw"));
  EXPECT_EQ(fs::file_size(scratch() / "fcc40.raw"), 40u * 40u * 40u);
  EXPECT_EQ(run("generate hcp --out x.mhd").status, 2);
}

TEST(Cli, SweepWritesLongCsvAndThePlotsDrawnFromIt) {
  const fs::path dir = scratch() / "sweep";
  fs::remove_all(dir);
  const fs::path image = scratch() / "fcc32.mhd";
  ASSERT_EQ(run("generate fcc --size 32 --out " + image.string()).status, 0);
  const Result r = run("sweep-spheres " + image.string() + " --eps 0,0.5,1 --rmax 100,3 --rmin 0,1 --mc-samples 20000 --out " + dir.string());
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream csv(dir / "sweep.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "eps,r_max,r_min,metric,radius,value");
  int n_spheres_rows = 0;
  double count_unlimited_eps0 = -1, count_rmax3_eps0 = -1;
  while (std::getline(csv, line)) {
    if (line.find(",n_spheres,") == std::string::npos) continue;
    ++n_spheres_rows;
    if (line.rfind("0,100,0,n_spheres,", 0) == 0) count_unlimited_eps0 = std::stod(line.substr(line.rfind(',') + 1));
    if (line.rfind("0,3,0,n_spheres,", 0) == 0) count_rmax3_eps0 = std::stod(line.substr(line.rfind(',') + 1));
  }
  EXPECT_EQ(n_spheres_rows, 3 * 2 * 2);
  EXPECT_GT(count_rmax3_eps0, count_unlimited_eps0);  // capping the radius needs more spheres
  for (const char* png : {"fig05_spheres_vs_eps.png", "fig06_spheres_vs_eps_rmax.png", "fig07_radius_distribution.png",
                          "fig09_spheres_vs_eps_rmin1.png", "fig10_smallest_vs_eps.png", "fig15_volume_loss.png"})
    EXPECT_GT(fs::file_size(dir / png), 1000u) << png;
  EXPECT_TRUE(fs::exists(dir / "sweep.json"));
}

// Issue 15 item 5: a program finds its scripts in share/demfem beside its own folder, and a figure that cannot
// be drawn is a warning on a run whose results are written. A copy of demfem in a prefix of its own whose
// plot script fails shows both.
TEST(Cli, AFigureThatCannotBeDrawnIsAWarning) {
  const fs::path prefix = scratch() / "prefix";
  fs::remove_all(prefix);
  fs::create_directories(prefix / "bin");
  fs::create_directories(prefix / "share/demfem/scripts");
  fs::copy_file(DEMFEM_BINARY, prefix / "bin/demfem");
  std::ofstream(prefix / "share/demfem/scripts/plot_sweep.py") << "import sys\nsys.exit('no figures today')\n";
  const fs::path dir = scratch() / "sweep_without_figures";
  fs::remove_all(dir);
  const Result r = demfem::testing::run_command((prefix / "bin/demfem").string() + " sweep-spheres " + berea() +
                                                " --dims 100 100 100 --crop 0 0 0 30 30 30 --eps 1 --rmax 100 --rmin 0 --mc-samples 1000 --out " +
                                                dir.string() + " 2>&1");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("no figures today"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("warning: the figures were not drawn"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "sweep.csv"));
  EXPECT_FALSE(fs::exists(dir / "fig05_spheres_vs_eps.png"));
}
