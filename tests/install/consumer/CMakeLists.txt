# A user's own program against an installed demfem (tests/install/check_install.cmake builds it).
cmake_minimum_required(VERSION 3.20)
project(demfem_consumer LANGUAGES CXX)
find_package(demfem 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE demfem::meshing demfem::dem)
