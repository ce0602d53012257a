# DEM engine tests: closed-form two-sphere checks, dynamics, the peer scene, the compression driver.
file(GLOB DEM_TESTS CONFIGURE_DEPENDS test_*.cpp)
# demfem_meshing: the solid-neck tests cut their sphere models and networks from voxel blocks.
demfem_add_test(test_dem SOURCES ${DEM_TESTS} LIBS demfem_dem demfem_meshing)
add_dependencies(test_dem demfem)  # the command-line tests run the demfem executable
