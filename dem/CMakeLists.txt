# demfem_dem: the bonded-particle DEM engine. Depends on demfem_common and Eigen only
# (never on deal.II or CGAL).
file(GLOB DEM_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(demfem_dem ${DEM_SOURCES})
target_include_directories(demfem_dem PUBLIC include)
target_link_libraries(demfem_dem PUBLIC demfem_common Eigen3::Eigen OpenMP::OpenMP_CXX PRIVATE CLI11::CLI11 PkgConfig::TOMLPP)
demfem_warnings(demfem_dem)

