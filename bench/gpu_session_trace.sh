#!/usr/bin/env bash
# One device call for the GPU trace work (issue 14), everything on one card, each step under its
# own timeout so the call fits the 10-minute limit:
#  1. compile the seed and bench scenes on the box (the bundle's kiln-compile-lite, this commit);
#  2. correctness: test_cuda_agreement (every pipeline and tree vs the CPU, the trace kernels vs the
#     CPU reference traversal) on the seed scenes and the carried textured / env-lit / rough-glass
#     scenes; compute-sanitizer memcheck of the trace kernels;
#  3. kiln-trace-bench: trace-only rays/s of every traversal on camera, diffuse and shadow rays of
#     the bench scenes (1024x1024 x 4 spp = 4.2M rays per set) and on tinybvh's speed-test layout
#     (480x320 x a 4x4 grid); triangle soups for a peer;
#  4. render_bench before (the previous commit's kiln-render, .carry/base) and after, megakernel and
#     wavefront, on the same compiled files.
# Expects dist/kiln (scripts/bundle.sh), optionally .carry/peer/{run_peer.sh,peer.tar.gz} (a tinybvh
# speed-test build, docs/bench.md), .carry/bin/{kiln-render,kiln-trace-bench,test_cuda_agreement},
# .carry/base/kiln-render, .carry/scenes/*.kiln, .carry/COMMIT. Writes $OUT (all.tgz too).
set -uo pipefail
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
B=dist/kiln/bin
C=.carry
{ date -u +%FT%TZ; nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv,noheader;
  nproc; echo "commit: $(cat $C/COMMIT | tr '\n' ' ') base: $(cat $C/base/COMMIT 2>/dev/null)"; } > "$OUT/machine.txt" 2>&1
cat "$OUT/machine.txt"
step() { # name seconds command... (LEAN=2 halves every limit)
    local name=$1 secs=$2; shift 2
    [ "${LEAN:-0}" = 2 ] && secs=$((secs / 2))
    local t0=$SECONDS
    timeout "$secs" "$@" > "$OUT/$name.txt" 2>&1
    echo "== $name exit $? in $((SECONDS - t0)) s" | tee -a "$OUT/steps.txt"
}
NEW=/tmp/newbin BASE=/tmp/basebin K=/tmp/k AG=/tmp/agree
# LEAN=1 (little device time left): the 1M and one 7M scene only, no wavefront render.
BENCH_SCENES=bunny_cornell,spheres1m,dragons7m,dragons_box7m
[ "${LEAN:-0}" = 1 ] && BENCH_SCENES=spheres1m,dragons7m
[ "${LEAN:-0}" = 2 ] && BENCH_SCENES=spheres1m # LEAN=2: also no peer, no memcheck
mkdir -p $NEW $BASE $K $AG
for d in $NEW $BASE; do ln -sf "$PWD/$B/kiln-compile" $d/kiln-compile; ln -sf "$PWD/$B/kiln-dump" $d/kiln-dump; done
cp $C/bin/kiln-render $NEW/kiln-render
cp $C/base/kiln-render $BASE/kiln-render

# 1. Scenes. Seed scenes straight from the bundle's assets; bench scenes through render_bench's
# path rewriting (one tiny render each, files kept).
t0=$SECONDS
for s in cornell microfacets mats sphere DoFtest; do
    $B/kiln-compile dist/kiln/assets/seed-scenes/scenes/$s.json -o $AG/$s.kiln > /dev/null 2>> "$OUT/compile.txt"
