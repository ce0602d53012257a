# FEM tests. test_fem has its own main (MPI + PETSc must be initialised once per process).
demfem_add_test(test_fem SOURCES test_fem.cpp LIBS demfem_fem demfem_tets demfem_meshing)

# 1 rank against 2 ranks (issue 4): the probe solves the same problem under mpirun -np 1 and
# -np 2 and writes its results; the compare step checks they agree to the solver tolerance.
find_program(DEMFEM_MPIEXEC NAMES mpirun mpiexec)
add_executable(fem_parallel_probe fem_parallel_probe.cpp)
target_link_libraries(fem_parallel_probe PRIVATE demfem_fem demfem_tets demfem_meshing)
demfem_warnings(fem_parallel_probe)
if(DEMFEM_MPIEXEC)
  set(probe_dir "${CMAKE_CURRENT_BINARY_DIR}/parallel_probe")
  foreach(np 1 2)
    add_test(NAME fem_parallel_np${np}
             COMMAND ${DEMFEM_MPIEXEC} --allow-run-as-root -np ${np} $<TARGET_FILE:fem_parallel_probe> solve "${probe_dir}/np${np}.json")
    set_tests_properties(fem_parallel_np${np} PROPERTIES FIXTURES_SETUP fem_parallel TIMEOUT 300
                         ENVIRONMENT "OMP_NUM_THREADS=1")
  endforeach()
  add_test(NAME fem_parallel_agree
           COMMAND fem_parallel_probe compare "${probe_dir}/np1.json" "${probe_dir}/np2.json")
  set_tests_properties(fem_parallel_agree PROPERTIES FIXTURES_REQUIRED fem_parallel)
endif()
