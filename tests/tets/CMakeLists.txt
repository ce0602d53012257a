file(GLOB TETS_TESTS CONFIGURE_DEPENDS test_*.cpp)
demfem_add_test(test_tets SOURCES ${TETS_TESTS} LIBS demfem_tets demfem_meshing fmt::fmt)
add_dependencies(test_tets demfem)  # test_commands.cpp runs the real binary
