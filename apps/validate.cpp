// validate fcc|bcc|sandstone|all|list: the automatic DEM-FEM comparison (DESIGN.md §6).
// Exit status: 0 pass, 1 ran but outside tolerance, 2 bad input or usage, 3 run failed, 4 ran but not judged (the
// FEM reference did not converge within the case's budget, or a fracture case's peak in loading rate and time step).
#include <filesystem>
#include <fstream>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "demfem/common/cli_checks.hpp"
#include "demfem/common/cli_exit.hpp"
#include "demfem/common/data_files.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/fem/mpi.hpp"
#include "demfem/validation/case.hpp"
#include "pipeline.hpp"

namespace fs = std::filesystem;
using namespace demfem;

namespace {

/// A case is a name in the cases folder or a path to a .toml file.
std::string case_file(const std::string& cases_dir, const std::string& name) {
  if (fs::path(name).extension() == ".toml") return name;
  const std::string path = cases_dir + "/" + name + ".toml";
  if (!fs::exists(path))
    throw InputError(fmt::format("no case '{}' in {} (validate list shows the cases)", name, cases_dir));
  return path;
}

/// First comment line of a case file: its one-line description.
std::string description(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line.rfind("# ", 0) == 0 ? line.substr(2) : line;
}

}  // namespace

int main(int argc, char** argv) {
  fem::MpiSession mpi(argc, argv);
  return run_guarded("validate", [&]() -> int {
    CLI::App app{"validate " + demfem_version() + ": build the DEM and FEM models of a case, load both, compare them"};
    std::string which, out, cases_dir = data_directory("cases");
    validation::ValidateOptions options;
    app.add_option("CASE", which, "fcc, bcc, sandstone, bcc_fracture (a name in the cases folder), a .toml file, all, or list")
        ->required();
    app.add_option("--out", out, "output folder (default results/CASE)");
    app.add_flag("--quick", options.quick, "coarse models from the case's [quick] table (used by the tests)");
    bool sweep = false;
    app.add_flag("--sweep", sweep, "speed against accuracy: the DEM and FEM variants of the case's [sweep] -> sweep.csv, pareto.png");
    bool crops = false;
    app.add_flag("--crops", crops, "the case on seeded random cubes of its image ([crops] count, size, seed) -> crops.csv, crops.json")
        ->excludes("--sweep");
    bool stability = false;
    app.add_flag("--stability", stability,
                 "where each method fails: the DEM's time step, loading rate, damping and eps, the FEM's element quality, "
                 "degree and self-contact ([stability]) -> stability.csv, stability.json, stability.png")
        ->excludes("--sweep")
        ->excludes("--crops");
    app.add_flag("--split", options.split,
                 "also solve the FEM on the union of the DEM's spheres when the case passes (it always runs when it does not)");
    app.add_option("--set", options.overrides, "override a case value, e.g. --set spheres.eps=0.5 --set fem.degree=1");
    app.add_option("--threads", options.threads, "OpenMP threads (DEM, sphere model; at most the processors)")->check(demfem::kPositiveCount);
    app.add_option("--cases-dir", cases_dir, "folder with the case files")->capture_default_str();
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return demfem::exit_on_parse_error(app, e, "validate");
    }
    options.threads = demfem::cap_threads(options.threads);
    const std::vector<std::string> names = validation::list_cases(cases_dir);
    if (which == "list") {
      for (const std::string& name : names)
        std::cout << fmt::format("{:12} {}\n", name, description(cases_dir + "/" + name + ".toml"));
      return kExitOk;
    }
    const std::vector<std::string> todo = which == "all" ? names : std::vector<std::string>{which};
    if (which == "all" && !out.empty()) throw InputError("--out names one folder; with 'all' every case goes to results/CASE");
    int status = kExitOk;
    for (const std::string& name : todo) {
      options.case_path = case_file(cases_dir, name);
      options.out_dir = out.empty() ? "results/" + fs::path(options.case_path).stem().string() + (sweep ? "-sweep" : crops ? "-crops" : stability ? "-stability" : "") : out;
      status = std::max(status, sweep   ? validation::validate_sweep(options)
                                : crops ? validation::validate_crops(options)
                                : stability ? validation::validate_stability(options)
                                        : validation::validate_case(options));
    }
    return status;
  });
}
