cmake_minimum_required(VERSION 3.20)
project(demfem VERSION 0.1.0 LANGUAGES CXX)

# Module switches: `dem` and the sphere model never need deal.II or CGAL, so a developer
# working on them can build without the heavy dependencies.
option(DEMFEM_WITH_FEM "Build the CGAL mesher and the deal.II FEM module" ON)
option(DEMFEM_WITH_TESTS "Build the GoogleTest suite" ON)
option(DEMFEM_NATIVE_BENCH "Tune for -march=x86-64-v2 in Release" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
if(DEMFEM_NATIVE_BENCH)
  string(APPEND CMAKE_CXX_FLAGS_RELEASE " -march=x86-64-v2")
endif()

# The two kernels bound by their vector arithmetic (the DEM force pass on SIMD packs, the LBM's gathers and
# scatters) are built for the widest vectors of the machine they are built on; -march=x86-64-v3 builds them for
# other machines. Results do not depend on the vector width.
set(DEMFEM_KERNEL_ARCH_FLAGS "-march=native" CACHE STRING "Target flags of the DEM engine and the LBM (Release)")

# Sanitizer build (issue 14): -DDEMFEM_SANITIZE=address,undefined instruments every target of the tree (not
# the Debian libraries); bench/fuzz.sh builds it in build-sanitize/ and runs the tests and the long fuzz loop.
set(DEMFEM_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined (empty: none)")
if(DEMFEM_SANITIZE)
  add_compile_options(-fsanitize=${DEMFEM_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=${DEMFEM_SANITIZE})
endif()

find_package(OpenMP REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(TIFF REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

include(GNUInstallDirs)

# demfem_library(target): a module library with its public headers in include/, exported by `cmake --install`
# in the demfem CMake package (find_package(demfem) gives demfem::<module>, see cmake/demfemConfig.cmake.in).
function(demfem_library target)
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  if(DEMFEM_SANITIZE)  # a program linking the instrumented static library needs the sanitizer runtimes
    target_link_options(${target} INTERFACE -fsanitize=${DEMFEM_SANITIZE})
  endif()
  string(REPLACE "demfem_" "" module ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${module})
  install(TARGETS ${target} EXPORT demfemTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

# Warnings for our own targets only (the third-party headers are noisy).
function(demfem_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
endfunction()

add_subdirectory(common)
add_subdirectory(meshing)
add_subdirectory(dem)
add_subdirectory(properties)
if(DEMFEM_WITH_FEM)
  add_subdirectory(fem)
endif()
add_subdirectory(validation)
add_subdirectory(study)
add_subdirectory(apps)
add_subdirectory(bench)

# The shipped files the programs read, found relative to the programs (common/data_files.hpp): installed in
# share/demfem, and mirrored in the build tree by links to the sources so a build runs in place.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/demfem)
foreach(folder scripts cases)
  file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${CMAKE_BINARY_DIR}/share/demfem/${folder} SYMBOLIC)
endforeach()
install(DIRECTORY scripts/ DESTINATION ${CMAKE_INSTALL_DATADIR}/demfem/scripts FILES_MATCHING PATTERN "*.py")
install(DIRECTORY cases/ DESTINATION ${CMAKE_INSTALL_DATADIR}/demfem/cases)
include(CMakePackageConfigHelpers)
install(EXPORT demfemTargets NAMESPACE demfem:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/demfem)
configure_package_config_file(cmake/demfemConfig.cmake.in ${CMAKE_BINARY_DIR}/demfemConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/demfem)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/demfemConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/demfemConfig.cmake ${CMAKE_BINARY_DIR}/demfemConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/demfem)

if(DEMFEM_WITH_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
