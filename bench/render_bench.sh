#!/usr/bin/env bash
# Render benchmark: compiles (or takes precompiled) bench scenes, renders each at fixed settings with
# `kiln-render --stats-json`, and writes one table as Markdown and JSON. Needs only bash, coreutils
# and the Kiln binaries (no python, jq or awk: the GPU box may lack them). See docs/bench.md.
set -uo pipefail
export LC_ALL=C

usage() {
    cat <<'EOF'
usage: render_bench.sh [options]
  --bin DIR        where kiln-compile, kiln-render, kiln-dump are (a bundle's bin/, or a build tree;
                   default: the bundle's bin/ beside this script, else <repo>/build)
  --assets DIR     the shared assets (default: the bundle's assets/, else <repo>/../shared/assets)
  --out DIR        results folder (default: <root>/out/bench)
  --backend B      cpu or cuda (default cuda)
  --quick          tiny settings for a smoke run (64x64, 2 spp)
  --variants       render every scene with each CUDA pipeline variant: wavefront sort on/off x
                   compact on/off, and megakernel (only flags that `kiln-render --help` lists)
  --pipeline P, --sort on|off, --compact on|off
                   passed to kiln-render for the single (non-variant) run, when it knows them
  --extra "ARGS"   more kiln-render arguments for every render (also $KILN_RENDER_ARGS)
  --kiln-dir DIR   use DIR/<name>.kiln instead of compiling
  --keep-kiln      keep the compiled .kiln files (default: deleted after the scene, they reach 1 GB)
  --scenes FILE    scene list (format: see the default list at the end of this script)
  --only a,b,...   render only these scene names
  --spp N, --res WxH, --depth N, --seed S
                   override the fixed settings (default spp: 256 on cuda, 8 on cpu; depth 8)
EOF
}

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(dirname "$here")
BIN="" ASSETS="" OUTDIR="" BACKEND=cuda QUICK=0 VARIANTS=0 KILN_DIR="" KEEP=0 SCENE_FILE="" ONLY=""
SPP="" RES="" DEPTH=8 SEED=0 PIPELINE="" SORT="" COMPACT="" EXTRA="${KILN_RENDER_ARGS:-}"
while [ $# -gt 0 ]; do
    case "$1" in
    --bin) BIN=$2; shift ;;
    --assets) ASSETS=$2; shift ;;
    --out) OUTDIR=$2; shift ;;
    --backend) BACKEND=$2; shift ;;
    --quick) QUICK=1 ;;
    --variants) VARIANTS=1 ;;
    --pipeline) PIPELINE=$2; shift ;;
    --sort) SORT=$2; shift ;;
    --compact) COMPACT=$2; shift ;;
    --extra) EXTRA="$EXTRA $2"; shift ;;
    --kiln-dir) KILN_DIR=$2; shift ;;
    --keep-kiln) KEEP=1 ;;
    --scenes) SCENE_FILE=$2; shift ;;
    --only) ONLY=",$2,"; shift ;;
    --spp) SPP=$2; shift ;;
    --res) RES=$2; shift ;;
    --depth) DEPTH=$2; shift ;;
    --seed) SEED=$2; shift ;;
    -h | --help) usage; exit 0 ;;
    *) echo "render_bench.sh: unknown option '$1'" >&2; usage >&2; exit 2 ;;
    esac
    shift
done
case "$BACKEND" in cpu | cuda) ;; *) echo "render_bench.sh: --backend must be cpu or cuda" >&2; exit 2 ;; esac

die() { echo "render_bench.sh: $*" >&2; exit 1; }

# --- locate the tools, the assets and the scenes ---------------------------------------------
if [ -z "$BIN" ]; then
    if [ -x "$root/bin/kiln-render" ]; then BIN=$root/bin; else BIN=$root/build; fi
fi
tool() { # name -> path of the tool under $BIN (flat bundle or build tree)
    local d
    for d in "$BIN" "$BIN/compiler" "$BIN/runtime/app" "$BIN/tools"; do
        [ -x "$d/$1" ] && { echo "$d/$1"; return 0; }
    done
    return 1
}
RENDER=$(tool kiln-render) || die "kiln-render not found under $BIN (use --bin)"
DUMP=$(tool kiln-dump) || die "kiln-dump not found under $BIN (use --bin)"
COMPILE=""
if [ -z "$KILN_DIR" ]; then COMPILE=$(tool kiln-compile) || die "kiln-compile not found under $BIN (use --bin or --kiln-dir)"; fi
if [ -z "$ASSETS" ]; then
    if [ -d "$root/assets" ]; then ASSETS=$root/assets; else ASSETS=$root/../shared/assets; fi
