#!/usr/bin/env bash
# The sanitizer build and the long fuzz run of issue 14:
#  1. configures build-sanitize/ with -DDEMFEM_SANITIZE=address,undefined (Release, -O3 as the shipped build)
#     and builds it (a full build: about 10 minutes on 2 cores);
#  2. runs the seeded mutation loop over every reader (tests/fuzz) with DEMFEM_FUZZ_MUTATIONS mutations per
#     format (default 20000) and prints what it refused, accepted and found;
#  3. with --suite, also runs the whole test suite in that build (ctest; several times slower than Release).
#   bench/fuzz.sh [--mutations N] [--seed S] [--suite]
# A finding is an exception other than InputError (reported with its mutation number and seed) or a
# sanitizer report (the process stops with it). Leak checking is off: MPI and PETSc keep their allocations to exit.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
mutations=20000
seed=20261218
suite=0
while [ $# -gt 0 ]; do
  case "$1" in
    --mutations) mutations="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --suite) suite=1; shift ;;
    *) echo "bench/fuzz.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
build="$root/build-sanitize"
# Before the build: gtest's test discovery runs every test binary, so it runs sanitized too.
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDEMFEM_SANITIZE=address,undefined \
  -DDEMFEM_TEST_TIMEOUT=7200
cmake --build "$build" -j "${DEMFEM_JOBS:-2}"
start=$(date +%s)
DEMFEM_FUZZ_MUTATIONS="$mutations" DEMFEM_FUZZ_SEED="$seed" "$build/tests/fuzz/test_fuzz"
echo "fuzz: $mutations mutations per format, seed $seed, $(( $(date +%s) - start )) s, address+undefined sanitizers"
if [ "$suite" = 1 ]; then
  (cd "$build" && ctest -j "${DEMFEM_JOBS:-2}" --output-on-failure)
fi
