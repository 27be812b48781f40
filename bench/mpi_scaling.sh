#!/usr/bin/env bash
# Multi-GPU scaling (docs/multi-gpu.md): renders bench scenes on 1, 2, 4, 8 GPUs, either from one
# process (`kiln-render --gpus N`) or as N MPI ranks of one GPU each (`mpirun -np N kiln-render-mpi
# --gpus all`), and writes the throughput, speed-up and efficiency per GPU as Markdown and JSON.
# Counts above the machine's GPUs are skipped. Needs only bash, coreutils, the Kiln binaries and,
# for --mode mpi, mpirun (no python, jq or awk).
set -uo pipefail
export LC_ALL=C

usage() {
    cat <<'EOF2'
usage: mpi_scaling.sh [options]
  --bin DIR       kiln-compile, kiln-render, kiln-render-mpi (a bundle's bin/ or a build tree;
                  default <repo>/build)
  --assets DIR    the shared assets (default <repo>/../shared/assets)
  --out DIR       results folder (default $OUT, else <repo>/out/mpi-scaling)
  --mode M        gpus (one process, a thread per GPU), mpi (a rank per GPU) or both (default both)
  --counts "..."  GPU counts (default "1 2 4 8")
  --backend B     cuda (default) or cpu (a smoke run of the script on a machine without GPUs:
                  mpi mode only, the counts are ranks)
  --spp N         samples per pixel (default 1024; 4 with --quick)
  --res WxH       resolution override (default per scene; 128x128 with --quick)
  --only a,b      scene names to run (default: all of the list below)
  --quick         tiny settings for a smoke run
EOF2
}

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(dirname "$here")
BIN=$root/build ASSETS=$root/../shared/assets OUTDIR=${OUT:-$root/out/mpi-scaling} MODE=both
COUNTS="1 2 4 8" BACKEND=cuda SPP="" RES="" ONLY="" QUICK=0
while [ $# -gt 0 ]; do
    case "$1" in
    --bin) BIN=$2; shift ;;
    --assets) ASSETS=$2; shift ;;
    --out) OUTDIR=$2; shift ;;
    --mode) MODE=$2; shift ;;
    --counts) COUNTS=$2; shift ;;
    --backend) BACKEND=$2; shift ;;
    --spp) SPP=$2; shift ;;
    --res) RES=$2; shift ;;
    --only) ONLY=",$2,"; shift ;;
    --quick) QUICK=1 ;;
    -h | --help) usage; exit 0 ;;
    *) echo "mpi_scaling.sh: unknown option '$1'" >&2; usage >&2; exit 2 ;;
    esac
    shift
done
die() { echo "mpi_scaling.sh: $*" >&2; exit 1; }
case "$MODE" in gpus | mpi | both) ;; *) die "--mode must be gpus, mpi or both" ;; esac
case "$BACKEND" in cuda | cpu) ;; *) die "--backend must be cuda or cpu" ;; esac
[ "$BACKEND" = cpu ] && MODE=mpi
[ -z "$SPP" ] && { if [ $QUICK = 1 ]; then SPP=4; else SPP=1024; fi; }
[ $QUICK = 1 ] && [ -z "$RES" ] && RES=128x128

tool() {
    local d
    for d in "$BIN" "$BIN/compiler" "$BIN/runtime/app"; do [ -x "$d/$1" ] && { echo "$d/$1"; return 0; }; done
    return 1
}
COMPILE=$(tool kiln-compile) || die "kiln-compile not found under $BIN"
RENDER=$(tool kiln-render) || die "kiln-render not found under $BIN"
MPI_RENDER=""
if [ "$MODE" != gpus ]; then
    MPI_RENDER=$(tool kiln-render-mpi) || die "kiln-render-mpi not found under $BIN (configure with MPI; or --mode gpus)"
    command -v mpirun > /dev/null || die "mpirun not found (apt-get install openmpi-bin; or --mode gpus)"
fi
[ -d "$ASSETS" ] || die "assets folder '$ASSETS' not found (use --assets)"
ASSETS=$(cd "$ASSETS" && pwd)
mkdir -p "$OUTDIR/kiln" "$OUTDIR/stats" "$OUTDIR/logs" || die "cannot create $OUTDIR"
OUTDIR=$(cd "$OUTDIR" && pwd)

GPUS=0
if [ "$BACKEND" = cuda ]; then
    command -v nvidia-smi > /dev/null && GPUS=$(nvidia-smi --list-gpus 2>/dev/null | grep -c '^GPU')
    [ "$GPUS" -gt 0 ] || die "no GPU found by nvidia-smi"
fi

ratio() { # NUM DEN DECIMALS -> NUM/DEN of non-negative integers, "-" if DEN is 0 or empty
    local n=${1:-} d=${2:-} p=$3 f=1 q i
    { [ -z "$n" ] || [ -z "$d" ] || [ "$d" = 0 ]; } && { echo "-"; return; }
    for ((i = 0; i < p; i++)); do f=$((f * 10)); done
    q=$(((n * f + d / 2) / d))
    if [ "$p" = 0 ]; then echo "$q"; else printf "%d.%0${p}d" $((q / f)) $((q % f)); fi
}
jtop() { sed -n "/^  \"$2\": [^{[]/{s/^  \"$2\": //; s/,\$//; s/^\"//; s/\"\$//; p; q}" "$1"; }
jrender() { grep '^  "stage_seconds"' "$1" | sed -n 's/.*"render": \([0-9.e+-]*\).*/\1/p'; }

