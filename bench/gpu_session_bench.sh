#!/usr/bin/env bash
# One device call of benchmarks for this session's work, all on one card:
#  1. bench/wide_bvh_bench.sh: binary vs wide BVH (octant / stored child order), DEPTH 1 and 8, on
#     the bench scenes (compiled on the box by the bundle's kiln-compile-lite), BSDF-only and NEE;
#  2. bench/nee_efficiency on CUDA: 1 / (variance x time), NEE+MIS vs BSDF-only, on the seed scenes
#     (compiled on the box) and the carried env-lit / textured-emitter scenes.
# Expects dist/kiln (bundle), .carry/bin/{kiln-render,nee_efficiency}, .carry/scenes. Writes $OUT.
set -uo pipefail
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
B=dist/kiln/bin
cp .carry/bin/kiln-render $B/kiln-render # the session's renderer (the bundle's may be older)
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader > "$OUT/machine.txt"
echo "commit: $(cat .carry/COMMIT | tr '\n' ' ')" >> "$OUT/machine.txt"
NE=/tmp/nee && mkdir -p $NE
for s in cornell sphere microfacets; do
    $B/kiln-compile dist/kiln/assets/seed-scenes/scenes/$s.json -o $NE/$s.kiln > /dev/null 2>&1
done
cp .carry/scenes/glossy_env.kiln .carry/scenes/emissive_gltf.kiln $NE/ 2>/dev/null
timeout 200 .carry/bin/nee_efficiency --backend cuda --spp ${NEE_SPP:-64} --runs ${NEE_RUNS:-4} --res 256x256 --depth 8 \
    --out "$OUT/nee_efficiency_cuda" $NE/*.kiln > "$OUT/nee.log" 2>&1
echo "nee exit $?" >> "$OUT/nee.log"
cat "$OUT"/nee_efficiency_cuda.md 2>/dev/null || tail -20 "$OUT/nee.log"
timeout 330 bash dist/kiln/bench/wide_bvh_bench.sh --bin $B --out /tmp/wide --spp ${WIDE_SPP:-32} > "$OUT/wide.log" 2>&1
echo "wide exit $?" >> "$OUT/wide.log"
cp /tmp/wide/wide_bvh.md /tmp/wide/wide_bvh.json "$OUT/" 2>/dev/null
cat "$OUT/wide_bvh.md" 2>/dev/null || tail -30 "$OUT/wide.log"
