# demfem_validation: case files (cases/*.toml) -> the shared cleaned voxel solid and control
# points; later the DEM-FEM comparison and the `validate` program.
file(GLOB VALIDATION_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(demfem_validation ${VALIDATION_SOURCES})
demfem_library(demfem_validation)
target_link_libraries(demfem_validation PUBLIC demfem_meshing PRIVATE PkgConfig::TOMLPP)
demfem_warnings(demfem_validation)

if(DEMFEM_WITH_FEM)
  add_subdirectory(pipeline)
endif()
