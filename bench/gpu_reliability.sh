#!/usr/bin/env bash
# GPU side of issue 8 (docs/kiln-render.md "Checkpoints", docs/fuzzing.md), one device call:
#  1. checkpoint/resume on the CUDA backend (megakernel and wavefront): a render killed with SIGKILL
#     and resumed must hold the same sums, bit for bit, as an uninterrupted one (compares the final
#     checkpoints' buffers);
#  2. a scene + film larger than device memory is refused before upload, naming bytes needed/free;
#  3. compute-sanitizer memcheck, racecheck, initcheck and synccheck over short renders of both
#     pipelines (and over test_cuda_agreement when it is carried);
#  4. KILN_CUDA_FAULT_INJECT: a kernel fault is reported with the kernel's name, exit 1, no image;
#  5. a render-only soak (bench/soak.sh, KILN_DIR mode) sampling RSS and nvidia-smi memory.
# Expects .carry/bin/kiln-render (and optionally .carry/bin/test_cuda_agreement) and compiled
# scenes in .carry/scenes. Writes everything under $OUT. SKIP_SANITIZERS=1 leaves out step 3
# (bench/gpu_session_all.sh runs the sanitizers itself).
set -uo pipefail
BIN=${BIN:-.carry/bin}
SC=${SC:-.carry/scenes}
OUT=${OUT:-out/gpu-reliability}
CYCLES=${CYCLES:-200}
mkdir -p "$OUT"
R=$BIN/kiln-render
scene=$(ls $SC/*.kiln | head -1)
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/machine.txt"
T=$(mktemp -d)

# Buffers of a checkpoint (everything after the two strings, minus the hash) and samples_done
# (offset 40: magic 8, version 4, reserved 4, scene hash 8, scene bytes 8, width 4, height 4).
cat > $T/payload.py <<'PY'
import struct, sys
def payload(p):
    b = open(p, 'rb').read()
    o = 8 + 8 + 16 + 16 + 24 + 8
    for _ in range(2):
        n = struct.unpack_from('<I', b, o)[0]; o += 4 + n
    return struct.unpack_from('<I', b, 40)[0], b[o:-8]
(sa, a), (sb, b) = payload(sys.argv[1]), payload(sys.argv[2])
print('samples', sa, sb, 'identical' if a == b and sa == sb else 'DIFFERENT')
sys.exit(0 if a == b and sa == sb else 1)
PY
{
for pipe in megakernel wavefront; do
    A=(--backend cuda --pipeline $pipe --res 320x240 --spp 10000 --aov albedo,depth -q)
    $R "$scene" "${A[@]}" -o $T/full.exr --checkpoint $T/full.ckpt || echo "FAIL full $pipe"
    rm -f $T/r.ckpt
    resume=()
    for i in $(seq 1 30); do
        $R "$scene" "${A[@]}" -o $T/r.exr --checkpoint $T/r.ckpt --checkpoint-every 0.2 "${resume[@]}" &
        pid=$!
        sleep 1.$((RANDOM % 9))
        if kill -9 $pid 2> /dev/null; then wait $pid 2> /dev/null; [ -f $T/r.ckpt ] && resume=(--resume $T/r.ckpt); continue; fi
        wait $pid; echo "$pipe: finished after $((i - 1)) kills"; break
    done
    echo -n "$pipe resume: "; python3 $T/payload.py $T/full.ckpt $T/r.ckpt
done
echo "--- device memory check (expect a refusal naming bytes needed and free):"
$R "$scene" --backend cuda --res 65536x65536 --aov all --spp 1 -q -o $T/huge.exr; echo "exit $?"
echo "--- forced kernel fault (KILN_CUDA_FAULT_INJECT: BVH pointers unmapped; expect exit 1 naming the kernel, no image):"
for pipe in megakernel wavefront; do
    rm -f $T/fault.exr
    KILN_CUDA_FAULT_INJECT=1 timeout 60 $R "$scene" --backend cuda --pipeline $pipe --res 64x64 --spp 4 -q \
        -o $T/fault.exr > $T/fault.txt 2>&1
    rc=$?
    written=no; [ -e $T/fault.exr ] && written=yes
    verdict=FAIL; [ $rc = 1 ] && [ $written = no ] && grep -q "CUDA error in kernel" $T/fault.txt && verdict=ok
    echo "fault $pipe: exit $rc, image written: $written, $verdict | $(grep -m1 'CUDA error' $T/fault.txt)"
done
} 2>&1 | tee "$OUT/checkpoint_and_limits.txt"
[ "${SKIP_SANITIZERS:-0}" = 1 ] && SAN_SKIP=1

SAN=$(command -v compute-sanitizer || ls /usr/local/cuda*/bin/compute-sanitizer 2>/dev/null | head -1)
{
if [ -n "${SAN_SKIP:-}" ]; then
    echo "sanitizers skipped (SKIP_SANITIZERS=1)"
elif [ -n "$SAN" ]; then
    for tool in memcheck racecheck initcheck synccheck; do
        for pipe in megakernel wavefront; do
            timeout 300 "$SAN" --tool $tool --error-exitcode 3 $R "$scene" --backend cuda --pipeline $pipe \
                --res 48x32 --spp 2 --aov all -q -o $T/san.exr > $T/san.txt 2>&1
            echo "$tool $pipe: exit $? | $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' $T/san.txt | tail -1)"
        done
        if [ -x $BIN/test_cuda_agreement ]; then
            KILN_GPU_SCENES=$SC timeout 300 "$SAN" --tool $tool --error-exitcode 3 $BIN/test_cuda_agreement > $T/san.txt 2>&1
            echo "$tool test_cuda_agreement: exit $? | $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' $T/san.txt | tail -1)"
        fi
    done
else
    echo "compute-sanitizer not found"
fi
} 2>&1 | tee "$OUT/sanitizer.txt"

mkdir -p $T/soak && cp $SC/*.kiln $T/soak/
KILN_DIR=$T/soak RENDER=$R OUT=$OUT/soak-gpu.md bench/soak.sh "$CYCLES" "cpu cuda" > /dev/null 2>&1
cat "$OUT/soak-gpu.md"
rm -rf "$T"
