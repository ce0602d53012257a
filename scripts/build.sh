#!/usr/bin/env bash
# Configures and builds demfem in Release into build/ (incremental; 2 parallel jobs by default).
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS="${DEMFEM_JOBS:-2}"
GENERATOR=()
command -v ninja >/dev/null && GENERATOR=(-G Ninja)
if [ ! -f build/CMakeCache.txt ]; then
  cmake -S . -B build "${GENERATOR[@]}" -DCMAKE_BUILD_TYPE=Release "$@"
elif [ $# -gt 0 ]; then
  cmake -S . -B build "$@"
fi
cmake --build build -j "$JOBS"
