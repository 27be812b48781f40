#!/usr/bin/env bash
# One device call for the instanced-scene fault (docs/cuda-backend.md "Known fault"): compiles
# spheres1m and dragons7m with the trace bundle's compiler, then renders them with a diagnostic
# kiln-render (.carry/diag/kiln-render, built with instanced-fault-bounds-check.patch applied) in the
# configurations that faulted, and keeps each run's KILNDIAG lines (index out of its section).
#
#   tar xzf .carry/trace.tgz && tar xzf .carry/diag.tgz && OUT=$OUT bash bench/diag/instanced_fault_run.sh
set -uo pipefail
OUT=${OUT:-out/diag}
mkdir -p "$OUT"
T=.carry/trace
R=.carry/diag/kiln-render
N=/tmp/diagbin
mkdir -p $N
ln -sf "$PWD/$T/kiln/bin/kiln-compile" $N/kiln-compile
ln -sf "$PWD/$T/kiln/bin/kiln-dump" $N/kiln-dump
cp $R $N/kiln-render
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv > "$OUT/machine.txt" 2>&1
timeout 120 bash $T/kiln/bench/render_bench.sh --bin $N --assets $T/kiln/assets --out /tmp/c --keep-kiln --quick \
    --only spheres1m,dragons7m > "$OUT/compile.txt" 2>&1
ls -la /tmp/c/kiln >> "$OUT/compile.txt"
run() { # name, timeout, args...
    local name=$1 limit=$2; shift 2
    local t0=$SECONDS
    timeout $limit $N/kiln-render "$@" > /tmp/$name.log 2>&1
    local rc=$?
    {
        echo "== $name: rc $rc in $((SECONDS - t0)) s: kiln-render $*"
        grep -c KILNDIAG /tmp/$name.log | sed 's/^/KILNDIAG lines: /'
        grep KILNDIAG /tmp/$name.log | sed 's/ t [-0-9.e+a-z]*$//' | sort | uniq -c | sort -rn | head -20
        grep -v KILNDIAG /tmp/$name.log | tail -8
    } >> "$OUT/diag.txt"
}
K=/tmp/c/kiln
run dragons_spread_512 150 $K/dragons7m.kiln -o /tmp/d1.exr --res 512x512 --spp 256 --spread-samples on --stats
run spheres_spread_800 120 $K/spheres1m.kiln -o /tmp/d2.exr --res 800x800 --spp 16 --spread-samples on --stats
run dragons_spread_binary 150 $K/dragons7m.kiln -o /tmp/d3.exr --res 512x512 --spp 256 --spread-samples on --gpu-bvh binary --stats
run dragons_regen_control 100 $K/dragons7m.kiln -o /tmp/d4.exr --res 512x512 --spp 256 --stats
cat "$OUT/diag.txt"
