#!/usr/bin/env bash
# Soak: N back-to-back compile + render cycles of small scenes, watching for leaks. Every cycle
# compiles one of the scenes (kiln-compile -v reports its peak RSS), renders it on each backend
# (kiln-render --stats-json reports peak RSS), and samples the GPU's used memory between cycles
# with nvidia-smi when present. A leak shows as RSS or device memory growing with the cycle count;
# the summary compares the first and last tenth of the cycles.
#
# Usage: bench/soak.sh [CYCLES] [BACKENDS]   (default 300, "cpu" plus "cuda" when nvidia-smi works)
#   env BUILD_DIR (default build), OUT (default bench/results/DATE-soak-HOST.md), SPP (default 4),
#   KILN_DIR: render-only soak of the .kiln files there (a GPU box without the compiler's libraries),
#   RENDER (default $BUILD_DIR/runtime/app/kiln-render)
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
CYCLES=${1:-300}
BUILD=${BUILD_DIR:-$ROOT/build}
SPP=${SPP:-4}
GPU=0
nvidia-smi > /dev/null 2>&1 && GPU=1
BACKENDS=${2:-cpu$([ $GPU -eq 1 ] && echo " cuda")}
OUT=${OUT:-$ROOT/bench/results/$(date +%F)-soak-$(hostname -s).md}
COMPILE=$BUILD/compiler/kiln-compile
RENDER=${RENDER:-$BUILD/runtime/app/kiln-render}
KILN_DIR=${KILN_DIR:-}
[ -x "$RENDER" ] && { [ -n "$KILN_DIR" ] || [ -x "$COMPILE" ]; } || {
    echo "soak: build kiln-compile and kiln-render in $BUILD first"; exit 1; }
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
# Private copies: a rebuild of the build tree during a long soak must not change or remove them.
mkdir -p "$TMP/bin"
cp "$RENDER" "$TMP/bin/kiln-render" && RENDER=$TMP/bin/kiln-render
[ -x "$COMPILE" ] && cp "$COMPILE" "$TMP/bin/kiln-compile" && COMPILE=$TMP/bin/kiln-compile

# Small scenes: the repository's own plus seed scenes that need no missing files.
scenes=("$ROOT/scenes/cornell.json")
for s in sphere DoFtest microfacets; do
    f="$ROOT/../shared/assets/seed-scenes/scenes/$s.json"
    [ -f "$f" ] && scenes+=("$f")
done
[ -n "$KILN_DIR" ] && scenes=("$KILN_DIR"/*.kiln)

gpu_used() { [ $GPU -eq 1 ] && nvidia-smi --query-gpu=memory.used --format=csv,noheader,nounits | head -1 || echo -; }
log="$TMP/soak.tsv"
printf 'cycle\tscene\tcompile_rss_kib\tbackend\trender_rss_kib\tgpu_used_mib\n' > "$log"
failures=0
start=$(date +%s)
for ((i = 1; i <= CYCLES; i++)); do
    scene=${scenes[$(( (i - 1) % ${#scenes[@]} ))]}
    name=$(basename "${scene%.*}")
    if [ -n "$KILN_DIR" ]; then
        cp "$scene" "$TMP/s.kiln"
        echo "peak RSS - MiB" > "$TMP/c.txt"
    elif ! "$COMPILE" -v "$scene" -o "$TMP/s.kiln" > "$TMP/c.txt" 2>&1; then
        failures=$((failures + 1)); echo "cycle $i: compile $name failed"; tail -2 "$TMP/c.txt"; continue
    fi
    crss=$(awk '/peak RSS/ { if ($3 == "-") print "-"; else printf "%d", $3 * 1024 }' "$TMP/c.txt")
    for b in $BACKENDS; do
        if ! "$RENDER" "$TMP/s.kiln" --backend "$b" --res 64x48 --spp "$SPP" -q -o "$TMP/s.png" \
                --stats-json "$TMP/r.json" > "$TMP/r.txt" 2>&1; then
            failures=$((failures + 1)); echo "cycle $i: render $name on $b failed"; tail -2 "$TMP/r.txt"; continue
        fi
        rrss=$(grep -o '"peak_rss_bytes": *[0-9]*' "$TMP/r.json" | grep -o '[0-9]*$')
        printf '%d\t%s\t%s\t%s\t%d\t%s\n' "$i" "$name" "${crss:--}" "$b" $((rrss / 1024)) "$(gpu_used)" >> "$log"
    done
done
elapsed=$(( $(date +%s) - start ))

summary() { # backend column-name: one row per scene, its first tenth of samples against its last
    awk -F'\t' -v b="$1" -v col="$2" 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
        $4 == b && $c[col] != "-" { k = ++n[$2]; v[$2, k] = $c[col] }
        END { for (s in n) { m = int(n[s] / 10); if (m < 1) m = 1; f = 0; l = 0; mn = v[s, 1]; mx = mn
                  for (k = 1; k <= n[s]; k++) { x = v[s, k]; if (x < mn) mn = x; if (x > mx) mx = x
                      if (k <= m) f += x; if (k > n[s] - m) l += x }
                  printf "| %s | %s | %s | %d | %d | %d | %.0f | %.0f |\n", b, s, col, n[s], mn, mx, f / m, l / m } }' "$log" | sort
}
{
    echo "# Soak: $CYCLES compile + render cycles ($(date +%F), $(hostname -s))"
    echo
    echo "- commit $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null) (working tree may differ), build $BUILD"
    echo "- CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
    [ $GPU -eq 1 ] && echo "- GPU: $(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | head -1)"
    echo "- scenes (round robin): $(for s in "${scenes[@]}"; do basename "$s" .json; done | tr '\n' ' ')"
    echo "- per cycle: kiln-compile -v, then kiln-render --res 64x48 --spp $SPP on: $BACKENDS"
    echo "- $failures failed steps, $elapsed s wall"
    echo
    echo "Peak RSS of each process (KiB) and GPU memory used between cycles (MiB); a leak would make"
    echo "the last tenth of the cycles larger than the first tenth."
    echo
    echo "| backend | scene | measure | samples | min | max | mean, first 10% | mean, last 10% |"
    echo "|---|---|---|---|---|---|---|---|"
    for b in $BACKENDS; do
        summary "$b" render_rss_kib
        [ "$b" = cpu ] && [ -z "$KILN_DIR" ] && summary "$b" compile_rss_kib
        [ $GPU -eq 1 ] && summary "$b" gpu_used_mib
    done
    echo
    echo "Per-cycle samples: $(basename "${OUT%.md}").tsv"
} > "$OUT"
cp "$log" "${OUT%.md}.tsv"
cat "$OUT"
[ $failures -eq 0 ]
