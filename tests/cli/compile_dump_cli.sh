#!/bin/sh
# kiln-compile and kiln-dump at the command line: where outputs may go (never over the input, never
# a folder, through links, into pipes), what a wrong kind of input is told, the exit codes (0, 1
# bad input or failure, 2 usage) and kiln-compile --json. One behaviour per CASE.
# Usage: compile_dump_cli.sh CASE BUILD_DIR SOURCE_DIR [PYTHON]
set -u
case_name=$1 build=$2 src=$3 python=${4:-}
compile=$build/compiler/kiln-compile
dump=$build/tools/kiln-dump
work=$build/tests/cli/compile_dump_cli/$case_name
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
scenes=$src/tests/data/scenes
cp "$scenes/good_variants.json" scene.json && cp -r "$scenes/meshes" "$scenes/env_placeholder.hdr" . || exit 1

fail() { echo "FAIL: $*"; exit 1; }
# expect_exit CODE COMMAND...: runs COMMAND (stdout and stderr to out.txt), checks its exit status.
expect_exit() {
    want=$1; shift
    "$@" > out.txt 2>&1
    got=$?
    [ "$got" -eq "$want" ] || { cat out.txt; fail "exit $got (expected $want): $*"; }
}
expect_text() { grep -q -- "$1" out.txt || { cat out.txt; fail "no '$1' in the output"; }; }
no_temporaries() { ! ls -a "${1:-.}" | grep -q '\.tmp-' || fail "a temporary file was left in ${1:-.}"; }

case $case_name in
output_is_input) # refused before any work, the scene byte for byte intact, also through a link
    cp scene.json original.json
    ln -s scene.json alias.json
    for out in scene.json ./scene.json alias.json; do
        expect_exit 1 "$compile" scene.json -o "$out"
        expect_text "-o $out: is the input file scene.json"
        cmp -s scene.json original.json || fail "-o $out changed the scene"
    done
    [ -L alias.json ] || fail "the link was replaced"
    expect_exit 1 "$compile" scene.json --env env_placeholder.hdr -o env_placeholder.hdr
    expect_text "is the input file env_placeholder.hdr"
    cp "$src/tests/data/golden_tiny.kiln" tiny.kiln
    expect_exit 1 "$dump" tiny.kiln --export-triangles tiny.kiln
    expect_text "is the input file tiny.kiln"
    cmp -s tiny.kiln "$src/tests/data/golden_tiny.kiln" || fail "kiln-dump changed its input"
    echo "output is input: refused, inputs intact: OK" ;;
output_dir_fails_fast) # a folder as output: a clear message before compiling (no stage timings)
    mkdir outdir
    expect_exit 1 "$compile" scene.json -v -o outdir
    expect_text "-o outdir: is a directory"
    ! grep -q "parse + import" out.txt || fail "the compile ran before the output was refused"
    [ -z "$(ls outdir)" ] || fail "something was written into the folder"
    expect_exit 1 "$compile" scene.json -o missing/out.kiln
    expect_text "the folder missing does not exist"
    expect_exit 1 "$dump" "$src/tests/data/golden_tiny.kiln" --export-triangles outdir
    expect_text "--export-triangles outdir: is a directory"
    echo "output folder: refused up front: OK" ;;
