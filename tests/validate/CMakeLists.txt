# End-to-end regression tests of `validate`: a DEM change that breaks agreement with the FEM
# breaks the build. They run the program (and the reference search's decisions from the pipeline), so they
# need the FEM build.
file(GLOB VALIDATE_TESTS CONFIGURE_DEPENDS test_*.cpp)
demfem_add_test(test_validate SOURCES ${VALIDATE_TESTS} LIBS demfem_common demfem_validate_pipeline demfem_dem demfem_fem demfem_tets)
add_dependencies(test_validate validate)
target_compile_definitions(test_validate PRIVATE VALIDATE_BINARY="$<TARGET_FILE:validate>")
# The reference search under mpirun -np 2 (its decisions are rank 0's): skipped where no MPI launcher is found.
find_program(DEMFEM_MPIEXEC NAMES mpirun mpiexec)
if(DEMFEM_MPIEXEC)
  target_compile_definitions(test_validate PRIVATE MPIEXEC="${DEMFEM_MPIEXEC}")
endif()
