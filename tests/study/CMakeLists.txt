# The strain study end to end (issue 17): the quick study through the demfem executable.
demfem_add_test(test_study SOURCES test_study.cpp LIBS demfem_study demfem_common)
add_dependencies(test_study demfem)
