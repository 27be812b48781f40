#!/usr/bin/env bash
# One device call for the GPU halves still unrun (issues 16 and 18), each part under its own limit
# so the call fits the 10-minute cap:
#  1. bench/gpu_session_instancing.sh with LEAN=1: CPU vs GPU agreement on every pipeline (seed and
#     instanced scenes), trace-only and full-render rates, instanced vs flattened dragons7m;
#  2. bench/adaptive_gpu.sh: CPU vs CUDA adaptive renders, determinism, checkpoint/resume, and the
#     render phase of adaptive_bench.py at 128x128 against a 65536-spp CUDA reference.
# Expects the pack (dist/kiln, .carry/bin, .carry/scenes, .carry/adaptive/{runtime/app/kiln-render,
# scenes}) unpacked in the repository root. Writes $OUT/{inst,adaptive}/ and one log per part.
set -uo pipefail
OUT=${OUT:-out/gpu}
mkdir -p "$OUT/inst" "$OUT/adaptive"
LEAN=1 OUT=$OUT/inst timeout "${INST_SECONDS:-390}" bash bench/gpu_session_instancing.sh > "$OUT/inst.log" 2>&1
echo "== instancing part exit $?" | tee -a "$OUT/parts.txt"
CARRY=.carry/adaptive OUT=$OUT/adaptive BENCH_ARGS="--res 128x128 --ref-spp 65536" \
    timeout "${ADAPTIVE_SECONDS:-180}" bash bench/adaptive_gpu.sh > "$OUT/adaptive.log" 2>&1
echo "== adaptive part exit $?" | tee -a "$OUT/parts.txt"
tail -40 "$OUT/inst.log"
tail -15 "$OUT/adaptive.log"
