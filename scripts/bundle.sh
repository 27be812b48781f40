#!/usr/bin/env bash
# Packages kiln-render, kiln-compile and kiln-dump into a self-contained folder for a bare GPU
# machine: the binaries, every shared library they need beyond glibc (and the CUDA driver), the
# render benchmark script, the bench scene JSONs and the assets those scenes read. See docs/bench.md.
#
#   scripts/bundle.sh [--build DIR] [--out DIR] [--assets DIR] [--no-assets]
#
# Layout of the bundle (default dist/kiln):
#   bin/kiln-render, bin/kiln-compile, bin/kiln-dump   (wrappers where a binary needs lib/)
#   libexec/                                           (the real binaries behind the wrappers)
#   lib/                                               (libstdc++, libtinygltf, ... from ldd)
#   bench/render_bench.sh, scenes/bench/*.json, assets/..., BUILD_INFO, BENCH.md
set -euo pipefail
export LC_ALL=C

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=$root/build
OUT=$root/dist/kiln
ASSETS=$root/../shared/assets
WITH_ASSETS=1
while [ $# -gt 0 ]; do
    case "$1" in
    --build) BUILD=$2; shift ;;
    --out) OUT=$2; shift ;;
    --assets) ASSETS=$2; shift ;;
    --no-assets) WITH_ASSETS=0 ;;
    -h | --help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bundle.sh: unknown option '$1'" >&2; exit 2 ;;
    esac
    shift
done
die() { echo "bundle.sh: $*" >&2; exit 1; }

# The bundle's kiln-compile is kiln-compile-lite: the same compiler without OpenImageIO, whose
# runtime closure (~340 MiB) would not fit a device transfer. It compiles every geometry-only scene
# (the bench scenes); textured scenes and environment maps are compiled where the full one runs.
declare -A SRC=([kiln-render]=runtime/app/kiln-render [kiln-compile]=compiler/kiln-compile-lite
                [kiln-dump]=tools/kiln-dump)
cmake --build "$BUILD" --target kiln-compile-lite >/dev/null || die "cannot build kiln-compile-lite in $BUILD"
for t in "${!SRC[@]}"; do
    [ -x "$BUILD/${SRC[$t]}" ] || die "$BUILD/${SRC[$t]} not found (build first: scripts/build.sh)"
done

# Only ever delete a previous bundle, never an unrelated folder given as --out.
if [ -e "$OUT" ]; then
    [ -f "$OUT/BUILD_INFO" ] || [ -z "$(ls -A "$OUT")" ] || die "$OUT exists and is not a Kiln bundle"
    rm -rf "$OUT"
fi
mkdir -p "$OUT" && OUT=$(cd "$OUT" && pwd)
mkdir -p "$OUT/bin" "$OUT/lib" "$OUT/libexec" "$OUT/bench" "$OUT/scenes/bench"
: >"$OUT/BUILD_INFO" # marks the folder as a bundle, rewritten at the end

# glibc's own libraries (always present on the target) and the NVIDIA driver's are not copied.
system_lib() {
    case "$1" in
    linux-vdso.so* | linux-gate.so* | ld-linux*.so* | libc.so* | libm.so* | libmvec.so* | libpthread.so* | \
        libdl.so* | librt.so* | libutil.so* | libresolv.so* | libanl.so* | libcuda.so* | libnvidia-*.so*) return 0 ;;
    esac
    return 1
}
# Prints "name path" for every library ldd resolves; fails on "not found".
needed_libs() {
    local out
    out=$(ldd "$1") || die "ldd $1 failed"
    if grep -q "not found" <<<"$out"; then echo "$out" >&2; die "$1: a library is not found"; fi
    sed -n 's/^[[:space:]]*\([^[:space:]]*\) => \(\/[^[:space:]]*\) (.*$/\1 \2/p' <<<"$out"
}

PATCHELF=$(command -v patchelf || true)
for t in kiln-render kiln-compile kiln-dump; do
    bin=$BUILD/${SRC[$t]}
    own=0
    while read -r name path; do
        [ -n "$name" ] || continue
        system_lib "$name" && continue
        cp -L "$path" "$OUT/lib/$name"
        own=1
    done < <(needed_libs "$bin")
    if [ $own = 0 ]; then
        cp "$bin" "$OUT/bin/$t"
    elif [ -n "$PATCHELF" ]; then
        cp "$bin" "$OUT/bin/$t"
        # shellcheck disable=SC2016 # $ORIGIN is for the dynamic loader, not the shell
        "$PATCHELF" --set-rpath '$ORIGIN/../lib' "$OUT/bin/$t"
    else
        cp "$bin" "$OUT/libexec/$t"
        cat >"$OUT/bin/$t" <<EOF
