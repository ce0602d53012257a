#!/usr/bin/env bash
# Builds (incrementally) and runs the whole GoogleTest suite through ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
cd build
ctest --output-on-failure -j "${DEMFEM_JOBS:-2}" --timeout 1200
