#!/usr/bin/env bash
# Wide vs binary BVH on the GPU (issue 7 part 3): renders every bench scene (scenes/bench/*.json)
# with kiln-render --gpu-bvh binary, wide with octant child order, and wide in stored order, each
# for primary rays only (--depth 1) and diffuse bounces (--depth 8), all in one run on one card.
# A thin driver over bench/render_bench.sh (which compiles, renders and writes per-run tables);
# this script compiles once, then merges the Mrays/s of every run into $OUT/wide_bvh.md and .json.
# usage: wide_bvh_bench.sh [--bin DIR] [--assets DIR] [--out DIR] [--spp N] [--res WxH] [--quick]
#        (other options are passed to render_bench.sh). Default --out: $OUT, else <repo>/out/wide-bvh.
set -uo pipefail
export LC_ALL=C
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(dirname "$here")
OUTDIR="${OUT:-$root/out/wide-bvh}"
PASS=()
while [ $# -gt 0 ]; do
    case "$1" in
    --out) OUTDIR=$2; shift ;;
    -h | --help) sed -n 2,9p "${BASH_SOURCE[0]}"; exit 0 ;;
    *) PASS+=("$1") ;;
    esac
    shift
done
mkdir -p "$OUTDIR" || exit 1
OUTDIR=$(cd "$OUTDIR" && pwd)
KDIR=$OUTDIR/kiln
VARIANTS=("binary|--gpu-bvh binary" "wide-octant|--gpu-bvh wide --gpu-bvh-order octant" "wide-stored|--gpu-bvh wide --gpu-bvh-order off")
first=1
for depth in 1 8; do
    for v in "${VARIANTS[@]}"; do
        label=${v%%|*} args=${v#*|}
        run=$OUTDIR/$label-d$depth
        if [ $first = 1 ]; then # compiles the scenes once and keeps them for the other runs
            "$here/render_bench.sh" "${PASS[@]}" --backend cuda --depth "$depth" --out "$run" --keep-kiln --extra "$args"
            mkdir -p "$KDIR" && mv "$run"/kiln/*.kiln "$KDIR"/ 2>/dev/null
            first=0
        else
            "$here/render_bench.sh" "${PASS[@]}" --backend cuda --depth "$depth" --out "$run" --kiln-dir "$KDIR" --extra "$args"
        fi
    done
done

# Merge: one row per (scene, depth), Mrays/s per variant.
MD=$OUTDIR/wide_bvh.md JS=$OUTDIR/wide_bvh.json
field() { sed -n "s/.*\"$2\": \([^,}]*\).*/\1/p" <<<"$1" | tr -d '"'; }
{
    echo "# Wide vs binary BVH (kiln-render --gpu-bvh), Mrays/s"
    echo
    echo "date: $(date -u +%FT%TZ)"
    echo "commit: $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)"
    command -v nvidia-smi >/dev/null && echo "gpu: $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | head -n 1)"
    echo
    echo "| scene | depth | binary | wide, octant order | wide, stored order | wide/binary |"
    echo "|---|---:|---:|---:|---:|---:|"
} >"$MD"
echo "[" >"$JS"
sep=""
for depth in 1 8; do
    scenes=$(grep -o '"scene": "[^"]*"' "$OUTDIR/binary-d$depth/results.json" 2>/dev/null | sed 's/.*: "//; s/"$//')
    for s in $scenes; do
        vals=()
        for label in binary wide-octant wide-stored; do
            line=$(grep "\"scene\": \"$s\"" "$OUTDIR/$label-d$depth/results.json" 2>/dev/null | head -n 1)
            m=$(field "$line" mrays_per_s)
            vals+=("${m:-null}")
        done
        ratio=$(awk -v a="${vals[1]}" -v b="${vals[0]}" 'BEGIN { if (a + 0 > 0 && b + 0 > 0) printf "%.2f", a / b; else print "-" }' 2>/dev/null || echo -)
        echo "| $s | $depth | ${vals[0]} | ${vals[1]} | ${vals[2]} | $ratio |" >>"$MD"
        printf '%s  {"scene": "%s", "depth": %s, "binary_mrays_per_s": %s, "wide_octant_mrays_per_s": %s, "wide_stored_mrays_per_s": %s}' \
            "$sep" "$s" "$depth" "${vals[0]}" "${vals[1]}" "${vals[2]}" >>"$JS"
        sep=$',\n'
    done
done
printf '\n]\n' >>"$JS"
cat "$MD"
