# Pore-space descriptors against exact values on small images and against direct reference algorithms.
demfem_add_test(test_properties SOURCES test_descriptors.cpp test_permeability.cpp test_voxelize.cpp LIBS demfem_properties OpenMP::OpenMP_CXX)
add_dependencies(test_properties demfem)  # the command test runs the demfem executable
