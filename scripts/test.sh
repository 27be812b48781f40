#!/usr/bin/env bash
# Installs dependencies, builds everything with tests, runs every test, then the libFuzzer smoke
# (every fuzz target for KILN_FUZZ_SECONDS, default 60, in a separate clang build; docs/fuzzing.md).
# KILN_FUZZ_SECONDS=0 skips the smoke (the regression inputs still replay inside ctest).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh --mpi # Open MPI: the MPI ranks test (Cli.MpiRanksGiveTheSingleProcessImage)
./scripts/build.sh -DKILN_BUILD_TESTS=ON
ctest --test-dir "${KILN_BUILD_DIR:-build}" --output-on-failure -j"$(nproc)"
fuzz_seconds=${KILN_FUZZ_SECONDS:-60}
if [ "$fuzz_seconds" -gt 0 ]; then
    FUZZ_SEED=${FUZZ_SEED:-1} ./scripts/fuzz-smoke.sh "$fuzz_seconds"
fi
