#pragma once
// What every run writes about itself: program versions, build, threads, time stamp.
#include <string>

#include <nlohmann/json.hpp>

namespace demfem {

/// demfem version string (CMake project version).
std::string demfem_version();

/// {"demfem", "compiler", "build_type", "openmp_threads", "started_utc"}; modules that link
/// deal.II, CGAL or PETSc add their own version fields to the returned object.
nlohmann::json run_info();

/// Writes json to path with two-space indentation; throws InputError if the file cannot be written.
void write_json(const std::string& path, const nlohmann::json& json);

/// Reads a JSON file; throws InputError naming the file on a missing file or a parse error.
nlohmann::json read_json(const std::string& path);

/// Creates the directory (and parents) if needed; throws InputError if that fails.
void ensure_directory(const std::string& path);

/// Wall-clock seconds since an arbitrary fixed point (steady clock).
double wall_seconds();

}  // namespace demfem
