#!/bin/sh
# kiln-compile's compile cache at the command line (issue 18 part 2): parallel compiles sharing one
# cache folder, eviction under --cache-size, --cache-info, --no-cache and the option errors, and an
# unusable default folder. One behaviour per CASE.
# Usage: compile_cache_cli.sh CASE BUILD_DIR SOURCE_DIR
set -u
case_name=$1 build=$2 src=$3
compile=$build/compiler/kiln-compile
work=$build/tests/cli/compile_cache_cli/$case_name
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
cp "$src/scenes/instancing/tetra_room.json" "$src/scenes/instancing/tetra.obj" "$src/scenes/instancing/quad.obj" \
   "$src/tests/data/scenes/env_placeholder.hdr" . || exit 1
# Never the user's cache: every case names its folder or sets the variables itself.
export KILN_CACHE_DIR="$work/default-cache"
# Reproducible files (BvhInfo::build_seconds 0): compiles that each built their own trees compare equal.
export SOURCE_DATE_EPOCH=0

fail() { echo "FAIL: $*"; exit 1; }
expect_exit() {
    want=$1; shift
    "$@" > out.txt 2>&1
    got=$?
    [ "$got" -eq "$want" ] || { cat out.txt; fail "exit $got (expected $want): $*"; }
}
expect_text() { grep -q -- "$1" "${2:-out.txt}" || { cat "${2:-out.txt}"; fail "no '$1' in ${2:-out.txt}"; }; }
# cache_count FIELD FILE: the number before FIELD on the -v "cache:" line (hits, misses, stored, evicted).
cache_count() { sed -n "s/.*cache: .*[^0-9]\([0-9][0-9]*\) $1.*/\1/p; s/.*cache: \([0-9][0-9]*\) $1.*/\1/p" "$2" | head -n 1; }
# parallel N LABEL ARGS...: N compiles at once to LABEL.I.kiln, each log in LABEL.I.txt; all must succeed.
parallel() {
    n=$1 label=$2; shift 2
    pids=""
    i=1
    while [ $i -le "$n" ]; do
        "$compile" tetra_room.json --env env_placeholder.hdr -v "$@" -o "$label.$i.kiln" > "$label.$i.txt" 2>&1 &
        pids="$pids $!"
        i=$((i + 1))
    done
    for p in $pids; do wait "$p" || fail "a parallel compile failed: $(cat "$label".*.txt)"; done
}
same_files() { # every file equals the first
    first=$1; shift
    for f in "$@"; do cmp -s "$first" "$f" || fail "$f differs from $first"; done
}
no_warnings() { for f in "$@"; do ! grep -q "warning" "$f" || { cat "$f"; fail "a warning in $f"; }; done; }

case $case_name in
parallel) # 6 compiles on one empty folder, then 6 on the warm one: the same file, no bad entry
    "$compile" tetra_room.json --env env_placeholder.hdr --no-cache -o reference.kiln > ref.txt 2>&1 || fail "$(cat ref.txt)"
    parallel 6 cold --cache shared
    same_files reference.kiln cold.*.kiln
    no_warnings cold.*.txt
    parallel 6 warm --cache shared
    same_files reference.kiln warm.*.kiln
    no_warnings warm.*.txt
    for f in warm.*.txt; do [ "$(cache_count misses "$f")" = 0 ] || { cat "$f"; fail "a warm compile missed"; }; done
    expect_exit 0 "$compile" --cache-info --cache shared
    ! grep -q "temporary files" out.txt || { cat out.txt; fail "temporary files left behind"; }
    echo "6 parallel compiles cold and warm on one cache: identical outputs, no bad entries: OK" ;;
eviction) # a limit of half the scene's entries: kept under it, also with 4 compiles evicting at once
    expect_exit 0 "$compile" tetra_room.json --env env_placeholder.hdr -v --cache big -o a.kiln
    total=$(find big -name '*.entry' -exec cat {} + | wc -c)
    limit=$((total / 2))
    parallel 4 small --cache small --cache-size "$limit"
    same_files a.kiln small.*.kiln
    no_warnings small.*.txt
    entries=$(find small -name '*.entry' -exec cat {} + | wc -c)
    [ "$entries" -le "$limit" ] || fail "the entries hold $entries bytes, over the $limit limit"
    evicted=0
    for f in small.*.txt; do evicted=$((evicted + $(cache_count evicted "$f"))); done
    [ "$evicted" -gt 0 ] || { cat small.1.txt; fail "nothing was evicted under --cache-size $limit"; }
    echo "eviction: entries of $entries bytes under --cache-size $limit (the scene's take $total), $evicted evicted: OK" ;;
info_and_options) # --cache-info summary, --no-cache, and usage errors exit 2
    expect_exit 0 "$compile" tetra_room.json --cache c -o a.kiln -v
    expect_text "cache: 0 hits, 7 misses (0 rebuilt), 7 stored"
    expect_exit 0 "$compile" --cache-info --cache c
    expect_text "compile cache c (format v3)"
    expect_text "7 entries"
    expect_text "world-tree *1 entries"
    expect_text "blas-tree *2 entries"
    expect_text "mesh-triangles *2 entries"
    expect_text "blas-sections *2 entries"
    # Warm: the world tree and each mesh as the file stores it; their rows and trees are not read.
    expect_exit 0 "$compile" tetra_room.json --cache c -o warm.kiln -v
    expect_text "cache: 3 hits, 0 misses (0 rebuilt), 0 stored"
    cmp -s a.kiln warm.kiln || fail "the warm compile wrote another file"
    expect_exit 0 "$compile" tetra_room.json --no-cache -o b.kiln -v
    expect_text "cache: none"
    cmp -s a.kiln b.kiln || fail "--no-cache wrote another file"
    expect_exit 0 "$compile" tetra_room.json -o c.kiln -v # the default folder: $KILN_CACHE_DIR
    expect_text "in $KILN_CACHE_DIR"
    expect_exit 2 "$compile" tetra_room.json --no-cache --cache c -o d.kiln
    expect_exit 2 "$compile" tetra_room.json --cache-size lots -o d.kiln
    expect_exit 2 "$compile" --cache-info tetra_room.json
    [ ! -e d.kiln ] || fail "a usage error wrote an output"
    echo "cache info and options: OK" ;;
unusable_default) # HOME under a regular file: one warning, the same output as without a cache
    unset KILN_CACHE_DIR XDG_CACHE_HOME
    echo x > not-a-folder
    HOME="$work/not-a-folder" "$compile" tetra_room.json -o a.kiln > out.txt 2>&1 || { cat out.txt; fail "the compile failed"; }
    [ "$(grep -c "warning: cannot use the compile cache" out.txt)" = 1 ] || { cat out.txt; fail "expected one warning"; }
    "$compile" tetra_room.json --no-cache -o b.kiln > out2.txt 2>&1 || fail "$(cat out2.txt)"
    cmp -s a.kiln b.kiln || fail "the output differs from --no-cache"
    echo "unusable default cache: one warning, same output: OK" ;;
*) fail "unknown case $case_name" ;;
esac
