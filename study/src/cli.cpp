#include "demfem/study/cli.hpp"

#include <unistd.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "demfem/common/cli_checks.hpp"
#include "demfem/common/data_files.hpp"
#include "demfem/common/error.hpp"
#include "demfem/study/study.hpp"
#include "demfem/validation/resolved_case.hpp"

namespace demfem::study {
namespace fs = std::filesystem;
namespace {

struct StudyArgs {
  std::string study, out, shard;
  std::vector<std::string> overrides;
  bool quick = false, quiet = false;
  int jobs = 0;
};

struct MpiPlace {
  int rank = 0, size = 1, local_size = 1;
  std::string source;
};

/// Where this process stands when an MPI launcher started it: Open MPI's and the PMI/PMIx variables (MPICH,
/// Slurm's srun).
std::optional<MpiPlace> mpi_place() {
  const auto number = [](const char* name) -> std::optional<int> {
    const char* value = std::getenv(name);
    if (!value || !*value) return std::nullopt;
    char* end = nullptr;
    const long v = std::strtol(value, &end, 10);
    if (*end != '\0' || v < 0 || v > 1 << 24) throw InputError(fmt::format("the launcher's {}={} is not a rank or a size", name, value));
    return int(v);
  };
  for (const auto& [rank, size, local] : {std::array<const char*, 3>{"OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE", "OMPI_COMM_WORLD_LOCAL_SIZE"},
                                          std::array<const char*, 3>{"PMIX_RANK", "PMIX_SIZE", "PMIX_LOCAL_SIZE"},
                                          std::array<const char*, 3>{"PMI_RANK", "PMI_SIZE", "MPI_LOCALNRANKS"}}) {
    const std::optional<int> r = number(rank), n = number(size);
    if (!r || !n) continue;
    if (*n < 1 || *r >= *n) throw InputError(fmt::format("the launcher says rank {} of {} ({}, {})", *r, *n, rank, size));
    return MpiPlace{*r, *n, number(local).value_or(1), rank};
  }
  return std::nullopt;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

/// A study is a name in the shipped studies folder or a path to a .toml file.
std::string study_file(const std::string& name) {
  if (fs::path(name).extension() == ".toml") return name;
  const std::string path = data_directory("cases") + "/studies/" + name + ".toml";
  if (!fs::exists(path)) throw InputError(fmt::format("no study '{}' in {}/studies (demfem study list shows them)", name, data_directory("cases")));
  return path;
}

int run(const StudyArgs& a) {
  if (a.study == "list") {
    const fs::path folder = fs::path(data_directory("cases")) / "studies";
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(folder))
      if (entry.path().extension() == ".toml") names.push_back(entry.path().string());
    std::sort(names.begin(), names.end());
    for (const std::string& path : names) {
      std::ifstream in(path);
      std::string line;
      std::getline(in, line);
      std::cout << fmt::format("{:16} {}\n", fs::path(path).stem().string(), line.rfind("# ", 0) == 0 ? line.substr(2) : line);
    }
    return kExitOk;
  }
  if (a.out.empty()) throw InputError("--out is required (the study's folder; a rerun into it resumes)");
  RunOptions options;
  options.out = a.out;
  options.jobs = a.jobs;
  if (const int cores = int(std::thread::hardware_concurrency()); cores > 0 && a.jobs > cores) {
    std::cout << fmt::format("note: --jobs {} capped at this machine's {} processors (a sample runs on one core)\n", a.jobs, cores);
    options.jobs = cores;
  }
  options.progress = !a.quiet;
  if (!a.shard.empty()) {
    if (std::sscanf(a.shard.c_str(), "%d/%d", &options.shard, &options.shards) != 2 || options.shard < 1 || options.shards < 1 ||
        options.shard > options.shards)
      throw InputError(fmt::format("--shard {}: give K/N with 1 <= K <= N", a.shard));
  } else if (const std::optional<MpiPlace> mpi = mpi_place()) {
    // `mpirun -np N demfem study ...`: rank R runs shard R + 1 of N, with the cores of its node shared among the
    // node's ranks (the launcher's environment says where it stands; the front links no MPI).
    options.shard = mpi->rank + 1;
    options.shards = mpi->size;
    if (a.jobs == 0) options.jobs = std::max(1, int(std::thread::hardware_concurrency()) / std::max(1, mpi->local_size));
    if (!a.quiet)
      std::cout << fmt::format("study: MPI rank {} of {} ({}): shard {}/{}, {} sample(s) at a time\n", mpi->rank, mpi->size, mpi->source,
                               options.shard, options.shards, options.jobs)
                << std::flush;
  }
  // Resolved ([quick], --set, absolute paths) and read before the output folder is touched: a bad study leaves
  // nothing behind.
  const fs::path scratch = fs::temp_directory_path() / fmt::format("demfem_study_{}.toml", ::getpid());
  validation::write_resolved_case(study_file(a.study), a.quick, a.overrides, scratch.string());
  StudySpec spec;
  try {
    spec = read_study(scratch.string());
  } catch (const InputError& e) {
    fs::remove(scratch);
    throw InputError(validation::in_users_terms(e.what(), scratch.string(), study_file(a.study), a.quick, !a.overrides.empty()));
  } catch (...) {
    fs::remove(scratch);
    throw;
  }
  const fs::path resolved = fs::path(a.out) / "study.resolved.toml";
  if (fs::exists(resolved) && read_text(resolved) != read_text(scratch)) {
    fs::remove(scratch);
    throw InputError(fmt::format("{} holds another study's samples ({} differs from this run's): give another --out", a.out,
                                 resolved.string()));
  }
  fs::create_directories(a.out);
  // Renamed into place, not copied over: another rank or shard may be reading it this moment.
  const fs::path partial = resolved.string() + fmt::format(".{}.partial", ::getpid());
  fs::copy_file(scratch, partial, fs::copy_options::overwrite_existing);
  fs::rename(partial, resolved);
  fs::remove(scratch);
  spec.source = resolved.string();
  const StudyProgress progress = run_study(spec, options);
  const int total = progress.total;
  if (!a.quiet)
    std::cout << fmt::format("study {}: {} of {} samples complete{}{} -> {}/study.csv, study.json, figures/\n", spec.name,
                             total - progress.missing - progress.failed, total,
                             progress.failed ? fmt::format(", {} failed", progress.failed) : "",
                             progress.missing ? fmt::format(", {} not yet run (other shards)", progress.missing) : "", a.out);
  if (!progress.failed_here.empty()) {
    // The study went on; the samples that failed say why in their result.json.
    std::cerr << fmt::format("demfem study: sample(s) {} failed: see {}/samples/ID/result.json\n", fmt::join(progress.failed_here, ", "), a.out);
    return kExitRunFailed;
  }
  return kExitOk;
}

}  // namespace

void add_commands(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<StudyArgs>();
  CLI::App* cmd = app.add_subcommand("study", "the strain study of paper §5: seeded subvolumes of rocks, DEM-compressed, every state "
                                              "voxelised and measured -> study.csv, study.json, figures/ (issue 17)");
  cmd->add_option("study", args->study, "a study name (demfem study list), a .toml file, or list")->required();
  cmd->add_option("--out", args->out, "the study's folder; a rerun into it skips the samples it holds");
  cmd->add_flag("--quick", args->quick, "apply the study's [quick] table (a few small subvolumes; used by the tests)");
  cmd->add_option("--set", args->overrides, "override a study value, e.g. --set subvolumes.count=20")->allow_extra_args(false);
  cmd->add_option("--shard", args->shard, "run every N-th sample from the K-th (K/N, e.g. a Slurm array's index; under mpirun "
                                          "each rank takes its own); every run aggregates what all shards completed in --out");
  cmd->add_option("--jobs", args->jobs, "samples at a time, one core each (default: the processors)")->check(kPositiveCount);
  cmd->add_flag("--quiet", args->quiet, "no progress on the terminal");
  cmd->callback([args, &exit_code] { exit_code = run(*args); });
}

}  // namespace demfem::study