fi
[ -d "$ASSETS" ] || die "assets folder '$ASSETS' not found (use --assets)"
ASSETS=$(cd "$ASSETS" && pwd)
SCENES=$root/scenes/bench
OUTDIR=${OUTDIR:-$root/out/bench}
mkdir -p "$OUTDIR/stats" "$OUTDIR/images" "$OUTDIR/scenes" "$OUTDIR/logs" || die "cannot create $OUTDIR"
OUTDIR=$(cd "$OUTDIR" && pwd)
KDIR=${KILN_DIR:-$OUTDIR/kiln}
mkdir -p "$KDIR"

if [ -z "$SPP" ]; then
    if [ "$BACKEND" = cuda ]; then SPP=256; else SPP=8; fi
    [ $QUICK = 1 ] && SPP=2
fi
[ $QUICK = 1 ] && [ -z "$RES" ] && RES=64x64

# --- which CUDA flags does this kiln-render know? --------------------------------------------
HELP=$("$RENDER" --help 2>&1)
knows() { case "$HELP" in *"$1 "*) return 0 ;; *) return 1 ;; esac; }
flag() { # --name value -> "--name value" if kiln-render knows it, else "" with a note
    if knows "$1"; then echo "$1 $2"; else echo "note: kiln-render has no $1; not passing '$1 $2'" >&2; fi
}
VARIANT_LIST=()
if [ "$BACKEND" = cuda ] && [ $VARIANTS = 1 ]; then
    if knows --pipeline; then
        for s in off on; do
            for c in on off; do
                VARIANT_LIST+=("wf-sort$s-compact$c|--pipeline wavefront $(flag --sort $s) $(flag --compact $c)")
            done
        done
        VARIANT_LIST+=("megakernel|--pipeline megakernel")
    else
        echo "note: kiln-render has no --pipeline; --variants renders the default pipeline only" >&2
    fi
elif [ $VARIANTS = 1 ]; then
    echo "note: --variants applies to --backend cuda only; rendering once" >&2
