# Thin executables: `demfem` (one subcommand per building block), `demfem-fem` (its mesh and fem commands,
# the only ones that load CGAL, deal.II and PETSc; demfem hands them over by exec) and `validate`.
add_executable(demfem demfem.cpp)
target_link_libraries(demfem PRIVATE demfem_meshing demfem_dem demfem_properties demfem_study CLI11::CLI11)
demfem_warnings(demfem)

if(DEMFEM_WITH_FEM)
  # The front shows the mesh and fem commands' summaries from their headers; it links neither library.
  target_include_directories(demfem PRIVATE ${PROJECT_SOURCE_DIR}/fem/include ${PROJECT_SOURCE_DIR}/meshing/tets/include)
  target_compile_definitions(demfem PRIVATE DEMFEM_WITH_FEM=1)
  add_executable(demfem-fem demfem_fem.cpp)
  target_link_libraries(demfem-fem PRIVATE demfem_fem demfem_tets CLI11::CLI11)
  demfem_warnings(demfem-fem)
  add_dependencies(demfem demfem-fem)

  add_executable(validate validate.cpp)
  target_link_libraries(validate PRIVATE demfem_validate_pipeline demfem_fem CLI11::CLI11)
  demfem_warnings(validate)
  install(TARGETS demfem-fem validate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(TARGETS demfem RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
