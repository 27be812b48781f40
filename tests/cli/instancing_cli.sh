#!/usr/bin/env bash
# kiln-compile --instancing at the command line (issue 16): one PLY named by three objects compiles
# to one Blas and three instances that kiln-dump's validator accepts; --instancing off writes the
# single-level file (no Instances section) with three times the triangles; a bad value is a usage
# error (exit 2) and leaves no output.
# Usage: instancing_cli.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
COMPILE=$1/compiler/kiln-compile
DUMP=$1/tools/kiln-dump
SRC=$2
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
fail=0
check() { # check NAME EXPECTED_RC GREP_PATTERN COMMAND...
    local name=$1 want=$2 pattern=$3
    shift 3
    "$@" > "$TMP/log" 2>&1
    local rc=$?
    if [ "$rc" -ne "$want" ] || ! grep -qE "$pattern" "$TMP/log"; then
        echo "FAIL $name: rc $rc (want $want), output:"; sed 's/^/    /' "$TMP/log"; fail=1
    else
        echo "ok   $name"
    fi
}
cp "$SRC/tests/data/scenes/meshes/tetra.ply" "$TMP/tetra.ply"
cat > "$TMP/scene.json" <<'JSON'
{"Materials": {"white": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]}, "red": {"TYPE": "Diffuse", "RGB": [0.8, 0.1, 0.1]}},
 "Camera": {"RES": [16, 16], "FOVY": 30, "ITERATIONS": 1, "DEPTH": 2, "FILE": "t", "EYE": [0, 0, 10], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]},
 "Objects": [{"TYPE": "mesh", "FILE": "tetra.ply", "MATERIAL": "white", "TRANS": [0, 0, 0]},
             {"TYPE": "mesh", "FILE": "tetra.ply", "MATERIAL": "red", "TRANS": [3, 0, 0]},
             {"TYPE": "mesh", "FILE": "tetra.ply", "MATERIAL": "white", "TRANS": [-3, 0, 0], "SCALE": [-1, 1, 1]}]}
JSON
check auto-json 0 '"instances": 3, "unique_meshes": 1' sh -c "'$COMPILE' '$TMP/scene.json' -o '$TMP/auto.kiln' --json | tr -d '\n' | sed 's/  */ /g'"
check auto-dump 0 "instances +3 \(1 mirrored\)" "$DUMP" "$TMP/auto.kiln"
check off-json 0 '"instances": 0, "unique_meshes": 0' sh -c "'$COMPILE' '$TMP/scene.json' -o '$TMP/off.kiln' --instancing off --json | tr -d '\n' | sed 's/  */ /g'"
if "$DUMP" --sections "$TMP/off.kiln" 2>&1 | grep -qE "Instances|Blas "; then echo "FAIL off wrote instancing sections"; fail=1; fi
check verbose 0 "instancing: 3 instances of 1 unique meshes" "$COMPILE" "$TMP/scene.json" -o "$TMP/v.kiln" -v
check bad-value 2 "instancing" "$COMPILE" "$TMP/scene.json" -o "$TMP/bad.kiln" --instancing sometimes
[ -e "$TMP/bad.kiln" ] && { echo "FAIL bad-value left an output"; fail=1; }
[ "$fail" -eq 0 ] && echo "instancing_cli: OK"
exit "$fail"
