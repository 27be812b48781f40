#!/usr/bin/env bash
# One device call: CPU-vs-CUDA agreement, compute-sanitizer memcheck, and render timings of the
# bench scenes on both backends. Expects the binaries in .carry/bin and compiled scenes in
# .carry/scenes (built on the development machine); writes everything under $OUT.
set -uo pipefail
BIN=.carry/bin
SC=.carry/scenes
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
{
    echo "date: $(date -u +%FT%TZ)"
    echo "commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
    nproc
} > "$OUT/machine.txt" 2>&1
cat "$OUT/machine.txt"
KILN_GPU_SCENES=$SC $BIN/test_cuda_agreement 2>&1 | tee "$OUT/agreement.txt"
SAN=$(command -v compute-sanitizer || ls /usr/local/cuda*/bin/compute-sanitizer 2>/dev/null | head -1)
if [ -n "$SAN" ]; then
    mkdir -p /tmp/san && cp $SC/cornell_reference.kiln $SC/microfacets.kiln /tmp/san/
    KILN_GPU_SCENES=/tmp/san "$SAN" --tool memcheck --error-exitcode 3 $BIN/test_cuda_agreement > "$OUT/memcheck.txt" 2>&1
    echo "memcheck exit $?" | tee -a "$OUT/memcheck.txt"
else
    echo "compute-sanitizer not found" | tee "$OUT/memcheck.txt"
fi
for s in cornell_reference kiln_cornell cornell bunny_cornell mats microfacets; do
    for b in cuda cpu; do
        spp=256; [ $b = cpu ] && spp=8
        echo "== $s $b $spp spp" >> "$OUT/timings.txt"
        img=/tmp/${s}_$b.png
        case "$s-$b" in kiln_cornell-cuda|bunny_cornell-cuda) img="$OUT/${s}_$b.png" ;; esac
        $BIN/kiln-render $SC/$s.kiln --backend $b --spp $spp --quiet --stats -o "$img" >> "$OUT/timings.txt" 2>&1
    done
done
grep -E "^==|rays/s|render  |first sample|upload|cuda context|device  " "$OUT/timings.txt"