scenes() {
    # name             json (@A: assets, @S: scenes/bench)               res
    cat <<'EOF2'
cornell            @A/seed-scenes/scenes/cornell.json                 800x800
bunny_cornell      @S/bunny_cornell.json                              800x800
spheres1m          @S/spheres1m.json                                  800x800
dragons7m          @S/dragons7m.json                                  1280x720
EOF2
}

{
    echo "date: $(date -u +%FT%TZ)"
    echo "commit: $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)$(git -C "$root" diff --quiet HEAD 2>/dev/null || echo ' (uncommitted changes)')"
    echo "kiln-render: $("$RENDER" --version 2>&1 | head -n 1)"
    echo "cpu: $(sed -n 's/^model name[^:]*: //p' /proc/cpuinfo 2>/dev/null | head -n 1), $(nproc) threads"
    [ "$BACKEND" = cuda ] && echo "gpus: $GPUS x $(nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | head -n 1)"
    [ -n "$MPI_RENDER" ] && echo "mpi: $(mpirun --version 2>&1 | head -n 1)"
    echo "settings: backend $BACKEND, spp $SPP, res ${RES:-per scene}, counts $COUNTS, mode $MODE"
} > "$OUTDIR/machine.txt"
cat "$OUTDIR/machine.txt"
MD=$OUTDIR/scaling.md
JS=$OUTDIR/scaling.json
{
    echo "# Kiln multi-GPU scaling"
    echo
    sed 's/^/    /' "$OUTDIR/machine.txt"
    echo
    echo "Efficiency = (rays/s on N) / (N x rays/s on 1) of the same mode; render time excludes start-up"
    echo "(context, upload). docs/multi-gpu.md describes the scheduling."
    echo
    echo "| scene | res | spp | mode | GPUs | render s | Mrays/s | speed-up | efficiency per GPU |"
    echo "|---|---|---|---|---|---|---|---|---|"
} > "$MD"
echo "[" > "$JS"
first=1 failures=0
modes=$MODE
[ "$MODE" = both ] && modes="gpus mpi"
while read -r name json res; do
    case "$name" in "" | \#*) continue ;; esac
    [ -n "$ONLY" ] && case "$ONLY" in *",$name,"*) ;; *) continue ;; esac
    [ -n "$RES" ] && res=$RES
    json=${json/@A/$ASSETS}
    json=${json/@S/$root/scenes/bench}
    kiln=$OUTDIR/kiln/$name.kiln
    if [ ! -s "$kiln" ]; then
        "$COMPILE" "$json" -o "$kiln" < /dev/null > "$OUTDIR/logs/$name.compile.log" 2>&1 ||
            { echo "compile failed: $name (logs/$name.compile.log)"; failures=$((failures + 1)); continue; }
    fi
    for mode in $modes; do
        base_rps=""
        for n in $COUNTS; do
            if [ "$BACKEND" = cuda ] && [ "$n" -gt "$GPUS" ]; then
                echo "skip $name $mode $n: only $GPUS GPUs"
                continue
            fi
            tag=$name.$mode.$n
            stats=$OUTDIR/stats/$tag.json
            args=("$kiln" --spp "$SPP" --res "$res" -q -o "$OUTDIR/logs/$tag.exr" --stats-json "$stats")
            if [ "$mode" = gpus ]; then
                cmd=("$RENDER" "${args[@]}" --gpus "$n")
            elif [ "$BACKEND" = cuda ]; then
                cmd=(mpirun --allow-run-as-root -np "$n" "$MPI_RENDER" "${args[@]}" --gpus all)
            else
                cmd=(mpirun --allow-run-as-root --oversubscribe -np "$n" "$MPI_RENDER" "${args[@]}" --backend cpu)
            fi
            echo "run  ${cmd[*]}"
            if ! "${cmd[@]}" < /dev/null > "$OUTDIR/logs/$tag.log" 2>&1; then
                echo "FAIL $tag (logs/$tag.log)"
                failures=$((failures + 1))
                continue
            fi
            rps=$(jtop "$stats" rays_per_second)
            secs=$(jrender "$stats")
            [ "$n" = "$(echo $COUNTS | cut -d' ' -f1)" ] && [ -z "$base_rps" ] && base_rps=$rps base_n=$n
            speedup=$(ratio "$rps" "$base_rps" 2)
            eff=$(ratio "$((rps * base_n))" "$((${base_rps:-0} * n))" 2)
            printf '| %s | %s | %s | %s | %s | %s | %s | %s | %s |\n' "$name" "$res" "$SPP" "$mode" "$n" \
                "$(printf '%.3f' "$secs")" "$(ratio "$rps" 1000000 1)" "$speedup" "$eff" >> "$MD"
            [ $first = 1 ] || echo "," >> "$JS"
            first=0
            printf '  {"scene": "%s", "res": "%s", "spp": %s, "mode": "%s", "gpus": %s, "render_seconds": %s, "rays_per_second": %s, "speedup": "%s", "efficiency_per_gpu": "%s"}' \
                "$name" "$res" "$SPP" "$mode" "$n" "$secs" "$rps" "$speedup" "$eff" >> "$JS"
        done
    done
    rm -f "$kiln"
done < <(scenes)
printf '\n]\n' >> "$JS"
echo "wrote $MD and $JS ($failures failures)"
[ $failures = 0 ]
