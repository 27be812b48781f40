#!/usr/bin/env bash
# Checkpoint/resume and fault handling of kiln-render (docs/kiln-render.md, "Checkpoints"):
#  1. a render killed with SIGKILL at a random moment, resumed (as often as it takes), gives the
#     same pixels, bit for bit, as an uninterrupted render of the same spp (CPU backend);
#  2. SIGTERM: exit 128+15 with a checkpoint and a partial image written;
#  3. a checkpoint of other settings or another scene is refused with a message;
#  4. a full disk (RLIMIT_FSIZE) during a checkpoint or a compile: clear error, non-zero exit,
#     no partial file left.
# Usage: checkpoint_resume.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
BUILD=$1
SRC=$2
COMPILE=$BUILD/compiler/kiln-compile
RENDER=$BUILD/runtime/app/kiln-render
command -v idiff > /dev/null || { echo "SKIP: idiff (openimageio-tools) not installed"; exit 0; }
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
fail=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi; }

# A small scene of its own: a lamp over two boxes and a sphere (no mesh files, no environment).
cat > "$TMP/scene.json" <<'JSON'
{
    "Materials": {
        "white": { "TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8] },
        "red": { "TYPE": "Diffuse", "RGB": [0.8, 0.2, 0.1] },
        "lamp": { "TYPE": "Emitting", "RGB": [1, 0.9, 0.8], "EMITTANCE": 5 },
        "metal": { "TYPE": "Pbr", "RGB": [0.9, 0.8, 0.5], "METALLIC": 1, "ROUGHNESS": 0.3 }
    },
    "Camera": { "RES": [40, 30], "FOVY": 45, "ITERATIONS": 16, "DEPTH": 6, "FILE": "ckpt",
                "EYE": [0, 2, 8], "LOOKAT": [0, 1, 0], "UP": [0, 1, 0] },
    "Objects": [
        { "TYPE": "cube", "MATERIAL": "white", "TRANS": [0, -0.5, 0], "ROTAT": [0, 0, 0], "SCALE": [10, 1, 10] },
        { "TYPE": "cube", "MATERIAL": "red", "TRANS": [-1.2, 0.5, 0], "ROTAT": [0, 30, 0], "SCALE": [1, 1, 1] },
        { "TYPE": "sphere", "MATERIAL": "metal", "TRANS": [1.2, 0.8, 0], "ROTAT": [0, 0, 0], "SCALE": [1.6, 1.6, 1.6] },
        { "TYPE": "cube", "MATERIAL": "lamp", "TRANS": [0, 4, 0], "ROTAT": [0, 0, 0], "SCALE": [2, 0.1, 2] }
    ]
}
JSON
"$COMPILE" "$TMP/scene.json" -o "$TMP/a.kiln" > "$TMP/compile.log" 2>&1 || { echo "FAIL compile"; cat "$TMP/compile.log"; exit 1; }
BASE=(--backend cpu --res 40x30 --aov albedo,depth,material_id -q)
ARGS=("${BASE[@]}" --spp 6000)
"$RENDER" "$TMP/a.kiln" "${ARGS[@]}" --threads 2 -o "$TMP/full.exr" || { echo "FAIL full render"; exit 1; }

# 1. SIGKILL at random moments until a run finishes.
runs=0
resume=()
while :; do
    runs=$((runs + 1))
    [ $runs -gt 50 ] && { echo "FAIL too many interrupted runs"; fail=1; break; }
    "$RENDER" "$TMP/a.kiln" "${ARGS[@]}" --threads 1 -o "$TMP/resumed.exr" \
        --checkpoint "$TMP/a.ckpt" --checkpoint-every 0.05 "${resume[@]}" &
    pid=$!
    sleep "0.$(( (RANDOM % 6) + 2 ))"
    if kill -9 $pid 2> /dev/null; then
        wait $pid 2> /dev/null
        ls "$TMP"/.a.ckpt.tmp-* > /dev/null 2>&1 && rm -f "$TMP"/.a.ckpt.tmp-* # SIGKILL mid-write
        [ -f "$TMP/a.ckpt" ] && resume=(--resume "$TMP/a.ckpt")
        continue
    fi
    wait $pid
    rc=$?
    [ $rc -eq 0 ] || { echo "FAIL resumed run exited $rc"; fail=1; }
    break
done
echo "     ($runs runs, $((runs - 1)) killed)"
check "resumed render is bit-identical to the uninterrupted one" \
    'idiff -fail 0 -warn 0 "$TMP/full.exr" "$TMP/resumed.exr" > "$TMP/idiff.txt" 2>&1'
[ $fail -ne 0 ] && cat "$TMP/idiff.txt"

# 2. SIGTERM writes a checkpoint and the partial image, then exits 128 + 15.
rm -f "$TMP/t.ckpt" "$TMP/t.exr"
"$RENDER" "$TMP/a.kiln" --backend cpu --res 40x30 --spp 100000 -q --threads 1 -o "$TMP/t.exr" \
    --checkpoint "$TMP/t.ckpt" &
pid=$!
sleep 0.5
kill -TERM $pid
wait $pid
rc=$?
check "SIGTERM exits 143 (got $rc)" '[ $rc -eq 143 ]'
check "SIGTERM left a checkpoint and a partial image" '[ -s "$TMP/t.ckpt" ] && [ -s "$TMP/t.exr" ]'

# 3. Refusals.
out=$("$RENDER" "$TMP/a.kiln" "${ARGS[@]}" --seed 7 -o "$TMP/x.exr" --resume "$TMP/a.ckpt" 2>&1)
rc=$?
check "another seed is refused: $out" '[ $rc -ne 0 ] && echo "$out" | grep -q "seed=0.*seed=7"'
"$COMPILE" "$TMP/scene.json" --compress -o "$TMP/b.kiln" > /dev/null 2>&1
out=$("$RENDER" "$TMP/b.kiln" "${ARGS[@]}" -o "$TMP/x.exr" --resume "$TMP/a.ckpt" 2>&1)
rc=$?
check "another scene is refused: $out" '[ $rc -ne 0 ] && echo "$out" | grep -q "another .kiln"'
head -c 1000 "$TMP/a.ckpt" > "$TMP/trunc.ckpt"
out=$("$RENDER" "$TMP/a.kiln" "${ARGS[@]}" -o "$TMP/x.exr" --resume "$TMP/trunc.ckpt" 2>&1)
rc=$?
check "a truncated checkpoint is refused: $out" '[ $rc -ne 0 ] && echo "$out" | grep -q "not a usable checkpoint"'
check "no output after a refusal" '[ ! -e "$TMP/x.exr" ]'

# 4. Full disk: writes past RLIMIT_FSIZE fail with EFBIG (kiln-render ignores SIGXFSZ itself;
#    the shell ignores it for kiln-compile, as a full disk sends no signal at all).
mkdir -p "$TMP/full"
out=$( (ulimit -f 16; "$RENDER" "$TMP/a.kiln" --backend cpu --res 200x200 --spp 2 -q \
        -o "$TMP/full/x.exr" --checkpoint "$TMP/full/x.ckpt") 2>&1)
rc=$?
check "checkpoint on a full disk: non-zero exit and a message: $out" '[ $rc -ne 0 ] && echo "$out" | grep -q "x.ckpt: write failed"'
check "no partial checkpoint or temporary file" '[ -z "$(ls -A "$TMP/full")" ]'
out=$( (trap "" XFSZ; ulimit -f 1; "$COMPILE" "$TMP/scene.json" -o "$TMP/full/c.kiln") 2>&1)
rc=$?
check "compile on a full disk: non-zero exit and a message: $(echo "$out" | grep error)" '[ $rc -ne 0 ] && echo "$out" | grep -q "c.kiln: write failed"'
check "no partial .kiln or temporary file" '[ -z "$(ls -A "$TMP/full")" ]'
# 5. The mapped .kiln: replaced by rename mid-render, the old bytes stay mapped and the image is
#    unchanged; truncated in place mid-render, a clear message and exit 1 (no crash).
cp "$TMP/a.kiln" "$TMP/m.kiln"
"$RENDER" "$TMP/m.kiln" "${BASE[@]}" --spp 3000 --threads 2 -o "$TMP/m.exr" &
pid=$!
sleep 0.3
cp "$TMP/b.kiln" "$TMP/m2.kiln" && mv "$TMP/m2.kiln" "$TMP/m.kiln"
wait $pid
rc=$?
"$RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp 3000 --threads 2 -o "$TMP/m_ref.exr"
check "a .kiln replaced by rename mid-render renders the old bytes (rc $rc)" \
    '[ $rc -eq 0 ] && idiff -fail 0 -warn 0 "$TMP/m_ref.exr" "$TMP/m.exr" > /dev/null 2>&1'
cp "$TMP/a.kiln" "$TMP/t.kiln"
"$RENDER" "$TMP/t.kiln" "${BASE[@]}" --spp 100000 --threads 1 -o "$TMP/tt.exr" 2> "$TMP/bus.txt" &
pid=$!
sleep 0.3
truncate -s 0 "$TMP/t.kiln"
wait $pid
rc=$?
check "a .kiln truncated mid-render: exit 1 and a message (rc $rc): $(cat "$TMP/bus.txt")" \
    '[ $rc -eq 1 ] && grep -q "shrank while mapped" "$TMP/bus.txt" && [ ! -e "$TMP/tt.exr" ]'
# 6. --spp is exact; --time-limit stops at a pass boundary with the samples done so far reported.
"$RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp 37 -o "$TMP/s.exr" --stats-json "$TMP/s.json"
check "--spp 37 renders exactly 37 spp" 'grep -q "\"spp_rendered\": 37," "$TMP/s.json"'
"$RENDER" "$TMP/a.kiln" "${BASE[@]}" --spp 1000000 --time-limit 0.5 -o "$TMP/l.exr" --stats-json "$TMP/l.json"
check "--time-limit 0.5 stops early and says so" \
    'grep -q "\"time_limit_hit\": true" "$TMP/l.json" && ! grep -q "\"spp_rendered\": 1000000," "$TMP/l.json"'
exit $fail
