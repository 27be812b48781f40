#!/usr/bin/env bash
# kiln-compile on legacy .txt scenes (issue 17): a scene compiles, --frame picks a frame (a missing
# one is a located error, exit 1, no output), --to-json writes JSON that compiles (through a
# link too), a bad value is
# reported as file:line: TOKEN with exit 1, and --lenient turns an unknown key into a warning.
# Usage: legacy_txt.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
COMPILE=$1/compiler/kiln-compile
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
V0=$SRC/tests/fuzz/corpus/scene_txt/v0_frames.txt
check compile 0 "wrote" "$COMPILE" "$V0" -o "$TMP/a.kiln"
check frame-1 0 "wrote" "$COMPILE" "$V0" --frame 1 -o "$TMP/b.kiln"
check frame-missing 1 "v0_frames.txt:25: CAMERA: has no frame 5" "$COMPILE" "$V0" --frame 5 -o "$TMP/c.kiln"
[ -e "$TMP/c.kiln" ] && { echo "FAIL frame-missing left an output"; fail=1; }
cmp -s "$TMP/a.kiln" "$TMP/b.kiln" && { echo "FAIL --frame 1 gave frame 0's file"; fail=1; }
check to-json 0 "wrote" "$COMPILE" --to-json "$V0" -o "$TMP/v0.json"
grep -q '"Camera"' "$TMP/v0.json" || { echo "FAIL --to-json wrote no course JSON"; fail=1; }
ln -s v0.json "$TMP/link.json" # --to-json writes through a link, as every output does
check to-json-link 0 "wrote" "$COMPILE" --to-json "$V0" -o "$TMP/link.json"
[ -L "$TMP/link.json" ] && cmp -s "$TMP/link.json" "$TMP/v0.json" || { echo "FAIL --to-json replaced the link"; fail=1; }
check json-compiles 0 "wrote" "$COMPILE" "$TMP/v0.json" -o "$TMP/d.kiln"
sed 's/^FOVY        30/FOVY        3x/' "$V0" > "$TMP/bad.txt"
check bad-number 1 "bad.txt:27: FOVY: '3x' is not a number" "$COMPILE" "$TMP/bad.txt" -o "$TMP/e.kiln"
sed 's/^REFRIOR     1.5/REFRIOR     1.5\nGLOW        2/' "$V0" > "$TMP/unknown.txt"
check unknown-key 1 "unknown.txt:20: GLOW: unknown material key" "$COMPILE" "$TMP/unknown.txt" -o "$TMP/f.kiln"
check lenient 0 "warning: .*unknown.txt:20: GLOW" "$COMPILE" --lenient "$TMP/unknown.txt" -o "$TMP/f.kiln"
exit $fail
