# Thin executables: `demfem` (one subcommand per building block) and, later, `validate`.
add_executable(demfem demfem.cpp)
target_link_libraries(demfem PRIVATE demfem_meshing demfem_dem CLI11::CLI11)
if(DEMFEM_WITH_FEM)
  target_link_libraries(demfem PRIVATE demfem_fem demfem_tets)
  target_compile_definitions(demfem PRIVATE DEMFEM_WITH_FEM=1)
endif()
demfem_warnings(demfem)
