file(GLOB COMMON_TESTS CONFIGURE_DEPENDS test_*.cpp)
demfem_add_test(test_common SOURCES ${COMMON_TESTS} LIBS demfem_common)
