#!/usr/bin/env bash
# One device call of correctness checks for the texture / light-sampling / wide-BVH work:
# CPU-vs-CUDA agreement (every pipeline, wide BVH, hardware textures) on the seed scenes compiled
# on the box with the bundle's kiln-compile-lite plus carried textured and env-lit scenes, then
# compute-sanitizer memcheck, racecheck, initcheck and synccheck, then bench/gpu_reliability.sh
# (checkpoint/resume bit-identity on CUDA, device-memory refusal). Expects dist/kiln (bundle),
# .carry/bin/{kiln-render,test_cuda_agreement} and .carry/scenes/*.kiln. Writes under $OUT.
set -uo pipefail
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
B=dist/kiln/bin
{
    echo "date: $(date -u +%FT%TZ)"
    echo "commit: $(cat .carry/COMMIT 2>/dev/null | tr '\n' ' ')"
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
} > "$OUT/machine.txt" 2>&1
cat "$OUT/machine.txt"
AG=/tmp/agree
mkdir -p $AG
for s in cornell microfacets mats sphere DoFtest; do
    $B/kiln-compile dist/kiln/assets/seed-scenes/scenes/$s.json -o $AG/$s.kiln > /dev/null 2>> "$OUT/compile.txt" ||
        echo "compile $s failed" >> "$OUT/compile.txt"
done
cp .carry/scenes/*.kiln $AG/
ls $AG >> "$OUT/compile.txt"
KILN_GPU_SCENES=$AG timeout 300 .carry/bin/test_cuda_agreement > "$OUT/agreement.txt" 2>&1
echo "agreement exit $?" >> "$OUT/agreement.txt"
grep -E "relative|OK \]|FAILED|Failure" "$OUT/agreement.txt" | tail -80
SAN=$(command -v compute-sanitizer || ls /usr/local/cuda*/bin/compute-sanitizer 2>/dev/null | head -1)
if [ -n "$SAN" ]; then
    mkdir -p /tmp/san && cp $AG/cornell.kiln $AG/VertexColorTest.kiln $AG/glossy_env.kiln /tmp/san/
    for tool in memcheck racecheck initcheck synccheck; do
        KILN_GPU_SCENES=/tmp/san timeout 150 "$SAN" --tool $tool --error-exitcode 3 \
            .carry/bin/test_cuda_agreement --gtest_filter='CudaAgreement.*' > /tmp/$tool.txt 2>&1
        echo "$tool exit $?" >> "$OUT/sanitizer.txt"
        grep -E "ERROR SUMMARY|RACECHECK SUMMARY|Invalid|Uninitialized|hazard" /tmp/$tool.txt | head -5 >> "$OUT/sanitizer.txt"
        tail -2 /tmp/$tool.txt >> "$OUT/sanitizer.txt"
    done
else
    echo "compute-sanitizer not found" > "$OUT/sanitizer.txt"
fi
cat "$OUT/sanitizer.txt"
if [ -x bench/gpu_reliability.sh ]; then
    mkdir -p /tmp/rel && cp $AG/cornell.kiln $AG/microfacets.kiln /tmp/rel/
    BIN=.carry/bin SC=/tmp/rel OUT=/tmp/relout CYCLES=${CYCLES:-60} timeout 240 \
        bash bench/gpu_reliability.sh > "$OUT/reliability.txt" 2>&1
    echo "reliability exit $?" >> "$OUT/reliability.txt"
    tail -40 "$OUT/reliability.txt"
    (cd /tmp/relout 2>/dev/null && tar czf "$OUT/reliability.tgz" .) || true
fi
