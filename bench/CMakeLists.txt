# Benchmarks: figures printed, never asserted. `bench/run.sh` builds and runs them all.
add_executable(bench_spheres bench_spheres.cpp)
target_link_libraries(bench_spheres PRIVATE demfem_meshing)
demfem_warnings(bench_spheres)

# The DEM benchmark driver (bench/dem_peer.sh and bench/dem_bonded.sh run it).
add_executable(dem_bench dem/dem_bench.cpp)
target_link_libraries(dem_bench PRIVATE demfem_dem)
demfem_warnings(dem_bench)
