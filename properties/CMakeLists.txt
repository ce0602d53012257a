# demfem_properties: pore-space descriptors of binary images (issue 16; paper §5). Light: images only, no
# deal.II, no CGAL.
file(GLOB PROPERTIES_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(demfem_properties ${PROPERTIES_SOURCES})
demfem_library(demfem_properties)
target_link_libraries(demfem_properties PUBLIC demfem_meshing demfem_common PRIVATE CLI11::CLI11 OpenMP::OpenMP_CXX)
demfem_warnings(demfem_properties)
