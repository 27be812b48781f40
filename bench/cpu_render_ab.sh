#!/usr/bin/env bash
# CPU full renders of two builds on the same machine, interleaved: each build compiles the scenes
# with its own kiln-compile and renders them with its own kiln-render (default --cpu-bvh), 400x400,
# 16 spp, every hardware thread, REPS times (default 3). One line per render: wall Mrays/s
# (kiln-render --stats), Mrays per CPU second (user + sys of the process), then per scene the two
# builds' median wall rates, their ratio, and whether the images are pixel-identical (idiff, when
# OpenImageIO's tools are installed). For issue 19's "today" build the commit it was filed against
# (f715d5d) in its own folder. Not a test.
#   bench/cpu_render_ab.sh OLD_BUILD NEW_BUILD [out-dir]
#   SCENES="cornell_reference:path cornell:bsdf ..." (name:integrator), REPS=3, RES=400x400, SPP=16
set -uo pipefail
cd "$(dirname "$0")/.." || exit 1
[ $# -ge 2 ] || { sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
old=$1 new=$2 out=${3:-out/cpu-render-ab}
mkdir -p "$out"
. bench/cpu_render_scenes.sh
echo "# $(date -u +%FT%TZ), old $old ($(cat "$old/COMMIT" 2> /dev/null || echo '?')), new $new, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) hardware threads"
echo "# ${RES:-400x400}, ${SPP:-16} spp; load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
median() { sort -g | awk '{v[NR] = $1} END {print v[int((NR + 1) / 2)]}'; }
for entry in $scenes; do
    scene=${entry%%:*} integrator=${entry##*:}
    for v in old new; do
        build=$old; [ $v = new ] && build=$new
        # --no-cache where the build's kiln-compile has a cache, so neither reads the other's entries.
        "$build/compiler/kiln-compile" "$(scene_json "$scene")" -o "$out/$scene.$v.kiln" --no-cache > /dev/null 2>&1 ||
            "$build/compiler/kiln-compile" "$(scene_json "$scene")" -o "$out/$scene.$v.kiln" > /dev/null ||
            { echo "$scene: $v kiln-compile failed"; continue 2; }
    done
    for rep in $(seq "${REPS:-3}"); do
        for v in old new; do
            build=$old; [ $v = new ] && build=$new
            /usr/bin/time -f "%U %S" -o "$out/time.txt" "$build/runtime/app/kiln-render" "$out/$scene.$v.kiln" --backend cpu \
                --res "${RES:-400x400}" --spp "${SPP:-16}" --integrator "$integrator" --stats -q \
                -o "$out/$scene.$integrator.$v.exr" > "$out/stats.txt" 2>&1
            wall=$(awk '/^rays\/s/ {print $2; exit}' "$out/stats.txt")
            rays=$(awk '/^rays traced/ {print $3; exit}' "$out/stats.txt")
            cpu=$(awk '{print $1 + $2}' "$out/time.txt")
            echo "$scene $integrator $v rep$rep: wall $wall Mrays/s, $rays Mrays in $cpu CPU s = $(awk -v r="$rays" -v c="$cpu" 'BEGIN {printf "%.2f", r / c}') Mrays per CPU s"
            echo "$wall" >> "$out/$scene.$integrator.$v.rates"
        done
    done
    o=$(median < "$out/$scene.$integrator.old.rates") n=$(median < "$out/$scene.$integrator.new.rates")
    rm -f "$out/$scene.$integrator."{old,new}.rates
    same=unknown
    if command -v idiff > /dev/null; then
        idiff -fail 0 -warn 0 "$out/$scene.$integrator.old.exr" "$out/$scene.$integrator.new.exr" > /dev/null 2>&1 && same=identical || same=different
    fi
    echo "== $scene $integrator: median wall Mrays/s old $o, new $n, new/old $(awk -v a="$n" -v b="$o" 'BEGIN {printf "%.2f", a / b}')x, images $same"
done
echo "# load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
