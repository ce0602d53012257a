# demfem_validation: the validation's tables of a case file (cases/*.toml), the shared cleaned voxel solid
# and control points, the resolved case, and the DEM-FEM comparison. Light (no deal.II, no CGAL): the
# `validate` pipeline that runs every model is pipeline/.
file(GLOB VALIDATION_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(demfem_validation ${VALIDATION_SOURCES})
demfem_library(demfem_validation)
target_link_libraries(demfem_validation PUBLIC demfem_meshing demfem_properties PRIVATE PkgConfig::TOMLPP)
demfem_warnings(demfem_validation)

if(DEMFEM_WITH_FEM)
  add_subdirectory(pipeline)
endif()
