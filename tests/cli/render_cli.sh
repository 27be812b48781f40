#!/bin/sh
# kiln-render at the command line: sizes it cannot hold refused up front (no abort), outputs checked
# before rendering, '-' for stdout, links written through, messages for bad numbers and wrong
# files, the exit codes (0, 1 bad input or failure, 2 usage), the CPU's warning for CUDA options,
# progress lines without a terminal, and what the EXR header and albedo layer hold. One behaviour
# per CASE. Usage: render_cli.sh CASE BUILD_DIR SOURCE_DIR
set -u
case_name=$1 build=$2 src=$3
render=$build/runtime/app/kiln-render
compile=$build/compiler/kiln-compile
work=$build/tests/cli/render_cli/$case_name
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
cp "$src/tests/data/golden_tiny.kiln" tiny.kiln || exit 1

fail() { echo "FAIL: $*"; exit 1; }
# expect_exit CODE COMMAND...: runs COMMAND (stdout to out.txt, stderr to err.txt), checks its status.
expect_exit() {
    want=$1; shift
    "$@" > out.txt 2> err.txt
    got=$?
    [ "$got" -eq "$want" ] || { cat out.txt err.txt; fail "exit $got (expected $want): $*"; }
}
expect_err() { grep -q -- "$1" err.txt || { cat err.txt; fail "no '$1' on stderr"; }; }
no_err() { ! grep -q -- "$1" err.txt || { cat err.txt; fail "'$1' on stderr"; }; }
mem_available_bytes() { awk '/^MemAvailable:/ { printf "%.0f", $2 * 1024 }' /proc/meminfo; }

case $case_name in
huge_film_refused) # a film larger than memory: exit 1 with the bytes, before any allocation
    # 65536x65536 on the CPU: 12-byte sums + 12-byte means + 6 bytes of PNG encoding per pixel.
    need=$(awk 'BEGIN { printf "%.0f", 65536 * 65536 * 30 }')
    avail=$(mem_available_bytes)
    if awk -v n="$need" -v a="$avail" 'BEGIN { exit !(a >= n) }'; then
        echo "SKIP: this machine has $avail bytes available, more than the $need of the big case"
        exit 0
    fi
    expect_exit 1 "$render" tiny.kiln --backend cpu --res 65536x65536 -o big.png
    expect_err "a 65536x65536 render on the CPU needs $need bytes"
    expect_err "bytes (.* GiB) are available (MemAvailable"
    no_err "bad_alloc"
    [ ! -e big.png ] || fail "an image was written"
    # Under a 2 GB address-space limit a 16384x16384 film (8 GiB) is refused the same way, whatever
    # the machine's memory.
    (ulimit -v 2000000 && "$render" tiny.kiln --backend cpu --res 16384x16384 -o big.png) > out.txt 2> err.txt
    [ $? -eq 1 ] || { cat err.txt; fail "a 16384x16384 film under ulimit -v did not exit 1"; }
    expect_err "needs .* bytes .*left under RLIMIT_AS"
    echo "film larger than memory: refused with the bytes: OK" ;;
tile_overflow) # a tile of 2^32-1 is a usage error; a tile larger than the image renders
    expect_exit 2 "$render" tiny.kiln --tile 4294967295 --res 16x16 -o t.png
    expect_err "--tile: must be a positive integer up to 65536"
    expect_exit 0 "$render" tiny.kiln -q --tile 65536 --res 16x16 --spp 1 -o t.png
    [ -s t.png ] || fail "no image for a tile larger than the image"
    echo "tile overflow: OK" ;;
stats_json_stdout) # --stats-json - is standard output, not a file named '-'
    expect_exit 0 "$render" tiny.kiln -q --res 8x8 --spp 1 -o s.png --stats-json -
    [ ! -e ./- ] || fail "a file named '-' was written"
    grep -q '"spp_rendered": 1' out.txt || { cat out.txt; fail "no statistics on stdout"; }
    expect_exit 0 "$render" tiny.kiln -q --res 8x8 --spp 1 -o s.png --stats --stats-json -
    head -n 1 out.txt | grep -q '^scene' || fail "--stats text does not come first"
    echo "--stats-json -: stdout: OK" ;;
