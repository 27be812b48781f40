#!/usr/bin/env bash
# One device call for the instanced-scene fault (docs/cuda-backend.md "Known fault") and adaptive
# sampling's thinned decision schedule:
#  1. spheres1m, dragons7m and dragons_box7m compiled on the box (the bundle's kiln-compile);
#  2. compute-sanitizer memcheck of --spread-samples on, the previous build (.carry/base) and this
#     one, and the SASS around the previous build's faulting PC (cuobjdump);
#  3. this build's plain renders of the instanced scenes in the configurations that faulted;
#  4. bench/gpu_session_final.sh: test_cuda_agreement, the adaptive CPU vs CUDA checks, and the
#     adaptive bench's render phase at 512x512 on glossy_env and cornell (mean goal) for this build
#     and the previous one, against the same references.
#   tar xzf .carry/fix.tgz && OUT=$OUT bash bench/gpu_session_fix.sh
# Expects .carry/{kiln (scripts/bundle.sh), bin/test_cuda_agreement, scenes, adaptive, base}. Writes
# fault.txt (parts 1-3) and gpu_session_final.sh's files to $OUT. LEAN=1: fewer memcheck runs;
# BENCH_SECONDS= (empty): no bench; BENCH_SCENES: the bench's scenes (default glossy_env,cornell).
set -uo pipefail
OUT=${OUT:-out/gpu}
mkdir -p "$OUT"
[ -d .carry/kiln ] || tar xzf .carry/fix.tgz || { echo "cannot unpack .carry/fix.tgz"; exit 1; }
mkdir -p dist && ln -sfn "$PWD/.carry/kiln" dist/kiln
NEW=$PWD/.carry/adaptive/runtime/app/kiln-render
OLD=$PWD/.carry/base/runtime/app/kiln-render
F=$OUT/fault.txt
N=/tmp/newbin
mkdir -p $N
ln -sf "$PWD/dist/kiln/bin/kiln-compile" $N/kiln-compile
ln -sf "$PWD/dist/kiln/bin/kiln-dump" $N/kiln-dump
cp $NEW $N/kiln-render
t0=$SECONDS
timeout 150 bash dist/kiln/bench/render_bench.sh --bin $N --assets dist/kiln/assets --out /tmp/c --keep-kiln --quick \
    --only spheres1m,dragons7m,dragons_box7m > /tmp/compile_instanced.txt 2>&1
K=/tmp/c/kiln
echo "== 1. compiled in $((SECONDS - t0)) s: $(ls $K 2>&1 | tr '\n' ' ')" | tee "$F"
san() { # label, binary, scene, res, spp, more kiln-render args
    local label=$1 bin=$2 scene=$3 res=$4 spp=$5
    shift 5
    echo "== memcheck $label: $scene $res x $spp $*" >> "$F"
    timeout 100 compute-sanitizer --tool memcheck --show-backtrace device --print-limit 2 \
        $bin $K/$scene.kiln -o /tmp/s.exr --res $res --spp $spp "$@" > /tmp/san_$label.txt 2>&1
    echo "rc $?" >> "$F"
    grep -v "cudaErrorLaunchFailure\|^=========\s*$\|Program hit" /tmp/san_$label.txt | head -40 >> "$F"
}
t0=$SECONDS
san old_trace $OLD dragons7m 256x256 256 --spread-samples on
[ -n "${LEAN:-}" ] || san old_binary $OLD dragons7m 256x256 256 --spread-samples on --gpu-bvh binary
san new_trace $NEW dragons7m 256x256 256 --spread-samples on
san new_binary $NEW dragons7m 256x256 256 --spread-samples on --gpu-bvh binary
[ -n "${LEAN:-}" ] || san new_spheres $NEW spheres1m 400x400 64 --spread-samples on
san new_default $NEW dragons_box7m 256x256 64
echo "== 2. memcheck in $((SECONDS - t0)) s" | tee -a "$F"
# The SASS of the previous build's render_spread_kernel around the first faulting PC it reported.
pc=$(grep -m1 -o "render_spread_kernel([^)]*)+0x[0-9a-f]*" /tmp/san_old_trace.txt | grep -o "0x[0-9a-f]*$")
fpc=$(grep -m1 -A1 "Invalid" /tmp/san_old_trace.txt | grep -o "+0x[0-9a-f]* in" | grep -o "0x[0-9a-f]*")
echo "== SASS of the previous build's render_spread_kernel around ${fpc:-?} (call site ${pc:-?})" >> "$F"
if [ -n "$fpc" ]; then
    cuobjdump -sass $OLD > /tmp/old.sass 2>&1
    python3 - "$fpc" >> "$F" <<'PY'
import re, sys
pc = int(sys.argv[1], 16)
text = open("/tmp/old.sass").read()
for block in re.split(r"\n(?=\s*Function : )", text):
    head = block.strip().splitlines()[0] if block.strip() else ""
    if "render_spread_kernel" not in head:
        continue
    print(head)
    for line in block.splitlines():
        m = re.search(r"/\*([0-9a-f]{4,})\*/", line)
        if m and pc - 0x400 <= int(m.group(1), 16) <= pc + 0x40:
            print(line.rstrip())
PY
fi
t0=$SECONDS
for cfg in "dragons7m 512x512 256 --spread-samples on" "spheres1m 800x800 16 --spread-samples on" \
           "dragons_box7m 512x512 256 --spread-samples on" "dragons7m 800x800 64 --path-regen off --spread-samples off" \
           "dragons7m 512x512 256 --spread-samples on --gpu-bvh binary" "spheres1m 512x512 1024 --target-noise 0.05"; do
    set -- $cfg
    s=$1 res=$2 spp=$3
    shift 3
    timeout 60 $NEW $K/$s.kiln -o /tmp/p.exr --res $res --spp $spp "$@" > /tmp/p.txt 2>&1
    echo "plain rc $? $s $res x $spp $*: $(grep -E "CUDA error|Mrays|stopped" /tmp/p.txt | tail -1)" >> "$F"
done
echo "== 3. plain renders in $((SECONDS - t0)) s" | tee -a "$F"
grep -E "^== |^rc |Invalid|ERROR SUMMARY|plain rc" "$F"
AGREE_SECONDS=${AGREE_SECONDS:-150} ADAPTIVE_SECONDS=${ADAPTIVE_SECONDS:-70} BENCH_SECONDS=${BENCH_SECONDS-110} \
    BASELINE_CARRY=.carry/base BASELINE_SECONDS=${BASELINE_SECONDS:-90} \
    BENCH_ARGS="--res 512x512 --ref-spp 8192 --goals mean --scenes ${BENCH_SCENES:-glossy_env,cornell}" \
    OUT=$OUT bash bench/gpu_session_final.sh
