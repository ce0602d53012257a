# demfem_fem: deal.II 9.4 linear elasticity on tetrahedra with PETSc (CG + GAMG) and MPI.
# deal.II stays inside src/*.cpp; the public headers (include/demfem/fem) are plain C++.
# The deal.II translation units are split (solver, grid, output, MPI) because each takes 1-2 min
# to compile on the 2 shared cores; cli.cpp includes no deal.II header.
find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} /usr/share/cmake/deal.II)
find_package(MPI REQUIRED COMPONENTS CXX)
add_library(demfem_fem
  src/elasticity.cpp
  src/grid.cpp
  src/point_location.cpp
  src/output.cpp
  src/mpi.cpp
  src/cli.cpp
  src/case_table.cpp
)
demfem_library(demfem_fem)
# The release library libdeal.ii.so, not the debug libdeal.ii.g.so (fem-meshing.md §0). This is
# what deal_ii_setup_target(... RELEASE) does, except that its flags (-g -O2 ...) would be PUBLIC
# and override -O3 in every target linking demfem_fem; here they stay private.
include(${DEAL_II_TARGET_CONFIG})
target_include_directories(demfem_fem SYSTEM PRIVATE ${DEAL_II_INCLUDE_DIRS})
target_link_libraries(demfem_fem PUBLIC demfem_tets demfem_meshing demfem_common MPI::MPI_CXX
                                 PRIVATE deal.ii CLI11::CLI11 PkgConfig::TOMLPP fmt::fmt)
target_compile_definitions(demfem_fem PRIVATE BOOST_NO_AUTO_PTR)
demfem_warnings(demfem_fem)
