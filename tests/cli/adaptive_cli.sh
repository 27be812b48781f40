#!/bin/sh
# kiln-render --target-noise at the command line (docs/kiln-render.md, "Adaptive sampling"): option
# errors exit 2; the same seed gives the same pixels and per-pixel counts with 1 or 2 threads (either
# --adaptive-goal: mean, mean-samples, pixel); the spp AOV and the --stats / --stats-json distribution; a render checkpointed at
# 64 spp and resumed to 256 equals an uninterrupted 256 (either goal); checkpoints of another layout
# version, without the adaptive state or of the other goal are refused. One behaviour per CASE.
# Usage: adaptive_cli.sh CASE BUILD_DIR SOURCE_DIR
set -u
case_name=$1 build=$2 src=$3
render=$build/runtime/app/kiln-render
work=$build/tests/cli/adaptive_cli/$case_name
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
cp "$src/tests/data/golden_tiny.kiln" tiny.kiln || exit 1

fail() { echo "FAIL: $*"; exit 1; }
expect_exit() {
    want=$1; shift
    "$@" > out.txt 2> err.txt
    got=$?
    [ "$got" -eq "$want" ] || { cat out.txt err.txt; fail "exit $got (expected $want): $*"; }
}
expect_err() { grep -q -- "$1" err.txt || { cat err.txt; fail "no '$1' on stderr"; }; }
need_idiff() { command -v idiff > /dev/null || { echo "SKIP: idiff (openimageio-tools) not installed"; exit 0; }; }
same_pixels() { idiff -fail 0 -warn 0 "$1" "$2" > idiff.txt 2>&1 || { cat idiff.txt; fail "$1 and $2 differ"; }; }
A="tiny.kiln --backend cpu --res 32x24 --seed 4 -q"

case $case_name in
option_errors) # every misuse is a usage error (2) that says what is expected
    for args in "--target-noise 0|--target-noise: must be a relative error above 0 and at most 1" \
                "--target-noise 2|--target-noise: must be a relative error above 0 and at most 1" \
                "--target-noise nan|--target-noise: must be a relative error" \
                "--target-noise 0.05 --min-spp 1|--min-spp: must be an integer from 2 to" \
                "--min-spp 8|--min-spp applies only with --target-noise" \
                "--adaptive-goal pixel|--adaptive-goal applies only with --target-noise" \
                "--target-noise 0.05 --adaptive-goal median|--adaptive-goal: median not in {mean,mean-samples,pixel}" \
                "--target-noise 0.05 --spp 32 --min-spp 64|--min-spp 64 is more than the 32 spp upper bound" \
                "--target-noise 0.05 --gpus 2|--target-noise: adaptive sampling runs on one device in one process"; do
        opt=${args%%|*} message=${args#*|}
        # shellcheck disable=SC2086
        expect_exit 2 "$render" tiny.kiln --backend cpu -o x.png $opt
        expect_err "$message"
        [ ! -e x.png ] || fail "an image was written for: $opt"
    done
    echo "option errors: OK" ;;
deterministic) # same seed: same pixels and counts, 1 or 2 threads, either goal; some pixels stop early
    need_idiff
    # Each goal's target puts some pixels at --min-spp and some at --spp (the mean goal's E is an
    # image mean: it needs a lower one for that).
    for goal in mean mean-samples pixel; do
        target=0.1
        [ "$goal" != pixel ] && target=0.05
        G="--adaptive-goal $goal --target-noise $target"
        # shellcheck disable=SC2086
        expect_exit 0 "$render" $A --spp 200 $G --aov spp --threads 1 -o one-$goal.exr
        # shellcheck disable=SC2086
        expect_exit 0 "$render" $A --spp 200 $G --aov spp --threads 2 --tile 5 -o two-$goal.exr
        same_pixels one-$goal.exr two-$goal.exr
        oiiotool one-$goal.exr --ch spp.count --printstats > stats.txt 2>&1
        grep -q "Stats Min: 16" stats.txt || { cat stats.txt; fail "$goal: no pixel stopped at --min-spp (16)"; }
        grep -q "Stats Max: 200" stats.txt || { cat stats.txt; fail "$goal: no pixel reached --spp"; }
    done
    # The goals allocate differently: the counts differ (mean against mean-samples: the cost).
    idiff -fail 0 -warn 0 one-mean.exr one-pixel.exr > /dev/null 2>&1 && fail "mean and pixel gave the same counts"
    idiff -fail 0 -warn 0 one-mean.exr one-mean-samples.exr > /dev/null 2>&1 &&
        fail "mean and mean-samples gave the same counts"
    echo "deterministic: OK" ;;
