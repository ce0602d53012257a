# demfem_common: errors, run metadata (versions, parameters), the case-file reader, CSV/JSON helpers, VTK XML
# writers.
add_library(demfem_common
  src/error.cpp
  src/run_info.cpp
  src/vtk_writer.cpp
  src/vtk_reader.cpp
  src/sphere_csv.cpp
  src/bond_network.cpp
  src/case_table.cpp
  src/data_files.cpp
)
demfem_library(demfem_common)
# OpenMP only so that run_info reports the thread count the run had (omp_get_max_threads).
# toml++: the one case-file reader (case_table.hpp) hands its tables to every module.
target_link_libraries(demfem_common PUBLIC nlohmann_json::nlohmann_json fmt::fmt PkgConfig::TOMLPP PRIVATE OpenMP::OpenMP_CXX)
# The interpreter the plot scripts run under: Debian's python3, which has python3-matplotlib.
set(DEMFEM_PYTHON "/usr/bin/python3" CACHE FILEPATH "Python with matplotlib for the figures")
target_compile_definitions(demfem_common PRIVATE DEMFEM_VERSION="${PROJECT_VERSION}" DEMFEM_PYTHON="${DEMFEM_PYTHON}")
demfem_warnings(demfem_common)