outputs_refused_up_front) # folders and missing folders refused before the render starts
    mkdir outdir
    for args in "-o outdir" "-o outdir/../missing/x.png" "-o x.png --stats-json missing/s.json" \
                "-o x.png --checkpoint missing/c.ckpt" "-o x.png --aov albedo" ; do
        [ "$args" = "-o x.png --aov albedo" ] && mkdir -p x.albedo.png # the AOV's PNG is a folder
        # shellcheck disable=SC2086 # the arguments split on purpose
        expect_exit 1 "$render" tiny.kiln --res 8x8 --spp 1 $args
        grep -q "is a directory\|does not exist" err.txt || { cat err.txt; fail "$args: no reason given"; }
        no_err "progress:"
    done
    [ ! -e x.png ] && [ -z "$(ls outdir)" ] || fail "something was written"
    expect_exit 1 "$render" tiny.kiln -o tiny.kiln.png --stats-json tiny.kiln
    expect_err "is the input file"
    cmp -s tiny.kiln "$src/tests/data/golden_tiny.kiln" || fail "the scene was overwritten"
    echo "outputs refused up front: OK" ;;
output_through_link) # -o link.png writes the link's target and keeps the link
    echo old > real.png && ln -s real.png link.png
    expect_exit 0 "$render" tiny.kiln -q --res 8x8 --spp 1 -o link.png --stats-json stats.link
    [ -L link.png ] || fail "-o link.png replaced the link"
    head -c 4 real.png | grep -q PNG || fail "the link's target is not the PNG"
    ! ls -a | grep -q '\.tmp-' || fail "a temporary file was left"
    echo "-o through a link: OK" ;;
number_messages) # bad numbers say what the option takes, exit 2
    for args in "--spp 0|--spp: must be a positive integer up to 2147483647 (samples per pixel), got '0'" \
                "--spp -3|--spp: must be a positive integer" \
                "--depth 0|--depth: must be a positive integer" \
                "--seed -1|--seed: must be a non-negative integer up to 2147483647 (the random seed" \
                "--res 100000x100000|--res: each side must be at most 65536 pixels" \
                "--res 800|--res: must be WIDTHxHEIGHT" \
                "--threads -1|--threads: must be a non-negative integer up to 4096" \
                "--tile 0|--tile: must be a positive integer up to 65536" \
                "--time-limit -1|--time-limit: must be zero or a positive number of seconds" \
                "--checkpoint-every 0|--checkpoint-every: must be a positive number of seconds" \
                "--write-partial-images x|--write-partial-images: must be a positive number" \
                "--samples-per-wave 0|--samples-per-wave: must be a positive integer up to 1024" \
                "--gpus 0|--gpus: must be a positive integer up to 1024 (or all" \
                "--aov albedo,shiny|--aov: unknown AOV 'shiny' (albedo, normal, depth, material_id, metal_rough, bvh_heat, spp, or all)"; do
        opt=${args%%|*} message=${args#*|}
        # shellcheck disable=SC2086
        expect_exit 2 "$render" tiny.kiln -o x.png $opt
        expect_err "$message"
        no_err "1797693"
        no_err "Could not convert"
    done
    echo "number messages: OK" ;;
wrong_file_explained) # a JSON scene, a mesh or an image is named, with the tool that takes it
    cp "$src/scenes/cornell.json" scene.json
    expect_exit 1 "$render" scene.json -o x.png
    expect_err "scene.json: JSON text (a scene or a .gltf model), not a compiled .kiln file; compile a scene first: kiln-compile"
    printf 'ply\nformat ascii 1.0\nend_header\n' > mesh.kiln
    expect_exit 1 "$render" mesh.kiln -o x.png
    expect_err "mesh.kiln: a PLY mesh; kiln-render takes compiled .kiln files"
    printf '\211PNG\r\n\032\nrest' > picture.kiln
    expect_exit 1 "$render" picture.kiln -o x.png
    expect_err "picture.kiln: a PNG image"
    no_err "bad magic"
    echo "wrong files explained: OK" ;;
