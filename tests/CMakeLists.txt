# GoogleTest suites, one folder per module. Test data that is too big to ship is optional:
# tests that use ../shared/data/rocks skip (GTEST_SKIP) when it is absent.
include(GoogleTest)
set(DEMFEM_ROCKS_DIR "${PROJECT_SOURCE_DIR}/../shared/data/rocks" CACHE PATH "Optional folder with the 200^3 rock volumes")
set(DEMFEM_CASES_DIR "${PROJECT_SOURCE_DIR}/cases")
# Per-test limit in seconds; the sanitizer build (bench/fuzz.sh) runs 5-10x slower and raises it.
set(DEMFEM_TEST_TIMEOUT 900 CACHE STRING "ctest timeout of each test [s]")

# demfem_add_test(name sources... LIBS libs...): one GoogleTest executable registered with ctest.
function(demfem_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR})
  target_compile_definitions(${name} PRIVATE DEMFEM_ROCKS_DIR="${DEMFEM_ROCKS_DIR}" DEMFEM_CASES_DIR="${DEMFEM_CASES_DIR}"
                                             DEMFEM_BINARY="$<TARGET_FILE:demfem>")
  demfem_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${DEMFEM_TEST_TIMEOUT})
endfunction()

foreach(module common meshing dem properties validation study cli fuzz install)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt")
    add_subdirectory(${module})
  endif()
endforeach()
if(DEMFEM_WITH_FEM)
  foreach(module tets fem validate)
    if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt")
      add_subdirectory(${module})
    endif()
  endforeach()
endif()
