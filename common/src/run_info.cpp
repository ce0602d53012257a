#include "demfem/common/run_info.hpp"

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "demfem/common/error.hpp"

namespace demfem {

std::string demfem_version() { return DEMFEM_VERSION; }

nlohmann::json run_info() {
  nlohmann::json info;
  info["demfem"] = demfem_version();
  info["compiler"] = std::string("g++ ") + __VERSION__;
#ifdef NDEBUG
  info["build_type"] = "Release";
#else
  info["build_type"] = "Debug";
#endif
#ifdef _OPENMP
  info["openmp_threads"] = omp_get_max_threads();
#else
  info["openmp_threads"] = 1;
#endif
  const std::time_t now = std::time(nullptr);
  char stamp[32];
  std::tm utc{};
  gmtime_r(&now, &utc);  // the reentrant form: the study writes run info from several threads at once
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", &utc);
  info["started_utc"] = stamp;
  return info;
}

void write_json(const std::string& path, const nlohmann::json& json) {
  std::ofstream out(path);
  if (!out) throw InputError(fmt::format("cannot write {}", path));
  out << json.dump(2) << "\n";
  if (!out) throw InputError(fmt::format("cannot write {}", path));
}

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("cannot open {}", path));
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(fmt::format("{} is not valid JSON: {}", path, e.what()));
  }
}

void ensure_directory(const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) throw InputError(fmt::format("cannot create directory {}: {}", path, ec.message()));
}

void check_output_file(const std::string& option, const std::string& path) {
  if (path.empty()) return;
  namespace fs = std::filesystem;
  const fs::path file(path);
  const fs::path dir = file.has_parent_path() ? file.parent_path() : fs::path(".");
  std::error_code ec;
  if (fs::is_directory(file, ec)) throw InputError(fmt::format("{} {}: is a directory", option, path));
  if (!fs::is_directory(dir, ec)) throw InputError(fmt::format("{} {}: directory {} does not exist", option, path, dir.string()));
  if (access(dir.c_str(), W_OK) != 0) throw InputError(fmt::format("{} {}: directory {} is not writable", option, path, dir.string()));
}

int cap_threads(int requested) {
#ifdef _OPENMP
  const int procs = omp_get_num_procs();
#else
  const int procs = 1;
#endif
  if (requested <= procs) return requested;
  fmt::print("note: --threads {} capped at this machine's {} processors\n", requested, procs);
  return procs;
}

double physical_memory_bytes() {
  return static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGE_SIZE));
}

double wall_seconds() {
  using clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(clock::now().time_since_epoch()).count();
}

}  // namespace demfem
