# Benchmarks: figures printed, never asserted. `bench/run.sh` builds and runs them all.
add_executable(bench_spheres bench_spheres.cpp)
target_link_libraries(bench_spheres PRIVATE demfem_meshing)
demfem_warnings(bench_spheres)
