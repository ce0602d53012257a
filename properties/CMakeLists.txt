# demfem_properties: pore-space descriptors of binary images (issue 16; paper §5). Light: images only, no
# deal.II, no CGAL.
file(GLOB PROPERTIES_SOURCES CONFIGURE_DEPENDS src/*.cpp)
add_library(demfem_properties ${PROPERTIES_SOURCES})
demfem_library(demfem_properties)
target_link_libraries(demfem_properties PUBLIC demfem_meshing demfem_common PRIVATE CLI11::CLI11 OpenMP::OpenMP_CXX)
demfem_warnings(demfem_properties)
# The LBM sweeps gather and scatter populations through the link list: built for the machine's vectors
# (DEMFEM_KERNEL_ARCH_FLAGS, top-level CMakeLists.txt); every cell's arithmetic is the same in the vector body and
# the remainder, so the result does not depend on the vector width or the thread count.
set_source_files_properties(src/lbm.cpp PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:Release>:${DEMFEM_KERNEL_ARCH_FLAGS}>")
