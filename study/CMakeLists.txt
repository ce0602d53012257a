# demfem_study: the strain study of paper §5 (issue 17): seeded subvolumes of rocks, each an auto sphere model
# compressed by the DEM, its states voxelised and measured. Light (no deal.II, no CGAL): `demfem study`.
file(GLOB STUDY_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(demfem_study ${STUDY_SOURCES})
demfem_library(demfem_study)
target_link_libraries(demfem_study PUBLIC demfem_dem demfem_properties demfem_meshing demfem_common
                                   PRIVATE demfem_validation CLI11::CLI11 PkgConfig::TOMLPP OpenMP::OpenMP_CXX)
demfem_warnings(demfem_study)
