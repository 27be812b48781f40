#!/usr/bin/env bash
# The shortest device call that still checks every CUDA change of a session (for a budget of a few
# minutes): CPU vs GPU agreement on every pipeline, the trace kernels against the CPU reference
# traversal and adaptive sampling against the CPU's counts (test_cuda_agreement; its CudaAdaptive
# tests read tests/data/adaptive/boxes.kiln from the repository copy), then the adaptive CPU vs CUDA checks of bench/adaptive_gpu.sh
# (per-pixel counts, determinism, checkpoint/resume; no bench phase). Each part under its own limit.
# Expects dist/kiln (scripts/bundle.sh), .carry/bin/test_cuda_agreement, .carry/scenes/*.kiln,
# .carry/adaptive/{runtime/app/kiln-render,scenes/*.kiln,COMMIT}. Writes $OUT.
set -uo pipefail
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
{ date -u +%FT%TZ; nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader;
  echo "commit: $(cat .carry/adaptive/COMMIT)"; } > "$OUT/machine.txt" 2>&1
cat "$OUT/machine.txt"
AG=/tmp/agree
mkdir -p $AG
for s in cornell microfacets mats DoFtest; do
    dist/kiln/bin/kiln-compile dist/kiln/assets/seed-scenes/scenes/$s.json -o $AG/$s.kiln > /dev/null 2>> "$OUT/compile.txt"
done
cp .carry/scenes/*.kiln $AG/ 2>/dev/null
timeout "${AGREE_SECONDS:-150}" env KILN_GPU_SCENES=$AG .carry/bin/test_cuda_agreement > "$OUT/agreement.txt" 2>&1
echo "== agreement exit $?" | tee -a "$OUT/parts.txt"
grep -E "relative|OK \]|FAILED|Failure|SKIPPED|PASSED" "$OUT/agreement.txt" | tail -40
SKIP_BENCH=1 CARRY=.carry/adaptive OUT=$OUT/adaptive timeout "${ADAPTIVE_SECONDS:-90}" \
    bash bench/adaptive_gpu.sh > "$OUT/adaptive.log" 2>&1
echo "== adaptive exit $?" | tee -a "$OUT/parts.txt"
tail -15 "$OUT/adaptive.log"
