#!/usr/bin/env bash
# The whole device work of one session in one call (device time is short): correctness first, then
# the benchmarks alone on the card, each step under its own timeout so the call fits the 10-minute
# limit: agreement (every pipeline, wide BVH, hardware textures), wide-vs-binary BVH, NEE efficiency,
# then memcheck, racecheck, initcheck, synccheck and checkpoint/resume + forced fault side by side.
# Results and logs under $OUT, packed into $OUT/all.tgz as well. PART=1 runs agreement + memcheck
# only, PART=2 the rest (two shorter device calls when machines are taken back mid-run), PART=lean
# NEE alone, then every check side by side, then a two-scene wide-BVH bench (~4 minutes).
set -uo pipefail
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
B=dist/kiln/bin
cp .carry/bin/kiln-render $B/kiln-render
{ date -u +%FT%TZ; nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader;
  echo "commit: $(cat .carry/COMMIT | tr '\n' ' ')"; } > "$OUT/machine.txt" 2>&1
cat "$OUT/machine.txt"
AG=/tmp/agree && mkdir -p $AG
for s in cornell microfacets mats sphere DoFtest; do
    $B/kiln-compile dist/kiln/assets/seed-scenes/scenes/$s.json -o $AG/$s.kiln > /dev/null 2>> "$OUT/compile.txt"
done
cp .carry/scenes/*.kiln $AG/
step() { # name seconds command...
    local name=$1 secs=$2; shift 2
    local t0=$SECONDS
    timeout "$secs" "$@" > "$OUT/$name.txt" 2>&1
    echo "== $name exit $? in $((SECONDS - t0)) s" | tee -a "$OUT/steps.txt"
}
SAN=$(command -v compute-sanitizer || ls /usr/local/cuda*/bin/compute-sanitizer 2>/dev/null | head -1)
mkdir -p /tmp/san && cp $AG/cornell.kiln $AG/VertexColorTest.kiln $AG/glossy_env.kiln /tmp/san/
san() { step "san_$1" "$2" env KILN_GPU_SCENES=/tmp/san "$SAN" --tool "$1" --error-exitcode 3 \
        .carry/bin/test_cuda_agreement --gtest_filter='CudaAgreement.*:CudaFurnace.*'
        grep -E "ERROR SUMMARY|RACECHECK SUMMARY|PASSED|FAILED" "$OUT/san_$1.txt" | tail -3; }
if [ "${PART:-all}" = lean ]; then # little device time: timed NEE alone, every check side by side, then wide
    step nee 35 .carry/bin/nee_efficiency --backend cuda --spp 32 --runs 3 --res 256x256 --depth 8 \
        --out "$OUT/nee_efficiency_cuda" $AG/cornell.kiln $AG/sphere.kiln $AG/microfacets.kiln $AG/glossy_env.kiln $AG/emissive_gltf.kiln
    cat "$OUT/nee_efficiency_cuda.md" 2>/dev/null
    mkdir -p /tmp/rel && cp $AG/cornell.kiln $AG/microfacets.kiln /tmp/rel/
    step agreement 150 env KILN_GPU_SCENES=$AG .carry/bin/test_cuda_agreement &
    if [ -n "$SAN" ]; then for tool in memcheck racecheck initcheck synccheck; do san $tool 150 & done; fi
    step reliability 150 env BIN=.carry/bin SC=/tmp/rel OUT=/tmp/relout CYCLES=3 SKIP_SANITIZERS=1 bash bench/gpu_reliability.sh &
    wait
    grep -E "relative|OK \]|FAILED|Failure" "$OUT/agreement.txt" | tail -60
    tail -12 "$OUT/reliability.txt"
    step wide 80 bash dist/kiln/bench/wide_bvh_bench.sh --bin $B --out /tmp/wide --spp 16 --only cornell_reference,dragons7m
    cp /tmp/wide/wide_bvh.md /tmp/wide/wide_bvh.json "$OUT/" 2>/dev/null && cat "$OUT/wide_bvh.md"
    cat "$OUT/steps.txt"
    exit 0
fi
if [ "${PART:-all}" != 2 ]; then # PART=1: agreement + memcheck only; PART=2: everything after them
step agreement 90 env KILN_GPU_SCENES=$AG .carry/bin/test_cuda_agreement
grep -E "relative|OK \]|FAILED|Failure" "$OUT/agreement.txt" | tail -90
fi
if [ "${PART:-all}" = 1 ]; then [ -n "$SAN" ] && san memcheck 60; cat "$OUT/steps.txt"; exit 0; fi
# Benchmarks alone on the card, then the sanitizers and the reliability checks side by side (they
# time nothing, and the four compute-sanitizer tools in a row would take longer than the call).
step wide 100 bash dist/kiln/bench/wide_bvh_bench.sh --bin $B --out /tmp/wide --spp 16 \
    --only cornell_reference,bunny_cornell,spheres1m,dragons7m
cp /tmp/wide/wide_bvh.md /tmp/wide/wide_bvh.json "$OUT/" 2>/dev/null && cat "$OUT/wide_bvh.md"
step nee 35 .carry/bin/nee_efficiency --backend cuda --spp 32 --runs 3 --res 256x256 --depth 8 \
    --out "$OUT/nee_efficiency_cuda" $AG/cornell.kiln $AG/sphere.kiln $AG/microfacets.kiln $AG/glossy_env.kiln $AG/emissive_gltf.kiln
cat "$OUT/nee_efficiency_cuda.md" 2>/dev/null
mkdir -p /tmp/rel && cp $AG/cornell.kiln $AG/microfacets.kiln /tmp/rel/
if [ -n "$SAN" ]; then
    for tool in memcheck racecheck initcheck synccheck; do san $tool 150 & done
fi
step reliability 120 env BIN=.carry/bin SC=/tmp/rel OUT=/tmp/relout CYCLES=5 SKIP_SANITIZERS=1 bash bench/gpu_reliability.sh &
wait
tail -15 "$OUT/reliability.txt"
(cd "$OUT" && tar czf all.tgz *.txt *.md *.json 2>/dev/null; cd /tmp/relout 2>/dev/null && tar czf "$OUT/reliability.tgz" . ) || true
cat "$OUT/steps.txt"
