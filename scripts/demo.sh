#!/usr/bin/env bash
# The main job: install dependencies, build, compile scenes/cornell.json and render it
# (on the GPU when one is present and the CUDA backend is built, else on the CPU).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build.sh -DKILN_BUILD_TESTS=OFF
mkdir -p out
./build/compiler/kiln-compile scenes/cornell.json -o out/cornell.kiln -v
./build/tools/kiln-dump out/cornell.kiln
./build/runtime/app/kiln-render out/cornell.kiln --backend auto -o out/cornell.png --stats "$@"
echo "image: $(pwd)/out/cornell.png"
