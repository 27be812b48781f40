#!/usr/bin/env bash
# kiln-render-mpi on CPU ranks (docs/multi-gpu.md):
#  1. 3 ranks give the single-process image within the summation-order bound of
#     runtime/app/accumulation.h, |a - b| <= (2*gamma(n) + 4u) * |a| per channel (n = spp, u = 2^-24,
#     gamma(n) = n*u/(1 - n*u); radiance, albedo and depth are sums of non-negative samples), and an
#     image of another seed does not (the check can fail); 1 rank gives it bit for bit;
#  2. a checkpoint of an MPI run resumed by plain kiln-render gives the same image within the bound;
#  3. a rank that fails mid-render, a rank that cannot open the scene and a rank of other settings
#     each end the whole job with a non-zero exit and a message, within a timeout (no hang).
# Usage: mpi_render.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
BUILD=$1
SRC=$2
COMPILE=$BUILD/compiler/kiln-compile
RENDER=$BUILD/runtime/app/kiln-render
MPI_RENDER=$BUILD/runtime/app/kiln-render-mpi
[ -x "$MPI_RENDER" ] || { echo "SKIP: kiln-render-mpi not built (no MPI found at configure time)"; exit 0; }
command -v mpirun > /dev/null || { echo "SKIP: mpirun not installed"; exit 0; }
command -v oiiotool > /dev/null && command -v idiff > /dev/null ||
    { echo "SKIP: oiiotool/idiff (openimageio-tools) not installed"; exit 0; }
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
fail=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi; }
MPIRUN=(timeout 120 mpirun --oversubscribe --allow-run-as-root)
export OMPI_MCA_btl_vader_single_copy_mechanism=none # containers without CMA

sed -n '/^cat > "\$TMP\/scene.json"/,/^JSON/p' "$SRC/tests/cli/checkpoint_resume.sh" | sed '1d;$d' > "$TMP/scene.json"
"$COMPILE" "$TMP/scene.json" -o "$TMP/a.kiln" > "$TMP/compile.log" 2>&1 || { echo "FAIL compile"; cat "$TMP/compile.log"; exit 1; }
SPP=48
BASE=(--backend cpu --res 40x30 --aov albedo,depth,material_id -q --threads 1)

# within_bound A B N: every channel of every pixel of B is within (2*gamma(N) + 4u) * |A| of A.
within_bound() {
    local k
    k=$(awk -v n="$3" 'BEGIN { u = 2^-24; printf "%.9e", 2 * n * u / (1 - n * u) + 4 * u }')
    oiiotool "$1" "$2" --absdiff "$1" --abs --mulc "$k" --sub --clamp:min=0 -o "$TMP/excess.exr" &&
        oiiotool "$TMP/excess.exr" --mulc 0 -o "$TMP/zero.exr" &&
        idiff -fail 0 -warn 0 "$TMP/zero.exr" "$TMP/excess.exr" > "$TMP/bound.txt" 2>&1
}

"$RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp $SPP -o "$TMP/single.exr" || { echo "FAIL single render"; exit 1; }

# 1. Three ranks, one rank.
KILN_MPI_VERBOSE=1 "${MPIRUN[@]}" -np 3 "$MPI_RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp $SPP -o "$TMP/mpi3.exr" \
    2> "$TMP/mpi3.log"
rc=$?
check "3 ranks exit 0 (rc $rc)" '[ $rc -eq 0 ]' || cat "$TMP/mpi3.log"
check "3 ranks: $(grep "batches per rank" "$TMP/mpi3.log")" 'grep -Eq "batches per rank: [0-9]+ [0-9]+ [0-9]+$" "$TMP/mpi3.log"'
check "3 ranks give the single-process image within the bound" 'within_bound "$TMP/single.exr" "$TMP/mpi3.exr" $SPP'
"$RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp $SPP --seed 7 -o "$TMP/seed7.exr"
check "another seed is outside the bound (the check can fail)" '! within_bound "$TMP/single.exr" "$TMP/seed7.exr" $SPP'
"${MPIRUN[@]}" -np 1 "$MPI_RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp $SPP -o "$TMP/mpi1.exr"
check "1 rank gives the single-process image bit for bit" \
    'idiff -fail 0 -warn 0 "$TMP/single.exr" "$TMP/mpi1.exr" > /dev/null 2>&1'

# 2. An MPI checkpoint (half the samples) resumed by one process.
"${MPIRUN[@]}" -np 2 "$MPI_RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp $((SPP / 2)) -o "$TMP/half.exr" \
    --checkpoint "$TMP/half.ckpt"
"$RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp $SPP -o "$TMP/resumed.exr" --resume "$TMP/half.ckpt"
check "an MPI checkpoint resumed by kiln-render gives the image within the bound" \
    'within_bound "$TMP/single.exr" "$TMP/resumed.exr" $SPP'
"${MPIRUN[@]}" -np 3 "$MPI_RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp $SPP -o "$TMP/resumed3.exr" --resume "$TMP/half.ckpt"
check "the same checkpoint resumed by 3 ranks too" 'within_bound "$TMP/single.exr" "$TMP/resumed3.exr" $SPP'

# 3. Failures end the job.
start=$SECONDS
out=$(KILN_MPI_FAIL_RANK=1 "${MPIRUN[@]}" -np 3 "$MPI_RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp 100000 \
      -o "$TMP/f1.exr" 2>&1)
rc=$?
check "a rank failing mid-render ends the job: rc $rc, $((SECONDS - start)) s, $(echo "$out" | grep "rank 1")" \
    '[ $rc -ne 0 ] && [ $rc -ne 124 ] && echo "$out" | grep -q "rank 1: samples .*injected failure" && [ ! -e "$TMP/f1.exr" ]'
out=$("${MPIRUN[@]}" -np 2 "$MPI_RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp $SPP -o "$TMP/f2.exr" : \
      -np 1 "$MPI_RENDER" "$TMP/missing.kiln" "${BASE[@]}" --spp $SPP -o "$TMP/f2.exr" 2>&1)
rc=$?
check "a rank that cannot open the scene ends the job: rc $rc, $(echo "$out" | grep "rank 2")" \
    '[ $rc -ne 0 ] && [ $rc -ne 124 ] && echo "$out" | grep -q "rank 2: .*missing.kiln: cannot open" && [ ! -e "$TMP/f2.exr" ]'
out=$("${MPIRUN[@]}" -np 2 "$MPI_RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp $SPP -o "$TMP/f3.exr" : \
      -np 1 "$MPI_RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp $SPP --seed 3 -o "$TMP/f3.exr" 2>&1)
rc=$?
check "a rank of other settings ends the job: rc $rc, $(echo "$out" | grep "disagree")" \
    '[ $rc -ne 0 ] && [ $rc -ne 124 ] && echo "$out" | grep -q "rank 2 renders .*seed 3" && [ ! -e "$TMP/f3.exr" ]'
[ $fail -ne 0 ] && cat "$TMP/bound.txt"
exit $fail
