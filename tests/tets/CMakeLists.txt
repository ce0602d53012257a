file(GLOB TETS_TESTS CONFIGURE_DEPENDS test_*.cpp)
# The self-contact tests need no demfem binary, so they are their own executable and build
# without the whole program.
list(REMOVE_ITEM TETS_TESTS ${CMAKE_CURRENT_SOURCE_DIR}/test_self_contact.cpp)
demfem_add_test(test_tets SOURCES ${TETS_TESTS} LIBS demfem_tets demfem_meshing fmt::fmt)
add_dependencies(test_tets demfem)  # test_commands.cpp runs the real binary
demfem_add_test(test_self_contact SOURCES test_self_contact.cpp LIBS demfem_tets demfem_meshing OpenMP::OpenMP_CXX)
