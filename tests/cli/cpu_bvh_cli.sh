#!/bin/sh
# kiln-render --cpu-bvh: wide (the default) and reference render the same pixels, on a single-level
# file and on an instanced one; a bad value exits 2 and writes nothing.
# Usage: cpu_bvh_cli.sh BUILD_DIR SOURCE_DIR
set -u
build=$1 src=$2
render=$build/runtime/app/kiln-render
compile=$build/compiler/kiln-compile
work=$build/tests/cli/cpu_bvh_cli
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "FAIL: $*"; exit 1; }

cp "$src/tests/data/golden_tiny.kiln" tiny.kiln || exit 1
"$compile" "$src/scenes/instancing/tetra_room.json" -o room.kiln > /dev/null 2>&1 || fail "compile tetra_room"
for scene in tiny room; do
    for bvh in default wide reference; do
        opt="--cpu-bvh $bvh"
        [ "$bvh" = default ] && opt=""
        # shellcheck disable=SC2086
        "$render" $scene.kiln -q --backend cpu --res 32x32 --spp 2 --seed 5 $opt -o "$scene-$bvh.png" 2> err.txt ||
            { cat err.txt; fail "$scene with --cpu-bvh $bvh"; }
    done
    cmp -s "$scene-default.png" "$scene-reference.png" || fail "$scene: default image differs from --cpu-bvh reference"
    cmp -s "$scene-wide.png" "$scene-reference.png" || fail "$scene: --cpu-bvh wide image differs from reference"
done
"$render" tiny.kiln -q --backend cpu --res 8x8 --spp 1 --cpu-bvh octree -o bad.png > out.txt 2> err.txt
[ $? -eq 2 ] || { cat err.txt; fail "--cpu-bvh octree did not exit 2"; }
grep -q -- "--cpu-bvh" err.txt || { cat err.txt; fail "the message does not name --cpu-bvh"; }
[ ! -e bad.png ] || fail "an image was written for a usage error"
echo "cpu_bvh_cli: OK"
