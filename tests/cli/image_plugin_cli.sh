#!/bin/sh
# kiln-compile's image decoder plugin (libkiln_image_oiio.so, compiler/image_plugin_abi.h):
# kiln-compile does not link OpenImageIO, loads it for an image the cache does not hold and not
# for one it does, finds the plugin next to itself or in ../lib (the bundle layout), and names the
# image file when the plugin is missing, not a shared library, or not a Kiln plugin.
# Usage: image_plugin_cli.sh BUILD_DIR SOURCE_DIR
set -u
build=$1 src=$2
compile=$build/compiler/kiln-compile
plugin=$build/compiler/libkiln_image_oiio.so
work=$build/tests/cli/image_plugin_cli
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
cp "$src/scenes/instancing/tetra_room.json" "$src/scenes/instancing/tetra.obj" "$src/scenes/instancing/quad.obj" \
   "$src/tests/data/scenes/env_placeholder.hdr" . || exit 1
export KILN_CACHE_DIR="$work/cache"
export SOURCE_DATE_EPOCH=0

fail() { echo "FAIL: $*"; exit 1; }
expect_exit() {
    want=$1; shift
    "$@" > out.txt 2>&1
    got=$?
    [ "$got" -eq "$want" ] || { cat out.txt; fail "exit $got (expected $want): $*"; }
}
expect_text() { grep -q -- "$1" out.txt || { cat out.txt; fail "no '$1' in the output"; }; }
# loads_oiio: whether the last run (LD_DEBUG=files in out.txt) loaded OpenImageIO.
loads_oiio() { grep -q "file=libOpenImageIO" out.txt; }

[ -f "$plugin" ] || fail "$plugin not built"
ldd "$compile" > out.txt 2>&1 || fail "ldd $compile failed"
if grep -q OpenImageIO out.txt; then cat out.txt; fail "kiln-compile links OpenImageIO"; fi

# An environment map not in the cache loads the plugin; the same compile again, warm, does not.
LD_DEBUG=files expect_exit 0 "$compile" tetra_room.json --env env_placeholder.hdr -o cold.kiln
loads_oiio || fail "the cold compile did not load OpenImageIO (LD_DEBUG=files)"
LD_DEBUG=files expect_exit 0 "$compile" tetra_room.json --env env_placeholder.hdr -o warm.kiln
loads_oiio && fail "the warm compile loaded OpenImageIO"
cmp -s cold.kiln warm.kiln || fail "warm and cold files differ"
expect_exit 0 "$compile" tetra_room.json --env env_placeholder.hdr --no-cache -o nocache.kiln
cmp -s cold.kiln nocache.kiln || fail "--no-cache and cold files differ"

# The bundle layout: the executable in libexec/, the plugin in lib/.
mkdir -p bundle/libexec bundle/lib && cp "$compile" bundle/libexec/ && cp "$plugin" bundle/lib/ || exit 1
expect_exit 0 bundle/libexec/kiln-compile tetra_room.json --env env_placeholder.hdr --no-cache -o bundle.kiln
cmp -s cold.kiln bundle.kiln || fail "the bundle layout's file differs"

# Without the plugin: geometry compiles, an image is an error naming the file; nothing is written.
mkdir -p alone && cp "$compile" alone/ || exit 1
expect_exit 0 alone/kiln-compile tetra_room.json --no-cache -o geometry.kiln
expect_exit 1 alone/kiln-compile tetra_room.json --env env_placeholder.hdr --no-cache -o missing.kiln
expect_text "env_placeholder.hdr: cannot read environment map: the image decoder plugin is missing: looked for"
expect_text "alone/libkiln_image_oiio.so"
[ -e missing.kiln ] && fail "a failed compile wrote missing.kiln"

# A plugin file that is not a shared library, and a shared library that is not a Kiln plugin.
echo "not a library" > alone/libkiln_image_oiio.so
expect_exit 1 alone/kiln-compile tetra_room.json --env env_placeholder.hdr --no-cache -o broken.kiln
expect_text "env_placeholder.hdr: cannot read environment map: cannot load the image decoder plugin"
other=$(ldd "$compile" | sed -n 's/^[[:space:]]*libgcc_s[^ ]* => \([^ ]*\) .*/\1/p')
[ -n "$other" ] || fail "libgcc_s not found in ldd's output"
cp "$other" alone/libkiln_image_oiio.so || exit 1
expect_exit 1 alone/kiln-compile tetra_room.json --env env_placeholder.hdr --no-cache -o foreign.kiln
expect_text "is not a Kiln image decoder plugin (no kiln_image_decoder_plugin)"
[ -e broken.kiln ] || [ -e foreign.kiln ] && fail "a failed compile wrote its output"
echo "image_plugin_cli: OK"
