# End-to-end tests of the demfem program: exit codes, one-line errors, files written.
file(GLOB CLI_TESTS CONFIGURE_DEPENDS test_*.cpp)
demfem_add_test(test_cli SOURCES ${CLI_TESTS} LIBS demfem_common)
add_dependencies(test_cli demfem)
