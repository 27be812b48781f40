#!/usr/bin/env bash
# The shortest device call that still checks every CUDA change of a session (for a budget of a few
# minutes): CPU vs GPU agreement on every pipeline, the trace kernels against the CPU reference
# traversal and adaptive sampling against the CPU's counts (test_cuda_agreement; its CudaAdaptive
# tests read tests/data/adaptive/boxes.kiln from the repository copy), then the adaptive CPU vs CUDA checks of bench/adaptive_gpu.sh
# (per-pixel counts, determinism, checkpoint/resume; no bench phase). Each part under its own limit.
# Expects dist/kiln (scripts/bundle.sh), .carry/bin/test_cuda_agreement, .carry/scenes/*.kiln,
# .carry/adaptive/{runtime/app/kiln-render,scenes/*.kiln,COMMIT}. Writes $OUT.
# BENCH_SECONDS set: then the render phase of bench/adaptive_bench.py on CUDA (bench/adaptive_gpu.sh's
# part 4, under that limit; the five bench scenes in .carry/adaptive/scenes), and the check outputs
# packed into $OUT/checks.tgz so that what comes back stays within the device's 8 files;
# BASELINE_ARGS (and BASELINE_SECONDS): the same bench with these kiln-render options too.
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
if [ -n "${BENCH_SECONDS:-}" ]; then
    SKIP_CHECKS=1 CARRY=.carry/adaptive OUT=$OUT/bench BENCH_SECONDS=$BENCH_SECONDS BASELINE_ARGS="${BASELINE_ARGS:-}" BASELINE_CARRY="${BASELINE_CARRY:-}" \
        BENCH_ARGS="${BENCH_ARGS:---res 128x128 --ref-spp 65536 --goals mean,pixel}" bash bench/adaptive_gpu.sh > "$OUT/bench.log" 2>&1
    echo "== bench exit $?" | tee -a "$OUT/parts.txt"
    tail -25 "$OUT/bench.log"
    (cd "$OUT" && tar czf checks.tgz machine.txt compile.txt agreement.txt adaptive.log bench.log adaptive \
        && rm -rf machine.txt compile.txt agreement.txt adaptive.log bench.log adaptive)
fi
