#!/usr/bin/env bash
# Makes .carry/trace.tgz, the one carry of bench/gpu_session_trace_lean.sh (at most 64 MiB):
# .carry/trace/{bin,base,scenes,peer,kiln,COMMIT}. Needs a CUDA build with kiln-render,
# kiln-trace-bench, test_cuda_agreement, kiln-compile-lite and kiln-dump built, the previous commit's
# kiln-render, and the peer package in .carry/trace/peer (bench/peer/tinybvh/NOTE.md).
#
#   bench/pack_trace.sh [BUILD_DIR]      (env BASE_RENDER, BASE_COMMIT, SCENES_FROM)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
BUILD=${1:-build-cuda}
BASE_RENDER=${BASE_RENDER:-.carry/base/runtime/app/kiln-render}
BASE_COMMIT=${BASE_COMMIT:-.carry/base/COMMIT}
SCENES_FROM=${SCENES_FROM:-.carry/scenes}
T=.carry/trace
rm -rf $T/bin $T/base $T/scenes $T/kiln
mkdir -p $T/bin $T/base $T/scenes
scripts/bundle.sh --build "$BUILD" --out $T/kiln
cp "$BUILD/runtime/app/kiln-render" "$BUILD/bench/trace/kiln-trace-bench" \
    "$BUILD/tests/runtime/cuda/test_cuda_agreement" $T/bin/
cp "$BASE_RENDER" $T/base/kiln-render
cp "$BASE_COMMIT" $T/base/COMMIT
# The bundle's kiln-render is this build's kiln-render: carry it once.
if cmp -s $T/kiln/bin/kiln-render $T/bin/kiln-render; then ln -sf ../../bin/kiln-render $T/kiln/bin/kiln-render; fi
# Scenes only the full compiler (OpenImageIO) makes; the seed and bench scenes are compiled on the
# box by the bundle's kiln-compile-lite at this commit.
for f in "$SCENES_FROM"/*.kiln; do
    case ${f##*/} in cornell.kiln | mats.kiln | microfacets.kiln | DoFtest.kiln | sphere.kiln | bunny_cornell.kiln) continue ;; esac
    cp "$f" $T/scenes/
done
[ -f $T/peer/run_peer.sh ] && [ -f $T/peer/peer.tar.gz ] || echo "pack_trace.sh: no peer in $T/peer (the call runs without it)"
echo "$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- runtime compiler format bench/trace tests || echo ' (uncommitted changes)')" > $T/COMMIT
tar czf .carry/trace.tgz .carry/trace
ls -la .carry/trace.tgz
size=$(stat -c %s .carry/trace.tgz)
[ "$size" -le $((64 * 1024 * 1024)) ] || { echo "pack_trace.sh: .carry/trace.tgz is over 64 MiB"; exit 1; }