fi
if [ ${#VARIANT_LIST[@]} = 0 ]; then
    args=""
    if [ "$BACKEND" = cuda ]; then
        [ -n "$PIPELINE" ] && args="$args $(flag --pipeline "$PIPELINE")"
        [ -n "$SORT" ] && args="$args $(flag --sort "$SORT")"
        [ -n "$COMPACT" ] && args="$args $(flag --compact "$COMPACT")"
    fi
    VARIANT_LIST=("default|$args")
fi

# --- number helpers (bash printf does the floating point) -------------------------------------
scaled() { # VALUE POW10 DECIMALS -> VALUE * 10^POW10 printed with DECIMALS decimals, "-" if empty
    local v=$1 k=$2 d=$3 e m x s
    [ -z "$v" ] && { echo "-"; return; }
    e=$(printf '%.12e' "$v" 2>/dev/null) || { echo "-"; return; }
    case "$e" in *e[+-]*) ;; *) echo "$v"; return ;; esac
    m=${e%e*} x=${e#*e}
    s=${x:0:1} x=$((10#${x:1}))
    [ "$s" = - ] && x=$((-x))
    printf "%.${d}f" "${m}e$((x + k))"
}
ratio() { # NUM DEN DECIMALS -> NUM/DEN (both non-negative integers), "-" if DEN is 0 or empty
    local n=${1:-} d=${2:-} p=$3 q f=1 i
    { [ -z "$n" ] || [ -z "$d" ] || [ "$d" = 0 ]; } && { echo "-"; return; }
    for ((i = 0; i < p; i++)); do f=$((f * 10)); done
    q=$(((n * f + d / 2) / d))
    if [ "$p" = 0 ]; then echo "$q"; else printf "%d.%0${p}d" $((q / f)) $((q % f)); fi
}
jtop() { # FILE KEY -> a top-level value of kiln-render's stats JSON (one field per line)
    sed -n "/^  \"$2\": [^{[]/{s/^  \"$2\": //; s/,\$//; s/^\"//; s/\"\$//; p; q}" "$1"
}
jsub() { # FILE OBJECT KEY -> a value inside a one-line object such as "cuda" or "stage_ms"
    grep "^  \"$2\": {" "$1" | head -n 1 | sed -n "s/.*[{ ]\"$3\": \"\{0,1\}\([^\",}]*\).*/\1/p"
}
stages() { # FILE -> "generate 1.2, intersect 3.4, ..." from a "stage_ms" object, "-" if none
    local line out="" k v pair
    line=$(grep '^  "stage_ms": {' "$1" | head -n 1 | sed 's/^[^{]*{//; s/}.*$//; s/"//g')
    [ -z "$line" ] && { echo "-"; return; }
    IFS=',' read -ra pairs <<<"$line"
    for pair in "${pairs[@]}"; do
        k=${pair%%:*} v=${pair#*:}
        k=${k// /} v=${v// /}
        out="$out${out:+, }$k $(scaled "$v" 0 1)"
    done
    echo "$out"
}
jstr() { local s=${1//\\/\\\\}; s=${s//\"/\\\"}; printf '"%s"' "$s"; }

# --- the scene list ---------------------------------------------------------------------------
default_scenes() {
    # name               json (@A: assets, @S: scenes/bench)                  res       kiln-render flags
    cat <<'EOF'
cornell_reference    @A/seed-scenes/reference/cornell_reference.json       800x800   -
cornell              @A/seed-scenes/scenes/cornell.json                    800x800   -
mats                 @A/seed-scenes/scenes/mats.json                       800x800   -
microfacets          @A/seed-scenes/scenes/microfacets.json                800x800   -
DoFtest              @A/seed-scenes/scenes/DoFtest.json                    800x800   -
bunny_cornell        @S/bunny_cornell.json                                 800x800   -
spheres1m            @S/spheres1m.json                                     800x800   -
dragons7m            @S/dragons7m.json                                     1280x720  -
dragons_box7m        @S/dragons_box7m.json                                 800x800   -
EOF
}
if [ -n "$SCENE_FILE" ]; then LIST=$(cat "$SCENE_FILE") || die "cannot read $SCENE_FILE"; else LIST=$(default_scenes); fi

# --- machine and build ------------------------------------------------------------------------
{
    echo "date: $(date -u +%FT%TZ)"
    if [ -f "$root/BUILD_INFO" ]; then sed 's/^/build: /' "$root/BUILD_INFO"
    else echo "commit: $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)$(git -C "$root" diff --quiet HEAD 2>/dev/null || echo ' (uncommitted changes)')"; fi
    echo "kiln-render: $("$RENDER" --version 2>&1 | tr '\n' ' ')"
    echo "cpu: $(sed -n 's/^model name[^:]*: //p' /proc/cpuinfo 2>/dev/null | head -n 1), $(nproc) threads"
    if [ "$BACKEND" = cuda ] && command -v nvidia-smi >/dev/null; then
        echo "gpu: $(nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader 2>&1 | head -n 1)"
    fi
    echo "settings: backend $BACKEND, spp $SPP, depth $DEPTH, seed $SEED, res ${RES:-per scene}$([ $QUICK = 1 ] && echo ', quick')"
} >"$OUTDIR/machine.txt"
cat "$OUTDIR/machine.txt"

MD=$OUTDIR/results.md
JS=$OUTDIR/results.json
{
    echo "# Kiln render benchmark"
    echo
    sed 's/^/    /' "$OUTDIR/machine.txt"
    echo
    echo "| scene | triangles | res | spp | depth | backend | pipeline | sort | compact | Mrays/s | Msamples/s | render s | stage ms | first sample s | compile s | file MiB | device MiB |"
    echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
} >"$MD"
echo "[" >"$JS"
first_row=1
failures=0

now_ns() { date +%s%N; }

while read -r name json res flags; do
    case "$name" in "" | \#*) continue ;; esac
    [ -n "$ONLY" ] && case "$ONLY" in *",$name,"*) ;; *) continue ;; esac
    [ -n "$RES" ] && res=$RES
    [ "$flags" = - ] && flags=""
    kiln=$KDIR/$name.kiln
    compile_s="-"
    if [ -z "$KILN_DIR" ]; then
        src=${json/#@A/$ASSETS}
        if [ "${json:0:2}" = "@S" ]; then
            # Bench scenes name the assets as ../../../shared/assets/...; point them at $ASSETS.
            src=$OUTDIR/scenes/$name.json
            esc=$(printf '%s' "$ASSETS/" | sed 's/[&|\\]/\\&/g')
            sed "s|\.\./\.\./\.\./shared/assets/|$esc|g" "$SCENES/${json#@S/}" >"$src" || die "cannot read ${json#@S/}"
        fi
        t0=$(now_ns)
        if ! "$COMPILE" "$src" -o "$kiln" >"$OUTDIR/logs/$name.compile.txt" 2>&1; then
            echo "== $name: compile FAILED (see logs/$name.compile.txt)"; tail -n 3 "$OUTDIR/logs/$name.compile.txt"
            echo "| $name | compile failed | | | | | | | | | | | | | | | |" >>"$MD"
            failures=$((failures + 1))
            continue
        fi
        compile_s=$(ratio $(($(now_ns) - t0)) 1000000000 2)
    fi
    [ -f "$kiln" ] || { echo "== $name: $kiln missing"; failures=$((failures + 1)); continue; }
    tris=$("$DUMP" "$kiln" 2>/dev/null | sed -n 's/^  triangles  *\([0-9]*\).*/\1/p' | head -n 1)
    for v in "${VARIANT_LIST[@]}"; do
        label=${v%%|*} vargs=${v#*|}
        tag=$name; [ "$label" != default ] && tag=$name-$label
        sj=$OUTDIR/stats/$tag.json
        rm -f "$sj"
        # shellcheck disable=SC2086 # flags and variant arguments are word lists on purpose
        "$RENDER" "$kiln" --backend "$BACKEND" --spp "$SPP" --depth "$DEPTH" --seed "$SEED" --res "$res" \
            --quiet --stats --stats-json "$sj" -o "$OUTDIR/images/$tag.png" $flags $vargs $EXTRA \
            >"$OUTDIR/logs/$tag.render.txt" 2>&1
        rc=$?
        if [ $rc != 0 ] || [ ! -f "$sj" ]; then
            echo "== $tag: render FAILED (exit $rc, see logs/$tag.render.txt)"; tail -n 3 "$OUTDIR/logs/$tag.render.txt"
            echo "| $tag | render failed (exit $rc) | | | | $BACKEND | | | | | | | | | | | |" >>"$MD"
            failures=$((failures + 1))
            continue
        fi
        w=$(jtop "$sj" width) h=$(jtop "$sj" height) spp=$(jtop "$sj" spp_rendered) depth=$(jtop "$sj" max_depth)
        be=$(jtop "$sj" backend) samples=$(jtop "$sj" samples) rps=$(jtop "$sj" rays_per_second)
        render_s=$(jsub "$sj" stage_seconds render) ttfs=$(jtop "$sj" time_to_first_sample_seconds)
        fbytes=$(jtop "$sj" file_bytes)
        pipe=$(jsub "$sj" cuda pipeline) sort=$(jsub "$sj" cuda sort) compact=$(jsub "$sj" cuda compact)
        fb=$(jsub "$sj" cuda device_free_before) fa=$(jsub "$sj" cuda device_free_after)
        if [ -z "$pipe" ] || [ "$pipe" = megakernel ]; then sort="" compact=""; fi
        onoff() { case "$1" in true) echo on ;; false) echo off ;; *) echo - ;; esac; }
        render_ns=$(scaled "$render_s" 9 0)
        mrays=$(scaled "$rps" -6 2)
        msamples=$(ratio "$((${samples:-0} * 1000))" "$render_ns" 3) # samples per ns * 1e3 = Msamples/s
        st=$(stages "$sj")
        fmib=$(ratio "$fbytes" 1048576 1)
        dmib="-"
        [ -n "$fb" ] && [ -n "$fa" ] && dmib=$(ratio $((fb > fa ? fb - fa : 0)) 1048576 0)
        row="| $name | ${tris:--} | ${w}x$h | $spp | $depth | $be | ${pipe:--} | $(onoff "$sort") | $(onoff "$compact") | $mrays | $msamples | $(scaled "$render_s" 0 3) | $st | $(scaled "$ttfs" 0 3) | $compile_s | $fmib | $dmib |"
        echo "$row" >>"$MD"
        echo "== $tag: $mrays Mrays/s, $msamples Msamples/s, render $(scaled "$render_s" 0 3) s, first sample $(scaled "$ttfs" 0 3) s"
        [ $first_row = 1 ] || echo "," >>"$JS"
        first_row=0
        {
            printf '  {"scene": %s, "variant": %s, "triangles": %s, "width": %s, "height": %s, "spp": %s, "depth": %s,' \
                "$(jstr "$name")" "$(jstr "$label")" "${tris:-null}" "$w" "$h" "$spp" "$depth"
            printf ' "backend": %s, "pipeline": %s, "sort": %s, "compact": %s,' "$(jstr "$be")" \
                "$([ -n "$pipe" ] && jstr "$pipe" || echo null)" "${sort:-null}" "${compact:-null}"
            printf ' "mrays_per_s": %s, "msamples_per_s": %s, "render_s": %s, "stage_ms": %s,' \
                "${mrays/#-/null}" "${msamples/#-/null}" "${render_s:-null}" \
                "$(grep '^  "stage_ms": {' "$sj" | sed 's/^  "stage_ms": //; s/,$//' | grep . || echo null)"
            printf ' "first_sample_s": %s, "compile_s": %s, "file_bytes": %s, "device_bytes": %s, "stats": %s}' \
                "${ttfs:-null}" "${compile_s/#-/null}" "${fbytes:-null}" \
                "$([ "$dmib" != - ] && echo $((fb > fa ? fb - fa : 0)) || echo null)" "$(jstr "stats/$tag.json")"
        } >>"$JS"
    done
    if [ -z "$KILN_DIR" ] && [ $KEEP = 0 ]; then rm -f "$kiln"; fi
done <<<"$LIST"
printf '\n]\n' >>"$JS"
[ -z "$KILN_DIR" ] && [ $KEEP = 0 ] && rmdir "$KDIR" 2>/dev/null
echo
cat "$MD"
echo
echo "wrote $MD and $JS ($failures failures)"
[ $failures = 0 ]
