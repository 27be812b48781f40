#!/usr/bin/env bash
# End to end through the command-line tools: every seed scene compiles with kiln-compile (the one
# whose mesh is absent fails with the missing-file error), kiln-dump describes each, and kiln-render
# renders each to a small PNG. Usage: seed_scenes.sh BUILD_DIR ASSETS_DIR
set -uo pipefail
BUILD=$1
ASSETS=$2
if [ ! -d "$ASSETS/seed-scenes" ]; then
    echo "SKIP: shared assets not found at $ASSETS"
    exit 0
fi
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
fail=0
for scene in "$ASSETS"/seed-scenes/scenes/*.json "$ASSETS"/seed-scenes/reference/*.json; do
    name=$(basename "$scene" .json)
    out="$TMP/$name.kiln"
    if ! "$BUILD/compiler/kiln-compile" "$scene" -o "$out" > "$TMP/compile.log" 2>&1; then
        if [ "$name" = matGLTF ] && grep -q "MetalRoughSpheres0.bin" "$TMP/compile.log"; then
            [ -e "$out" ] && { echo "FAIL $name: a failed compile left $out"; fail=1; }
            echo "ok   $name: refused as expected: $(grep error "$TMP/compile.log" | head -1)"
            continue
        fi
        echo "FAIL $name: kiln-compile failed"; cat "$TMP/compile.log"; fail=1; continue
    fi
    if ! "$BUILD/tools/kiln-dump" "$out" > "$TMP/dump.txt" 2>&1 || ! grep -q "BVH" "$TMP/dump.txt"; then
        echo "FAIL $name: kiln-dump"; cat "$TMP/dump.txt"; fail=1; continue
    fi
    if ! "$BUILD/runtime/app/kiln-render" "$out" --backend cpu --res 32x32 --spp 2 --quiet \
            -o "$TMP/$name.png" > "$TMP/render.log" 2>&1 || [ ! -s "$TMP/$name.png" ]; then
        echo "FAIL $name: kiln-render"; cat "$TMP/render.log"; fail=1; continue
    fi
    echo "ok   $name: $(grep -i -m1 "triangles" "$TMP/dump.txt" | tr -s ' ')"
done
exit $fail
