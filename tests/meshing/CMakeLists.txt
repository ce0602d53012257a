file(GLOB MESHING_TESTS CONFIGURE_DEPENDS test_*.cpp)
demfem_add_test(test_meshing SOURCES ${MESHING_TESTS} LIBS demfem_meshing TIFF::TIFF)
