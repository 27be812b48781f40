#!/usr/bin/env bash
# NEE + MIS against BSDF sampling: compiles the seed scenes and the env-lit scenes, then runs
# bench/nee_efficiency (1 / (variance x time) per integrator) on one backend and writes
# bench/results/nee_efficiency_<backend>.{md,json}. Needs only bash and the Kiln binaries.
#   bench/nee_efficiency.sh [--bin BUILD_DIR] [--backend cpu|cuda] [--spp K] [--runs R] [--res WxH]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(dirname "$here")
BIN="$root/build" BACKEND=cpu SPP="" RUNS=8 RES=96x96 DEPTH=8
while [ $# -gt 0 ]; do
    case "$1" in
    --bin) BIN=$2; shift ;;
    --backend) BACKEND=$2; shift ;;
    --spp) SPP=$2; shift ;;
    --runs) RUNS=$2; shift ;;
    --res) RES=$2; shift ;;
    --depth) DEPTH=$2; shift ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
    esac
    shift
done
[ -n "$SPP" ] || { [ "$BACKEND" = cuda ] && SPP=256 || SPP=8; }
compile="$BIN/compiler/kiln-compile"
bench="$BIN/bench/nee_efficiency/nee_efficiency"
[ -x "$compile" ] && [ -x "$bench" ] || { echo "build kiln-compile and nee_efficiency in $BIN first" >&2; exit 1; }
seeds="$root/../shared/assets/seed-scenes/scenes"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
kilns=()
for scene in "$seeds"/cornell.json "$seeds"/sphere.json "$seeds"/mats.json "$seeds"/microfacets.json \
             "$root"/scenes/env/glossy_env.json "$root"/scenes/env/emissive_gltf.json; do
    [ -f "$scene" ] || { echo "skipping missing $scene" >&2; continue; }
    out="$work/$(basename "${scene%.json}").kiln"
    if "$compile" "$scene" -o "$out" > /dev/null 2> "$work/compile.log"; then kilns+=("$out")
    else echo "skipping $scene: $(tail -1 "$work/compile.log")" >&2; fi
done
mkdir -p "$here/results"
"$bench" --backend "$BACKEND" --spp "$SPP" --runs "$RUNS" --res "$RES" --depth "$DEPTH" \
    --out "$here/results/nee_efficiency_$BACKEND" "${kilns[@]}"
