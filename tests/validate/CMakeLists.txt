# End-to-end regression tests of `validate`: a DEM change that breaks agreement with the FEM
# breaks the build. They run the program (and the reference search's decisions from the pipeline), so they
# need the FEM build.
file(GLOB VALIDATE_TESTS CONFIGURE_DEPENDS test_*.cpp)
demfem_add_test(test_validate SOURCES ${VALIDATE_TESTS} LIBS demfem_common demfem_validate_pipeline demfem_dem demfem_fem demfem_tets)
add_dependencies(test_validate validate)
target_compile_definitions(test_validate PRIVATE VALIDATE_BINARY="$<TARGET_FILE:validate>")