output_through_link_and_fifo) # a link is written through and kept; a FIFO is written, not replaced
    echo old > real.kiln && ln -s real.kiln link.kiln
    expect_exit 0 "$compile" scene.json -o link.kiln
    [ -L link.kiln ] || fail "-o link.kiln replaced the link"
    expect_exit 0 "$dump" real.kiln --sections
    ln -s made.kiln dangling.kiln
    expect_exit 0 "$compile" scene.json -o dangling.kiln
    [ -L dangling.kiln ] && [ -s made.kiln ] || fail "a dangling link did not create its target"
    mkfifo pipe.kiln
    cat pipe.kiln > from_pipe.kiln & reader=$!
    expect_exit 0 "$compile" scene.json -o pipe.kiln
    wait $reader
    [ -p pipe.kiln ] || fail "the FIFO was replaced"
    # A whole .kiln came through (not byte-compared: BvhInfo holds the build time).
    expect_exit 0 "$dump" from_pipe.kiln --sections
    "$compile" scene.json -o /dev/stdout 2> stderr.txt | cat > stdout.kiln
    expect_exit 0 "$dump" stdout.kiln --sections # the .kiln and nothing else on stdout
    grep -q "wrote /dev/stdout" stderr.txt || fail "the 'wrote' line did not go to stderr"
    expect_exit 0 "$dump" made.kiln --export-triangles tris.link
    ln -s tris.bin tris2.link
    expect_exit 0 "$dump" made.kiln --export-triangles tris2.link
    [ -L tris2.link ] && [ -s tris.bin ] || fail "--export-triangles did not write through the link"
    no_temporaries
    echo "links kept, FIFO and stdout written directly: OK" ;;
wrong_input_kind) # told what the file is, by content whatever its name
    cp "$src/tests/data/golden_tiny.kiln" tiny.kiln && cp tiny.kiln renamed.json
    for f in tiny.kiln renamed.json; do
        expect_exit 1 "$compile" "$f" -o x.kiln
        expect_text "$f: this is a compiled .kiln file; render it with kiln-render or inspect it with kiln-dump"
    done
    cp meshes/tetra.ply mesh.json
    expect_exit 1 "$compile" mesh.json -o x.kiln
    expect_text "mesh.json: this is a mesh file (a PLY mesh)"
    printf '\211PNG\r\n\032\nrest' > picture.json
    expect_exit 1 "$compile" picture.json -o x.kiln
    expect_text "picture.json: this is a PNG image, not a scene"
    [ ! -e x.kiln ] || fail "an output was written"
    expect_exit 1 "$dump" scene.json
    expect_text "scene.json: this is JSON text .*compile the scene first"
    expect_exit 1 "$dump" meshes/tetra.ply
    expect_text "tetra.ply: this is a PLY mesh, not a .kiln file"
    echo "wrong kinds of input explained: OK" ;;
usage_exit_codes) # every command-line error exits 2; --help and --version 0
    expect_exit 2 "$compile" --no-such-option scene.json
    expect_exit 2 "$compile" missing.json
    expect_exit 2 "$compile" scene.json --bvh-bins 1
    expect_exit 2 "$compile" scene.json --bvh nonsense
    expect_exit 2 "$compile"
    expect_exit 0 "$compile" --help
    expect_exit 0 "$compile" --version
    expect_text "kiln-compile [0-9.]* (writes .kiln format [0-9]*\.[0-9]*)"
    expect_exit 2 "$dump"
    expect_exit 2 "$dump" --no-such-option "$src/tests/data/golden_tiny.kiln"
    expect_exit 2 "$dump" a.kiln b.kiln
    expect_exit 0 "$dump" --help
    expect_exit 1 "$dump" missing.kiln
    echo "usage errors exit 2: OK" ;;
dump_version)
    expect_exit 0 "$dump" --version
    expect_text "^kiln-dump [0-9][0-9.]* (reads .kiln format [0-9]*\.x, knows up to [0-9]*\.[0-9]*)$"
    echo "kiln-dump --version: OK" ;;
json_summary) # --json: one JSON document on stdout with the documented keys; the rest on stderr
    [ -n "$python" ] || { echo "SKIP: no Python to parse the JSON"; exit 0; }
    expect_exit 0 "$compile" scene.json --json -v -o out.kiln
    "$compile" scene.json --json -v -o out.kiln > summary.json 2> stderr.txt || fail "compile failed"
    grep -q "parse + import" stderr.txt || fail "-v did not go to stderr with --json"
    "$python" - summary.json << 'PY' || fail "the summary is not what docs/kiln-compile.md says"
import json, os, sys
s = json.load(open(sys.argv[1]))
assert s["schema"] == "kiln-compile/1" and s["ok"] is True, s
assert s["output"]["path"] == "out.kiln" and s["output"]["bytes"] == os.path.getsize("out.kiln"), s["output"]
c = s["counts"]
assert set(c) == {"triangles", "dropped_triangles", "analytic", "materials", "lights", "environments", "textures",
                  "instances", "unique_meshes", "stored_triangles", "effective_triangles"}, c
