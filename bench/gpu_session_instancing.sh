#!/usr/bin/env bash
# One device call for instancing (issue 16), everything on one card, each step under its own
# timeout so the call fits the 10-minute limit:
#  1. compile on the box (the bundle's kiln-compile-lite): dragons7m and dragons_box7m with
#     --instancing auto and off, and the 1-billion-effective-triangle igea_field_1b (auto);
#  2. correctness: test_cuda_agreement (CPU vs GPU on every pipeline, trace kernels vs the CPU
#     reference traversal) on the seed scenes and the carried instanced scenes;
#  3. kiln-trace-bench: trace-only rays/s, instanced vs flattened on the same rays, and on 1B;
#  4. renders (render_bench.sh): first sample and Mrays/s, instanced vs flattened, and 1B;
#  5. compute-sanitizer memcheck of the trace kernels on an instanced scene.
# Expects dist/kiln (scripts/bundle.sh), .carry/bin/{kiln-render,kiln-trace-bench,test_cuda_agreement},
# .carry/scenes/*.kiln (instanced ones included), .carry/COMMIT. Writes $OUT (all.tgz too).
# LEAN=1 (little device time left): dragons7m only, no sanitizer, every limit halved.
set -uo pipefail
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
B=dist/kiln/bin
C=.carry
{ date -u +%FT%TZ; nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv,noheader;
  nproc; echo "commit: $(cat $C/COMMIT)"; } > "$OUT/machine.txt" 2>&1
cat "$OUT/machine.txt"
step() { # name seconds command...
    local name=$1 secs=$2 t0=$SECONDS
    shift 2
    [ "${LEAN:-0}" = 1 ] && secs=$((secs / 2))
    timeout "$secs" "$@" > "$OUT/$name.txt" 2>&1
    echo "== $name exit $? in $((SECONDS - t0)) s" | tee -a "$OUT/steps.txt"
}
K=/tmp/k AG=/tmp/agree BIN=/tmp/newbin
mkdir -p $K/inst $K/flat $AG $BIN
ln -sf "$PWD/$B/kiln-compile" $BIN/kiln-compile
ln -sf "$PWD/$B/kiln-dump" $BIN/kiln-dump
cp $C/bin/kiln-render $BIN/kiln-render

# 1. Scenes: the bench JSONs name the meshes relative to the repository; point them at the bundle.
assets=$PWD/dist/kiln/assets
compile() { # json out args...
    local json=$1 out=$2
    shift 2
    sed "s#\.\./\.\./\.\./shared/assets#$assets#g" "$json" > /tmp/scene.json
    /usr/bin/time -f "%e s %M KiB" $B/kiln-compile /tmp/scene.json -o "$out" "$@" 2>&1 | tail -2
    ls -la "$out"
}
SCENES="dragons7m dragons_box7m"
[ "${LEAN:-0}" = 1 ] && SCENES=dragons7m
for s in $SCENES; do
    step compile_${s}_inst 60 compile scenes/bench/$s.json $K/inst/$s.kiln --instancing auto
    step compile_${s}_flat 90 compile scenes/bench/$s.json $K/flat/$s.kiln --instancing off
done
step compile_igea_field_1b 120 compile $C/scenes/igea_field_1b.json $K/inst/igea_field_1b.kiln --instancing auto
tail -n 3 "$OUT"/compile_*.txt
for s in cornell microfacets mats; do
    $B/kiln-compile dist/kiln/assets/seed-scenes/scenes/$s.json -o $AG/$s.kiln > /dev/null 2>> "$OUT/compile.txt"
done
cp $C/scenes/*.kiln $AG/ 2>/dev/null

# 2. Correctness.
step agreement 200 env KILN_GPU_SCENES=$AG $C/bin/test_cuda_agreement
grep -E "relative|OK \]|FAILED|Failure|SKIPPED" "$OUT/agreement.txt" | tail -60

# 3. Trace-only: the same rays through the instanced and the flattened file.
for s in $SCENES; do
    step trace_${s} 90 $C/bin/kiln-trace-bench --backend cuda --res 1024x1024 --spp 4 --repeats 5 \
        --out "$OUT/trace_$s" $K/flat/$s.kiln $K/inst/$s.kiln
    cat "$OUT/trace_$s.md" 2>/dev/null || tail -20 "$OUT/trace_$s.txt"
done
step trace_igea_field_1b 90 $C/bin/kiln-trace-bench --backend cuda --res 1024x1024 --spp 4 --repeats 5 \
    --out "$OUT/trace_1b" $K/inst/igea_field_1b.kiln
cat "$OUT/trace_1b.md" 2>/dev/null || tail -20 "$OUT/trace_1b.txt"

# 4. Full renders: first sample, Mrays/s, device memory.
for v in inst flat; do
    step render_$v 60 bash dist/kiln/bench/render_bench.sh --bin $BIN --kiln-dir $K/$v --out /tmp/rb_$v \
        --only ${SCENES// /,}
    cp /tmp/rb_$v/results.md "$OUT/render_$v.md" 2>/dev/null
    grep "^==" "$OUT/render_$v.txt"
done
printf 'igea_field_1b @S/igea_field_1b.json 1280x720 -\n' > /tmp/scenes_1b.txt
step render_1b 90 bash dist/kiln/bench/render_bench.sh --bin $BIN --kiln-dir $K/inst --out /tmp/rb_1b \
    --scenes /tmp/scenes_1b.txt
cp /tmp/rb_1b/results.md "$OUT/render_1b.md" 2>/dev/null
grep "^==" "$OUT/render_1b.txt"

# 5. Memory checking of the trace kernels on instanced scenes (it times nothing).
SAN=$(command -v compute-sanitizer || ls /usr/local/cuda*/bin/compute-sanitizer 2>/dev/null | head -1)
if [ -n "$SAN" ] && [ "${LEAN:-0}" != 1 ]; then
    mkdir -p /tmp/san && cp $C/scenes/instanced*.kiln /tmp/san/ 2>/dev/null
    step san_memcheck_trace 45 env KILN_GPU_SCENES=/tmp/san "$SAN" --tool memcheck --error-exitcode 3 \
        $C/bin/test_cuda_agreement --gtest_filter='CudaTrace.*'
    grep -E "ERROR SUMMARY|PASSED|FAILED" "$OUT/san_memcheck_trace.txt" | tail -3
fi

(cd "$OUT" && tar czf all.tgz *.txt *.md *.json 2>/dev/null) || true
cat "$OUT/steps.txt"
