file(GLOB VALIDATION_TESTS CONFIGURE_DEPENDS test_*.cpp)
demfem_add_test(test_validation SOURCES ${VALIDATION_TESTS} LIBS demfem_validation PkgConfig::TOMLPP)
