#!/usr/bin/env bash
# One device call: CPU-vs-CUDA agreement for every pipeline variant, the GPU furnace,
# compute-sanitizer memcheck and racecheck, and render timings of the carried scenes for each
# pipeline. Expects the binaries in .carry/bin and compiled scenes in .carry/scenes (built on the
# development machine); writes everything under $OUT.
set -uo pipefail
BIN=.carry/bin
SC=.carry/scenes
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
{
    echo "date: $(date -u +%FT%TZ)"
    echo "commit: $(cat .carry/COMMIT 2>/dev/null || echo unknown)"
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
    echo "host cores: $(nproc)"
} > "$OUT/machine.txt" 2>&1
cat "$OUT/machine.txt"
KILN_GPU_SCENES=$SC $BIN/test_cuda_agreement 2>&1 | tee "$OUT/agreement.txt" | grep -E "OK|FAIL|PASS|Failure" 
SAN=$(command -v compute-sanitizer || ls /usr/local/cuda*/bin/compute-sanitizer 2>/dev/null | head -1)
if [ -n "$SAN" ]; then
    mkdir -p /tmp/san && cp $SC/cornell_reference.kiln $SC/microfacets.kiln /tmp/san/
    for tool in memcheck racecheck; do
        KILN_GPU_SCENES=/tmp/san timeout 240 "$SAN" --tool $tool --error-exitcode 3 $BIN/test_cuda_agreement > /tmp/$tool.txt 2>&1
        echo "$tool exit $?" >> "$OUT/sanitizer.txt"
        tail -4 /tmp/$tool.txt >> "$OUT/sanitizer.txt"
    done
else
    echo "compute-sanitizer not found" > "$OUT/sanitizer.txt"
fi
cat "$OUT/sanitizer.txt"
[ "${GPU_CHECK_TIMINGS:-1}" = 0 ] && exit 0
run() { # scene label args...
    local s=$1 label=$2
    shift 2
    echo "== $s $label" >> "$OUT/timings.txt"
    $BIN/kiln-render $SC/$s.kiln --quiet --stats -o /tmp/${s}_$label.png "$@" >> "$OUT/timings.txt" 2>&1
}
for s in cornell_reference kiln_cornell cornell bunny_cornell microfacets; do
    run $s megakernel --backend cuda --spp 256 --pipeline megakernel
    run $s wavefront --backend cuda --spp 256 --pipeline wavefront
    run $s wavefront_sort --backend cuda --spp 256 --pipeline wavefront --sort on
    run $s wavefront_nocompact --backend cuda --spp 256 --pipeline wavefront --compact off
    run $s cpu --backend cpu --spp 8
done
cp /tmp/bunny_cornell_wavefront.png /tmp/cornell_wavefront.png "$OUT/" 2>/dev/null
grep -E "^==|rays/s|render  |stage ms|device buffers" "$OUT/timings.txt"