done
$B/kiln-compile dist/kiln/assets/seed-scenes/reference/cornell_reference.json -o $AG/cornell_reference.kiln > /dev/null 2>> "$OUT/compile.txt"
cp $C/scenes/*.kiln $AG/ 2>/dev/null
step compile_bench 100 bash dist/kiln/bench/render_bench.sh --bin $NEW --out /tmp/compile --keep-kiln --quick \
    --only $BENCH_SCENES
cp /tmp/compile/kiln/*.kiln $K/ 2>/dev/null
cp $AG/cornell_reference.kiln $K/
grep -h "compile\|==" "$OUT/compile_bench.txt" | tail -6
echo "scenes compiled in $((SECONDS - t0)) s"; ls -la $K | tee -a "$OUT/steps.txt"

# 2. Correctness.
step agreement 90 env KILN_GPU_SCENES=$AG $C/bin/test_cuda_agreement
grep -E "relative|OK \]|FAILED|Failure|SKIPPED" "$OUT/agreement.txt" | tail -80
# 3. Trace-only benchmark.
TB_FILES="$K/cornell_reference.kiln"
for n in ${BENCH_SCENES//,/ }; do TB_FILES="$TB_FILES $K/$n.kiln"; done
# shellcheck disable=SC2086
step trace_bench 120 $C/bin/kiln-trace-bench --backend cuda --res 1024x1024 --spp 4 --repeats 7 \
    --out "$OUT/trace_bench" $TB_FILES
cat "$OUT/trace_bench.md" 2>/dev/null || tail -20 "$OUT/trace_bench.txt"
step trace_bench_grid 40 $C/bin/kiln-trace-bench --backend cuda --res 480x320 --grid 4 --rays primary --peer-camera \
    --repeats 9 --out "$OUT/trace_bench_grid" $(ls $K/spheres1m.kiln $K/dragons7m.kiln 2>/dev/null)
cat "$OUT/trace_bench_grid.md" 2>/dev/null || tail -20 "$OUT/trace_bench_grid.txt"
# 4. Full renders, before and after, same files, same card.
for v in "megakernel|--pipeline megakernel" "noregen|--pipeline megakernel --extra --path-regen=off" "wavefront|--pipeline wavefront"; do
    name=${v%%|*} args=${v#*|}
    for which in base new; do
        bin=$NEW; [ $which = base ] && bin=$BASE
        [ $which = base ] && [ $name != megakernel ] && continue # before/after on the default pipeline only
        [ "${LEAN:-0}" != 0 ] && [ $name = wavefront ] && continue
        # shellcheck disable=SC2086
        step render_${which}_$name 35 bash dist/kiln/bench/render_bench.sh --bin $bin --kiln-dir $K --out /tmp/rb_${which}_$name \
            $args --only cornell_reference,$BENCH_SCENES
        cp /tmp/rb_${which}_$name/results.md "$OUT/render_${which}_$name.md" 2>/dev/null
        cp /tmp/rb_${which}_$name/results.json "$OUT/render_${which}_$name.json" 2>/dev/null
        grep "^==" "$OUT/render_${which}_$name.txt"
    done
done
# The peer on the same triangles and rays: tinybvh's own speed test (its OpenCL kernels), the
# camera kiln-trace-bench printed for spheres1m (docs/bench.md, "A public peer").
if [ -f $C/peer/run_peer.sh ] && [ "${LEAN:-0}" != 2 ]; then
    $B/kiln-dump $K/spheres1m.kiln --export-triangles /tmp/spheres1m.soup 2>> "$OUT/steps.txt"
    cam=$(grep -m1 "peer camera" "$OUT/trace_bench_grid.txt" | sed 's/^peer camera: //')
    echo "peer camera: $cam" >> "$OUT/steps.txt"
    step peer_tinybvh 60 env $cam PEER_TIMEOUT=50 bash $C/peer/run_peer.sh /tmp/spheres1m.soup
    grep -E "RESULT|camera|hit|device|FALLBACK|rror" "$OUT/peer_tinybvh.txt" | head -20
fi

# 5. Memory checking of the trace kernels and the pipelines last (it times nothing).
SAN=$(command -v compute-sanitizer || ls /usr/local/cuda*/bin/compute-sanitizer 2>/dev/null | head -1)
if [ -n "$SAN" ] && [ "${LEAN:-0}" != 2 ]; then
    mkdir -p /tmp/san && cp $AG/cornell.kiln $AG/mats.kiln /tmp/san/
    step san_memcheck_trace 30 env KILN_GPU_SCENES=/tmp/san "$SAN" --tool memcheck --error-exitcode 3 \
        $C/bin/test_cuda_agreement --gtest_filter='CudaTrace.*'
    grep -E "ERROR SUMMARY|PASSED|FAILED" "$OUT/san_memcheck_trace.txt" | tail -3
fi

(cd "$OUT" && tar czf all.tgz *.txt *.md *.json 2>/dev/null) || true
cat "$OUT/steps.txt"
