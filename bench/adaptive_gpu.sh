#!/usr/bin/env bash
# One device call for adaptive sampling on CUDA (kiln-render --target-noise; docs/kiln-render.md):
#  1. CPU vs CUDA (megakernel, wavefront; --gpu-textures software) adaptive renders of the test scenes,
#     under each --adaptive-goal: per-pixel counts and pixels, compared later on the development
#     machine (idiff; the mean goal's counts also check the CUDA ray sums it weighs by);
#  2. the same CUDA render twice, and with --path-regen off: identical;
#  3. a CUDA render checkpointed at 64 spp and resumed to 256 against the uninterrupted 256;
#  4. the render phase of bench/adaptive_bench.py on the CUDA backend (every goal; its time there is
#     the render-stage wall time, --clock render).
# Expects CARRY (default build-ad-cuda/carry) to hold runtime/app/kiln-render (CUDA build) and scenes/*.kiln
# (the bench's five: cornell, glossy_env, rough_glass, DoFtest, sky_object, and the test scenes);
# everything goes into $OUT/*.tgz (analyse with adaptive_bench.py --phase analyze --work DIR).
# SKIP_BENCH=1: parts 1-3 only (little device time left); SKIP_CHECKS=1: part 4 only; BENCH_SECONDS:
# a limit for part 4 alone, so the archives of what it finished still get written. BASELINE_ARGS
# (e.g. "--spread-samples off"): part 4 again with these kiln-render options, for a before/after in
# one call (BASELINE_SECONDS its limit); BASELINE_CARRY: that directory's runtime/app/kiln-render
# for it instead (an earlier commit's build).
set -uo pipefail
CARRY=${CARRY:-build-ad-cuda/carry}
B=$CARRY/runtime/app/kiln-render
S=$CARRY/scenes
W=/tmp/adaptive_gpu
OUT=${OUT:-out/adaptive_gpu}
rm -rf "$W" && mkdir -p "$W/check" "$W/bench" "$OUT"
{
    echo "date: $(date -u +%FT%TZ)"
    echo "commit: $(cat "$CARRY/COMMIT" 2> /dev/null || echo unknown)"
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
    echo "host cores: $(nproc)"
} > "$W/machine.txt" 2>&1
cat "$W/machine.txt"
A=(--spp 256 --target-noise 0.05 --min-spp 16 --aov spp,albedo --seed 3 -q)
for s in boxes flat_noisy; do
    [ -n "${SKIP_CHECKS:-}" ] && break
    for g in mean mean-samples pixel; do
        $B "$S/$s.kiln" "${A[@]}" --adaptive-goal $g --backend cpu -o "$W/check/$s-$g-cpu.exr" || echo "FAIL $s $g cpu"
        for p in megakernel wavefront; do
            $B "$S/$s.kiln" "${A[@]}" --adaptive-goal $g --backend cuda --pipeline $p --gpu-textures software \
                --stats-json "$W/check/$s-$g-$p.json" -o "$W/check/$s-$g-$p.exr" || echo "FAIL $s $g $p"
        done
    done
    $B "$S/$s.kiln" "${A[@]}" --backend cuda --gpu-textures software -o "$W/check/$s-again.exr"
    $B "$S/$s.kiln" "${A[@]}" --backend cuda --gpu-textures software --path-regen off -o "$W/check/$s-noregen.exr"
    $B "$S/$s.kiln" "${A[@]/256/64}" --backend cuda --gpu-textures software --checkpoint "$W/check/$s.ckpt" \
        -o "$W/check/$s-part.exr"
    $B "$S/$s.kiln" "${A[@]}" --backend cuda --gpu-textures software --resume "$W/check/$s.ckpt" \
        -o "$W/check/$s-resumed.exr" || echo "FAIL $s resume"
    rm -f "$W/check/$s.ckpt"
done
SCENES=cornell,glossy_env,rough_glass,DoFtest,sky_object
# With CARRY/bench/kiln-exr-error the errors are computed here and only the stats JSONs come back
# (what a resolution of more than 128x128 needs: its images would exceed what the device returns).
TOOL=()
[ -x "$CARRY/bench/kiln-exr-error" ] && TOOL=(--error-tool "$CARRY/bench/kiln-exr-error")
if [ -n "${SKIP_BENCH:-}" ]; then
    echo "SKIP_BENCH set: bench phase skipped"
elif command -v python3 > /dev/null; then
    timeout "${BENCH_SECONDS:-100000}" python3 bench/adaptive_bench.py "$CARRY" --phase render --backend cuda --kiln-dir "$S" --work "$W/bench" \
        --scenes $SCENES --goals mean,mean-samples,pixel "${TOOL[@]}" ${BENCH_ARGS:-} \
        2>&1 | tail -3
    if [ -n "${BASELINE_ARGS:-}${BASELINE_CARRY:-}" ]; then # the same bench with these options or that build, the same references
        mkdir -p "$W/baseline" && cp "$W"/bench/*-ref.exr* "$W/baseline/" 2> /dev/null
        timeout "${BASELINE_SECONDS:-100000}" python3 bench/adaptive_bench.py "${BASELINE_CARRY:-$CARRY}" --phase render --backend cuda --kiln-dir "$S" \
            --work "$W/baseline" --reuse-ref --render-args "${BASELINE_ARGS:-}" --scenes $SCENES --goals mean,mean-samples,pixel \
            "${TOOL[@]}" ${BENCH_ARGS:-} 2>&1 | tail -3
        rm -f "$W"/baseline/*-ref.exr*
    fi
else
    echo "no python3: bench phase skipped"
fi
# One archive per part (each file that comes back is at most 16 MiB): per scene, or with a baseline
# one for each side (the references in bench.tgz only).
[ -z "${SKIP_CHECKS:-}" ] && tar czf "$OUT/check.tgz" -C "$W" machine.txt check
[ ${#TOOL[@]} -gt 0 ] && rm -f "$W"/bench/*.exr "$W"/baseline/*.exr
if [ -n "${BASELINE_ARGS:-}${BASELINE_CARRY:-}" ]; then
    [ -d "$W/bench" ] && (cd "$W/bench" && ls | grep -q . && tar czf "$OUT/bench.tgz" .)
    [ -d "$W/baseline" ] && (cd "$W/baseline" && ls | grep -q . && tar czf "$OUT/baseline.tgz" .)
else
    for s in ${SCENES//,/ }; do
        (cd "$W/bench" && ls $s-* > /dev/null 2>&1 && tar czf "$OUT/bench-$s.tgz" $s-*)
    done
fi
ls -la "$OUT"
