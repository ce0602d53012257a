# Shared by the DEM bench scripts (sourced): where dem_bench is built, building it, and reading its
# key=value output.

# The build directory: BUILD_DIR if set, else ./build (scripts/build.sh) when it is configured, else a
# FEM-less ./build-dem.
demfem_build_dir() {
  local root="$1" build="${BUILD_DIR:-$1/build}"
  [[ -n "${BUILD_DIR:-}" || -f "$build/CMakeCache.txt" ]] || build="$root/build-dem"
  echo "$build"
}

# demfem_build ROOT BUILD TARGET...: configures BUILD (Release, FEM off) if it is not, then builds the targets.
demfem_build() {
  local root="$1" build="$2"
  shift 2
  [[ -f "$build/CMakeCache.txt" ]] || cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DDEMFEM_WITH_FEM=OFF > /dev/null
  cmake --build "$build" --target "$@" -j 2 > /dev/null
}

# field KEY TEXT: the value of the first KEY=value in TEXT.
field() { sed -n -E "s/(^|.* )$1=([^ ]*).*/\2/p" <<< "$2" | head -1; }
