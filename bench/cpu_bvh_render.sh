#!/usr/bin/env bash
# CPU renders with each traversal: compiles the seed scenes and bunny_cornell, renders each at
# 400x400, 16 spp on the CPU backend with `--cpu-bvh reference` and `--cpu-bvh wide`, interleaved,
# REPS times, and prints one line per render: wall-clock Mrays/s (kiln-render --stats) and Mrays per
# CPU second (rays / (user + sys) of the process, steadier than wall time on a shared machine), the
# load average, and whether the two images are identical. Not a test (docs/bvh.md, "The CPU wide
# BVH"). Usage: bench/cpu_bvh_render.sh [build-dir] [out-dir]
#   SCENES="cornell_reference:path cornell:bsdf ..." (name:integrator), REPS=2, RES=400x400, SPP=16
set -uo pipefail
cd "$(dirname "$0")/.." || exit 1
build="${1:-build}"
out="${2:-out/cpu-bvh-render}"
render="$build/runtime/app/kiln-render"
compile="$build/compiler/kiln-compile"
mkdir -p "$out"
. bench/cpu_render_scenes.sh
echo "# $(date -u +%FT%TZ), commit $(git rev-parse --short HEAD)$(git diff --quiet || echo +dirty)," \
     "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) hardware threads"
echo "# ${RES:-400x400}, ${SPP:-16} spp, every hardware thread; load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
for entry in $scenes; do
    scene=${entry%%:*} integrator=${entry##*:}
    [ -e "$out/$scene.kiln" ] || "$compile" "$(scene_json "$scene")" -o "$out/$scene.kiln" > /dev/null ||
        { echo "$scene: compile failed"; continue; }
    for rep in $(seq "${REPS:-2}"); do
        for bvh in reference wide; do
            img="$out/$scene-$integrator-$bvh.png"
            /usr/bin/time -f "%U %S" -o "$out/time.txt" "$render" "$out/$scene.kiln" --backend cpu \
                --res "${RES:-400x400}" --spp "${SPP:-16}" --integrator "$integrator" --stats -q \
                --cpu-bvh "$bvh" -o "$img" > "$out/stats.txt" 2>&1 || { echo "$scene $bvh: render failed"; continue; }
            wall=$(grep "rays/s" "$out/stats.txt" | awk '{print $2, $3}')
            # "rays traced  7.88 Mrays" (or krays, rays): in millions.
            rays=$(grep "rays traced" "$out/stats.txt" |
                awk '{ s = $4 == "Mrays" ? 1 : $4 == "krays" ? 1e-3 : 1e-6; printf "%.4f", $3 * s }')
            cpu=$(awk '{print $1 + $2}' "$out/time.txt")
            per_cpu=$(awk -v r="$rays" -v c="$cpu" 'BEGIN { if (c > 0) printf "%.2f", r / c; else print "-" }')
            echo "$scene $integrator $bvh rep$rep: wall $wall, ${rays} Mrays in ${cpu} CPU s = $per_cpu Mrays per CPU s, load $(cut -d' ' -f1 /proc/loadavg)"
        done
    done
    if cmp -s "$out/$scene-$integrator-reference.png" "$out/$scene-$integrator-wide.png"; then
        echo "$scene $integrator: images identical"
    else
        echo "$scene $integrator: IMAGES DIFFER"
    fi
done
