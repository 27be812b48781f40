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
# Environment (bench/gpu_session_trace_lean.sh sets them): CARRY (default .carry) and DIST (default
# dist/kiln) say where those files are; BENCH_SCENES (comma list), PEER_SCENES (default spheres1m),
# RENDERS (megakernel,noregen,wavefront; 'none' for no renders) override the LEAN choices; DEADLINE
# (seconds from the start) shortens or skips every step that would end past it.
set -uo pipefail
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
C=${CARRY:-.carry}
DIST=${DIST:-dist/kiln}
B=$DIST/bin
{ date -u +%FT%TZ; nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv,noheader;
  nproc; echo "commit: $(cat $C/COMMIT | tr '\n' ' ') base: $(cat $C/base/COMMIT 2>/dev/null)"; } > "$OUT/machine.txt" 2>&1
cat "$OUT/machine.txt"
step() { # name seconds command... (LEAN=2 halves every limit; DEADLINE caps it)
    local name=$1 secs=$2; shift 2
    [ "${LEAN:-0}" = 2 ] && secs=$((secs / 2))
    if [ -n "${DEADLINE:-}" ]; then
        local left=$((DEADLINE - SECONDS))
        if [ $left -lt 10 ]; then echo "== $name skipped: deadline" | tee -a "$OUT/steps.txt"; return; fi
        [ $secs -gt $left ] && secs=$left
    fi
    local t0=$SECONDS
    timeout "$secs" "$@" > "$OUT/$name.txt" 2>&1
    echo "== $name exit $? in $((SECONDS - t0)) s" | tee -a "$OUT/steps.txt"
}
NEW=/tmp/newbin BASE=/tmp/basebin K=/tmp/k AG=/tmp/agree
# LEAN=1 (little device time left): the 1M and one 7M scene only, no wavefront render.
DEFAULT_SCENES=bunny_cornell,spheres1m,dragons7m,dragons_box7m
[ "${LEAN:-0}" = 1 ] && DEFAULT_SCENES=spheres1m,dragons7m
[ "${LEAN:-0}" = 2 ] && DEFAULT_SCENES=spheres1m # LEAN=2: also no peer, no memcheck
BENCH_SCENES=${BENCH_SCENES:-$DEFAULT_SCENES}
PEER_SCENES=${PEER_SCENES:-spheres1m}
RENDERS=${RENDERS:-megakernel,noregen,wavefront}
[ "${LEAN:-0}" != 0 ] && RENDERS=${RENDERS//wavefront/}
mkdir -p $NEW $BASE $K $AG
for d in $NEW $BASE; do ln -sf "$PWD/$B/kiln-compile" $d/kiln-compile; ln -sf "$PWD/$B/kiln-dump" $d/kiln-dump; done
cp $C/bin/kiln-render $NEW/kiln-render
cp $C/base/kiln-render $BASE/kiln-render

# 1. Scenes. Seed scenes straight from the bundle's assets; bench scenes through render_bench's
# path rewriting (one tiny render each, files kept).
t0=$SECONDS
for s in cornell microfacets mats sphere DoFtest; do
    $B/kiln-compile $DIST/assets/seed-scenes/scenes/$s.json -o $AG/$s.kiln > /dev/null 2>> "$OUT/compile.txt"
done
$B/kiln-compile $DIST/assets/seed-scenes/reference/cornell_reference.json -o $AG/cornell_reference.kiln > /dev/null 2>> "$OUT/compile.txt"
cp -n $C/scenes/*.kiln $AG/ 2>/dev/null # the carried textured / env-lit files; this commit's seed files win
step compile_bench 100 bash $DIST/bench/render_bench.sh --bin $NEW --out /tmp/compile --keep-kiln --quick \
    --only $BENCH_SCENES
cp /tmp/compile/kiln/*.kiln $K/ 2>/dev/null
cp $AG/cornell_reference.kiln $K/
cp -n $K/bunny_cornell.kiln $AG/ 2>/dev/null # a mesh scene for the agreement test when none is carried
# The peer reads a triangle soup, and kiln-dump exports a file's own triangles: an instanced file
# (spheres1m, dragons7m) would give only its base meshes. Each peer scene is therefore also compiled
# flattened (--instancing off) as NAME_flat, which kiln-trace-bench times too; where that gives the
# same file, the scene is used as it is.
PEER_FILES=""
for n in ${PEER_SCENES//,/ }; do
    [ -f $K/$n.kiln ] || continue
    f=$n
    if [ -f /tmp/compile/scenes/$n.json ] && $B/kiln-compile /tmp/compile/scenes/$n.json -o $K/${n}_flat.kiln \
        --instancing off > /dev/null 2>> "$OUT/compile.txt"; then
        if cmp -s $K/$n.kiln $K/${n}_flat.kiln; then rm $K/${n}_flat.kiln; else f=${n}_flat; fi
    fi
    PEER_FILES="$PEER_FILES $f"
done
echo "peer files:$PEER_FILES" | tee -a "$OUT/steps.txt"; ls -la $K >> "$OUT/steps.txt"
grep -h "compile\|==" "$OUT/compile_bench.txt" | tail -6
echo "scenes compiled in $((SECONDS - t0)) s"; ls -la $K | tee -a "$OUT/steps.txt"

# 2. Correctness.
step agreement 90 env KILN_GPU_SCENES=$AG $C/bin/test_cuda_agreement
grep -E "relative|OK \]|FAILED|Failure|SKIPPED" "$OUT/agreement.txt" | tail -80
# 3. Trace-only benchmark, one run per scene (a scene that fails or times out costs only its rows).
TB_SCENES="cornell_reference ${BENCH_SCENES//,/ }"
for f in $PEER_FILES; do case " $TB_SCENES " in *" $f "*) ;; *) TB_SCENES="$TB_SCENES $f" ;; esac; done
for n in $TB_SCENES; do
    [ -f $K/$n.kiln ] || { echo "== trace_bench_$n: $K/$n.kiln missing" | tee -a "$OUT/steps.txt"; continue; }
    step trace_bench_$n 60 $C/bin/kiln-trace-bench --backend cuda --res 1024x1024 --spp 4 --repeats 7 \
        --out "$OUT/trace_bench_$n" $K/$n.kiln
    cat "$OUT/trace_bench_$n.md" 2>/dev/null || tail -20 "$OUT/trace_bench_$n.txt"
done
# tinybvh's speed-test rays (480x320 x 4x4 grid, its camera formulas) on every peer scene, one run each.
for n in $PEER_FILES; do
    step trace_bench_grid_$n 40 $C/bin/kiln-trace-bench --backend cuda --res 480x320 --grid 4 --rays primary --peer-camera \
        --repeats 9 --out "$OUT/trace_bench_grid_$n" $K/$n.kiln
    cat "$OUT/trace_bench_grid_$n.md" 2>/dev/null || tail -20 "$OUT/trace_bench_grid_$n.txt"
done
# The peer on the same triangles and rays: tinybvh's own speed test (its OpenCL kernels), with the
# camera kiln-trace-bench printed for that scene (docs/bench.md, "A public peer").
if [ -f $C/peer/run_peer.sh ] && [ "${LEAN:-0}" != 2 ]; then
    for n in $PEER_FILES; do
        $B/kiln-dump $K/$n.kiln --export-triangles /tmp/$n.soup >> "$OUT/steps.txt" 2>&1
        cam=$(grep -m1 "peer camera" "$OUT/trace_bench_grid_$n.txt" 2>/dev/null | sed 's/^peer camera: //')
        echo "peer camera ($n): $cam" >> "$OUT/steps.txt"
        # shellcheck disable=SC2086
        step peer_tinybvh_$n 90 env $cam PEER_TIMEOUT=70 bash $C/peer/run_peer.sh /tmp/$n.soup
        grep -E "RESULT|camera|hit|device|FALLBACK|rror" "$OUT/peer_tinybvh_$n.txt" | head -20
        rm -f /tmp/$n.soup
    done
fi
# 4. Full renders, before and after, same files, same card.
for v in "megakernel|--pipeline megakernel" "noregen|--pipeline megakernel --extra --path-regen=off" "wavefront|--pipeline wavefront"; do
    name=${v%%|*} args=${v#*|}
    case ",$RENDERS," in *",$name,"*) ;; *) continue ;; esac
    for which in base new; do
        bin=$NEW; [ $which = base ] && bin=$BASE
        [ $which = base ] && [ $name != megakernel ] && continue # before/after on the default pipeline only
        # shellcheck disable=SC2086
        step render_${which}_$name 35 bash $DIST/bench/render_bench.sh --bin $bin --kiln-dir $K --out /tmp/rb_${which}_$name \
            $args --only cornell_reference,$BENCH_SCENES
        cp /tmp/rb_${which}_$name/results.md "$OUT/render_${which}_$name.md" 2>/dev/null
        cp /tmp/rb_${which}_$name/results.json "$OUT/render_${which}_$name.json" 2>/dev/null
        grep "^==" "$OUT/render_${which}_$name.txt"
    done
done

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
