#!/usr/bin/env bash
# compute-sanitizer memcheck on the instanced-scene fault (docs/cuda-backend.md "Known fault").
#   tar xzf .carry/trace.tgz && OUT=$OUT bash bench/diag/sanitize_run.sh [kiln-render]
set -uo pipefail
OUT=${OUT:-out/diag}
mkdir -p "$OUT"
T=.carry/trace
R=${1:-$T/bin/kiln-render}
N=/tmp/diagbin
mkdir -p $N
ln -sf "$PWD/$T/kiln/bin/kiln-compile" $N/kiln-compile
ln -sf "$PWD/$T/kiln/bin/kiln-dump" $N/kiln-dump
cp $R $N/kiln-render
CS=$(command -v compute-sanitizer || ls /usr/local/cuda*/bin/compute-sanitizer /usr/local/cuda*/compute-sanitizer/compute-sanitizer 2>/dev/null | head -1)
echo "compute-sanitizer: $CS" | tee "$OUT/sanitize.txt"
which cuda-gdb cuobjdump nvdisasm >> "$OUT/sanitize.txt" 2>&1
[ -f /tmp/c/kiln/dragons7m.kiln ] || timeout 120 bash $T/kiln/bench/render_bench.sh --bin $N --assets $T/kiln/assets \
    --out /tmp/c --keep-kiln --quick --only spheres1m,dragons7m > "$OUT/compile.txt" 2>&1
K=/tmp/c/kiln
for cfg in "dragons7m 256x256 256" "spheres1m 400x400 16"; do
    set -- $cfg
    echo "== memcheck $1 $2 x $3 --spread-samples on" >> "$OUT/sanitize.txt"
    timeout ${LIMIT:-200} $CS --tool memcheck --show-backtrace device --print-limit 12 \
        $N/kiln-render $K/$1.kiln -o /tmp/s.exr --res $2 --spp $3 --spread-samples on >> "$OUT/sanitize.txt" 2>&1
    echo "rc $?" >> "$OUT/sanitize.txt"
    grep -q "Invalid\|ERROR SUMMARY: [1-9]" "$OUT/sanitize.txt" && break
done
cat "$OUT/sanitize.txt" | head -150
