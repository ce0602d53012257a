# demfem_tets: tetrahedral meshes (TetMesh, cleanup, quality, .msh/.vtu I/O, self-contact of the
# deformed boundary) and the CGAL Mesh_3 image mesher. CGAL is private and confined to
# src/image_mesher.cpp (a 1.5-2 min translation unit, fem-meshing.md §0); the public headers are
# plain C++.
find_package(CGAL 5.5 REQUIRED)
add_library(demfem_tets
  src/tet_mesh.cpp
  src/msh_io.cpp
  src/self_contact.cpp
  src/image_mesher.cpp
  src/tets_cli.cpp
)
demfem_library(demfem_tets)
target_link_libraries(demfem_tets PUBLIC demfem_meshing demfem_common PRIVATE CGAL::CGAL gmsh CLI11::CLI11 PkgConfig::TOMLPP fmt::fmt
                                                                           ${OpenMP_CXX_LIBRARIES})
# OpenMP for the self-contact search only: the flag on the whole target would recompile the CGAL
# unit and switch on Eigen's own OpenMP paths inside it.
set_source_files_properties(src/self_contact.cpp PROPERTIES COMPILE_OPTIONS "${OpenMP_CXX_FLAGS}")
demfem_warnings(demfem_tets)