assert c["instances"] == 0 and c["unique_meshes"] == 0 and c["stored_triangles"] == c["effective_triangles"] == 4, c
assert c["triangles"] == 4 and c["analytic"] == 2 and c["materials"] == 3 and c["environments"] == 1, c
b = s["bvh"]
assert b["builder"] == "binned" and b["nodes"] > 0 and b["depth"] > 0 and b["sah_cost"] > 0, b
assert b["epo"] is None and b["wide_nodes"] > 0, b
assert [st["name"] for st in s["stages"]][0] == "parse + import" and s["total_seconds"] >= 0, s["stages"]
assert s["peak_rss_mib"] > 0 and any("COMMENT" in w for w in s["warnings"]), s
PY
    "$compile" scene.json --json --epo -o out.kiln > epo.json 2> /dev/null || fail "compile --epo failed"
    "$python" -c 'import json, sys; e = json.load(open(sys.argv[1]))["bvh"]["epo"]; assert isinstance(e, (int, float)) and e >= 0, e' epo.json ||
        fail "--epo did not fill bvh.epo"
    cp "$scenes/txt/student_extensions.txt" "$scenes/txt/tetra.obj" .
    "$compile" student_extensions.txt --to-json --json > to_json.json 2> /dev/null || fail "--to-json failed"
    "$python" -c 'import json, sys; s = json.load(open(sys.argv[1])); assert s["ok"] and s["output"]["path"] == "student_extensions.json" and "counts" not in s, s' to_json.json ||
        fail "the --to-json summary is wrong"
    echo "kiln-compile --json summary: OK" ;;
json_failure) # a failed compile with --json: ok false, the error and the warnings, exit 1
    [ -n "$python" ] || { echo "SKIP: no Python to parse the JSON"; exit 0; }
    sed 's/"material": "white"/"material": "nonexistent"/' scene.json > bad.json
    "$compile" bad.json --json -o bad.kiln > failure.json 2> /dev/null
    rc=$?
    [ $rc -eq 1 ] || fail "exit $rc (expected 1)"
    [ ! -e bad.kiln ] || fail "a failed compile left an output"
    "$python" - failure.json << 'PY' || fail "the failure summary is wrong"
import json, sys
s = json.load(open(sys.argv[1]))
assert s["schema"] == "kiln-compile/1" and s["ok"] is False and "bad.json" in s["error"], s
assert isinstance(s["warnings"], list), s
PY
    # A message quoting bytes that are not UTF-8 (a mesh path) still gives one parseable document.
    printf '{"Camera": {"RES": [8, 8], "FOVY": 45, "ITERATIONS": 1, "DEPTH": 2, "EYE": [0, 0, 5], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]}, "Objects": [{"TYPE": "mesh", "FILE": "m\377\376.obj"}]}' > latin1.json
    "$compile" latin1.json --json -o latin1.kiln > latin1_out.json 2> /dev/null
    rc=$?
    [ $rc -eq 1 ] || fail "invalid UTF-8 in a message: exit $rc (expected 1)"
    "$python" -c 'import json, sys; s = json.load(open(sys.argv[1])); assert not s["ok"] and "\ufffd" in s["error"], s' latin1_out.json ||
        fail "invalid UTF-8 in a message broke the JSON failure summary"
    mkdir outdir
    "$compile" scene.json --json -o outdir > refused.json 2> /dev/null
    [ $? -eq 1 ] || fail "a refused output did not exit 1"
    "$python" -c 'import json, sys; s = json.load(open(sys.argv[1])); assert not s["ok"] and "is a directory" in s["error"], s' refused.json ||
        fail "the refusal is not a JSON failure"
    expect_exit 2 "$compile" scene.json --json -o /dev/stdout
    expect_text "--json prints on stdout"
    echo "kiln-compile --json failure: OK" ;;
*) fail "unknown case $case_name" ;;
esac
