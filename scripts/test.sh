#!/usr/bin/env bash
# Installs dependencies, builds everything with tests, and runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh --mpi # Open MPI: the MPI ranks test (Cli.MpiRanksGiveTheSingleProcessImage)
./scripts/build.sh -DKILN_BUILD_TESTS=ON
ctest --test-dir "${KILN_BUILD_DIR:-build}" --output-on-failure -j"$(nproc)"