stats_and_aov) # --stats and --stats-json carry the distribution; PNG output gets an spp image
    # shellcheck disable=SC2086
    expect_exit 0 "$render" $A --spp 128 --target-noise 0.1 --min-spp 24 --aov spp --stats --stats-json s.json -o x.png
    grep -q "^adaptive         target noise 0.1, min spp 24, goal mean$" out.txt || { cat out.txt; fail "no adaptive line"; }
    grep -q "^spp per pixel    min 24, mean [0-9.]*, median [0-9]*, p90 [0-9]*, max 128; [0-9.]* % stopped early$" out.txt ||
        { cat out.txt; fail "no spp distribution line"; }
    grep -q '"adaptive": {"target_noise": 0.1, "min_spp": 24, "spp_min": 24, .*, "goal": "mean"}' s.json ||
        { cat s.json; fail "stats JSON"; }
    [ -s x.spp.png ] || fail "no x.spp.png"
    # A uniform render's spp AOV: every pixel has the render's count.
    # shellcheck disable=SC2086
    expect_exit 0 "$render" $A --spp 8 --aov spp --stats -o u.png
    ! grep -q "spp per pixel" out.txt || fail "a uniform render printed an spp distribution"
    [ -s u.spp.png ] || fail "no u.spp.png"
    echo "stats and AOV: OK" ;;
resume) # checkpoint at 64 spp, resume to 256: the uninterrupted 256-spp render, bit for bit
    need_idiff
    T="--target-noise 0.08 --aov spp,albedo"
    # shellcheck disable=SC2086
    expect_exit 0 "$render" $A $T --spp 256 -o full.exr
    # shellcheck disable=SC2086
    expect_exit 0 "$render" $A $T --spp 64 --checkpoint a.ckpt -o part.exr
    # shellcheck disable=SC2086
    expect_exit 0 "$render" $A $T --spp 256 --resume a.ckpt -o resumed.exr
    same_pixels full.exr resumed.exr
    # The checkpoint of an adaptive render is refused by a uniform one (and names the setting).
    # shellcheck disable=SC2086
    expect_exit 1 "$render" $A --aov spp,albedo --spp 256 --resume a.ckpt -o u.exr
    expect_err "the render settings differ: the checkpoint has 'adaptive=target 0.08"
    # ... and by the other goal's rule (the default is the mean goal).
    # shellcheck disable=SC2086
    expect_exit 1 "$render" $A $T --adaptive-goal pixel --spp 256 --resume a.ckpt -o p.exr
    expect_err "min-spp 16 goal mean"
    # The pixel goal resumes its own checkpoint too.
    # shellcheck disable=SC2086
    expect_exit 0 "$render" $A $T --adaptive-goal pixel --spp 256 -o pfull.exr
    # shellcheck disable=SC2086
    expect_exit 0 "$render" $A $T --adaptive-goal pixel --spp 64 --checkpoint p.ckpt -o ppart.exr
    # shellcheck disable=SC2086
    expect_exit 0 "$render" $A $T --adaptive-goal pixel --spp 256 --resume p.ckpt -o presumed.exr
    same_pixels pfull.exr presumed.exr
    # A layout-version-2 checkpoint (before adaptive state) is refused with both versions named.
    printf 'KILNCKPT\002\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000' > old.ckpt
    # shellcheck disable=SC2086
    expect_exit 1 "$render" $A $T --spp 256 --resume old.ckpt -o o.exr
    expect_err "layout version 2, this kiln-render reads version 5"
    # ... and so is one of version 3 (adaptive state without the ray sums the mean goal weighs by).
    printf 'KILNCKPT\003\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000' > v3.ckpt
    # shellcheck disable=SC2086
    expect_exit 1 "$render" $A $T --spp 256 --resume v3.ckpt -o o.exr
    expect_err "layout version 3, this kiln-render reads version 5"
    # ... and one of version 4 (its sums count rays, not the cost units the mean goal now weighs).
    printf 'KILNCKPT\004\000\000\000\000\000\000\000\000\000\000\000\000\000\000\000' > v4.ckpt
    # shellcheck disable=SC2086
    expect_exit 1 "$render" $A $T --spp 256 --resume v4.ckpt -o o.exr
    expect_err "layout version 4, this kiln-render reads version 5"
    echo "resume: OK" ;;
*)
    fail "unknown case $case_name" ;;
esac
