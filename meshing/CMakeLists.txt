# demfem_meshing: voxel images (I/O, generators, solid cleaning), distance map, sphere model,
# voxelisation. No CGAL and no deal.II here, so `dem` and its tests stay light.
file(GLOB MESHING_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(demfem_meshing ${MESHING_SOURCES})
target_include_directories(demfem_meshing PUBLIC include)
target_link_libraries(demfem_meshing PUBLIC demfem_common PRIVATE CLI11::CLI11 TIFF::TIFF OpenMP::OpenMP_CXX)
target_compile_definitions(demfem_meshing PRIVATE DEMFEM_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts")
demfem_warnings(demfem_meshing)

# The CGAL Mesh_3 tetrahedral mesher lives in its own target (heavy headers, long compile).
if(DEMFEM_WITH_FEM)
  add_subdirectory(tets)
endif()