no_driver_message) # --backend cuda without a driver says so and points at --backend cpu
    if [ -e /proc/driver/nvidia/version ]; then echo "SKIP: an NVIDIA driver is loaded"; exit 0; fi
    expect_exit 1 "$render" tiny.kiln --backend cuda -o x.png
    grep -q "no NVIDIA driver was found\|built without the CUDA backend" err.txt || { cat err.txt; fail "no reason"; }
    expect_err "--backend cpu"
    no_err "insufficient for CUDA runtime"
    echo "no driver: OK" ;;
usage_exit_codes) # 2 for every command-line error, 0 for --help and --version
    expect_exit 2 "$render"
    expect_exit 2 "$render" tiny.kiln --no-such-option
    expect_exit 2 "$render" tiny.kiln --backend vulkan
    expect_exit 2 "$render" tiny.kiln -o x.jpg
    expect_exit 2 "$render" tiny.kiln a.kiln
    expect_exit 0 "$render" --help
    expect_exit 0 "$render" --version
    grep -q "^kiln-render [0-9.]* (commit [0-9a-z-]*)$" out.txt || { cat out.txt; fail "--version"; }
    expect_exit 1 "$render" missing.kiln -o x.png
    echo "usage exit codes: OK" ;;
cuda_options_warned_on_cpu) # CUDA-only options on the CPU: one warning line, the render goes on
    expect_exit 0 "$render" tiny.kiln -q --backend cpu --res 8x8 --spp 1 -o x.png --pipeline wavefront --gpu-bvh binary
    expect_err "warning: --pipeline, --gpu-bvh apply only to the CUDA backend; ignored on the CPU"
    [ "$(grep -c warning err.txt)" -eq 1 ] || fail "more than one warning line"
    expect_exit 0 "$render" tiny.kiln -q --backend cpu --res 8x8 --spp 1 -o x.png
    no_err "warning"
    echo "CUDA options warned on the CPU: OK" ;;
progress_without_terminal) # plain lines with an ETA; the 100 % line once
    expect_exit 0 "$render" tiny.kiln --backend cpu --res 32x32 --spp 64 -o x.png
    grep "^progress:" err.txt | head -n 1 | grep -q "ETA [0-9][0-9]:[0-9][0-9]" || { cat err.txt; fail "no ETA"; }
    [ "$(grep -c '(100%)' err.txt)" -eq 1 ] || { cat err.txt; fail "the 100% line is not printed once"; }
    ! grep -q "$(printf '\r')" err.txt || fail "carriage returns without a terminal"
    echo "progress without a terminal: OK" ;;
exr_metadata_and_albedo) # typed header attributes; the albedo layer in [0, 1], the light at 1
    command -v iinfo > /dev/null && command -v oiiotool > /dev/null || { echo "SKIP: no OpenImageIO tools"; exit 0; }
    expect_exit 0 "$compile" "$src/scenes/cornell.json" -o cornell.kiln
    expect_exit 0 "$render" cornell.kiln -q --res 40x40 --spp 2 --aov albedo -o c.exr
    iinfo -v c.exr > info.txt
    for key in "kiln:spp: 2" "kiln:spp_requested: 2" "kiln:seed: 0" "kiln:depth: 8" "kiln:russian_roulette: 1" \
               "kiln:rr_start_depth: 3" 'kiln:integrator: "path"' 'kiln:environment: "none"' 'kiln:backend: "cpu"' \
               'kiln:commit: "' "kiln:render_seconds: [0-9]"; do
        grep -q "$key" info.txt || { cat info.txt; fail "no $key in the EXR header"; }
    done
    oiiotool c.exr --ch albedo.R,albedo.G,albedo.B --printstats > stats.txt 2>&1
    grep "Stats Max:" stats.txt | grep -q "Max: 1.000000 1.000000 1.000000" || { cat stats.txt; fail "albedo max is not 1"; }
    grep "Stats Min:" stats.txt | grep -q "Min: 0.000000 0.000000 0.000000" || { cat stats.txt; fail "albedo min"; }
    echo "EXR metadata and albedo: OK" ;;
*) fail "unknown case $case_name" ;;
esac
