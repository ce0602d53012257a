# demfem_dem: the bonded-particle DEM engine. Depends on demfem_common and Eigen only
# (never on deal.II or CGAL).
file(GLOB DEM_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(demfem_dem ${DEM_SOURCES})
demfem_library(demfem_dem)
target_link_libraries(demfem_dem PUBLIC demfem_common Eigen3::Eigen OpenMP::OpenMP_CXX PRIVATE CLI11::CLI11 PkgConfig::TOMLPP
                                 demfem_properties)  # `demfem dem --properties` (the command line only)
demfem_warnings(demfem_dem)

# The force pass runs the contact laws on SIMD packs (dem/src/force_pass.cpp): build the engine for the widest
# vectors of the machine it is built on, and let multiply-adds contract into FMA instructions (the packed pass
# is bound by its floating-point work; FMA makes it about 8 % faster). Results do not depend on the thread
# count or the pack width (AVX2 and AVX-512 builds give the same bits); a machine without FMA rounds the
# contracted operations differently, in the last bits.
target_compile_options(demfem_dem PRIVATE $<$<CONFIG:Release>:${DEMFEM_KERNEL_ARCH_FLAGS}> -ffp-contract=fast)
