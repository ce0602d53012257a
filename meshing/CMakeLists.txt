# demfem_meshing: voxel images (I/O, generators, solid cleaning), distance map, sphere model,
# voxelisation. No CGAL and no deal.II here, so `dem` and its tests stay light.
file(GLOB MESHING_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(demfem_meshing ${MESHING_SOURCES})
demfem_library(demfem_meshing)
target_link_libraries(demfem_meshing PUBLIC demfem_common PRIVATE CLI11::CLI11 TIFF::TIFF OpenMP::OpenMP_CXX)
demfem_warnings(demfem_meshing)

# The CGAL Mesh_3 tetrahedral mesher lives in its own target (heavy headers, long compile).
if(DEMFEM_WITH_FEM)
  add_subdirectory(tets)
endif()
