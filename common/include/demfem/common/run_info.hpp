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

/// Throws InputError naming `option` unless a file can be written at path (empty: nothing to check): its
/// directory exists and is writable and the path is not a directory. Called for every output before a
/// command writes the first one, so a refused output leaves none of the others behind.
void check_output_file(const std::string& option, const std::string& path);

/// A --threads value: `requested`, or this machine's processor count when it asks for more (more OpenMP threads
/// than cores only share them), with a note on the terminal; 0 (the default) stays 0.
int cap_threads(int requested);

/// This machine's physical memory in bytes (what a run can hope to use at most).
double physical_memory_bytes();

/// Wall-clock seconds since an arbitrary fixed point (steady clock).
double wall_seconds();

}  // namespace demfem
