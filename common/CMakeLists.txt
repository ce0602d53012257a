# demfem_common: errors, run metadata (versions, parameters), CSV/JSON helpers, VTK XML writers.
add_library(demfem_common
  src/error.cpp
  src/run_info.cpp
  src/vtk_writer.cpp
  src/sphere_csv.cpp
  src/bond_network.cpp
  src/case_tables.cpp
  src/data_files.cpp
)
demfem_library(demfem_common)
# OpenMP only so that run_info reports the thread count the run had (omp_get_max_threads).
target_link_libraries(demfem_common PUBLIC nlohmann_json::nlohmann_json fmt::fmt PRIVATE OpenMP::OpenMP_CXX)
target_compile_definitions(demfem_common PRIVATE DEMFEM_VERSION="${PROJECT_VERSION}")
demfem_warnings(demfem_common)