#!/bin/sh
# Runs libexec/$t with the bundle's lib/ first on the library path.
here=\$(dirname "\$(readlink -f "\$0")")
LD_LIBRARY_PATH="\$here/../lib\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}" exec "\$here/../libexec/$t" "\$@"
EOF
        chmod +x "$OUT/bin/$t"
    fi
done
rmdir "$OUT/libexec" 2>/dev/null || true

# Check: every library resolves, and only to the bundle, glibc or the driver.
bad=0
for f in "$OUT"/bin/* "$OUT"/libexec/* "$OUT"/lib/*; do
    [ -f "$f" ] || continue
    head -c 4 "$f" | grep -q ELF || continue
    out=$(LD_LIBRARY_PATH="$OUT/lib" ldd "$f" 2>&1) || true
    if grep -q "not found" <<<"$out"; then echo "$f:"; grep "not found" <<<"$out"; bad=1; fi
    while read -r name path; do
        [ -n "$name" ] || continue
        case "$path" in "$OUT"/lib/*) continue ;; esac
        system_lib "$name" || { echo "$f: $name resolves outside the bundle ($path)"; bad=1; }
    done < <(sed -n 's/^[[:space:]]*\([^[:space:]]*\) => \(\/[^[:space:]]*\) (.*$/\1 \2/p' <<<"$out")
done
[ $bad = 0 ] || die "library check failed"
for t in kiln-render kiln-compile kiln-dump; do
    env -u LD_LIBRARY_PATH "$OUT/bin/$t" --help >/dev/null 2>&1 || die "$OUT/bin/$t --help does not run"
done

# The benchmark script, the bench scenes and the assets they read.
cp "$root"/bench/*.sh "$OUT/bench/"
cp "$root"/scenes/bench/*.json "$OUT/scenes/bench/"
cp "$root/docs/bench.md" "$OUT/BENCH.md"
if [ $WITH_ASSETS = 1 ]; then
    [ -d "$ASSETS" ] || die "assets folder '$ASSETS' not found (use --assets or --no-assets)"
    mkdir -p "$OUT/assets"
    # Each mesh's whole folder (a glTF's buffers and every licence/source note travel with it).
    dirs=$(grep -ho '"\.\./\.\./\.\./shared/assets/[^"]*"' "$root"/scenes/bench/*.json |
        sed 's|^"\.\./\.\./\.\./shared/assets/||; s|"$||; s|/[^/]*$||' | sort -u)
    for d in $dirs seed-scenes/scenes; do
        (cd "$ASSETS" && cp -r --parents "$d" "$OUT/assets/")
    done
    (cd "$ASSETS" && cp --parents seed-scenes/reference/cornell_reference.json seed-scenes/reference/NOTES.md \
        seed-scenes/LICENSES.md "$OUT/assets/")
    for f in README.md meshes/common-3d-test-models-README.md; do
        [ -f "$ASSETS/$f" ] && (cd "$ASSETS" && cp --parents "$f" "$OUT/assets/")
    done
fi

{
    echo "commit $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)$(git -C "$root" diff --quiet HEAD 2>/dev/null || echo ' + uncommitted changes')"
    echo "bundled $(date -u +%FT%TZ) on $(uname -m), glibc $(getconf GNU_LIBC_VERSION 2>/dev/null | cut -d' ' -f2)"
    echo "build $BUILD ($(sed -n 's/^CMAKE_BUILD_TYPE:[^=]*=//p' "$BUILD/CMakeCache.txt" 2>/dev/null))"
    "$OUT/bin/kiln-render" --version 2>&1 | tr '\n' ' '
    echo
} >"$OUT/BUILD_INFO"

echo "bundle: $OUT"
du -sh "$OUT" | sed "s/^/  /"
for d in "$OUT"/*; do du -sh "$d"; done | sed "s/^/    /"
for t in kiln-render kiln-compile kiln-dump; do
    if [ -f "$OUT/libexec/$t" ]; then echo "  $t: wrapper -> libexec/$t"; else echo "  $t: direct"; fi
done
echo "  libraries:" "$OUT"/lib/*
