#!/usr/bin/env bash
# The main job: install dependencies, build the three tools, compile scenes/cornell.json and render
# it -- on the GPU at the scene's full settings (800x800, 256 spp) when an NVIDIA GPU is present,
# else on the CPU at 400x400 with the spp (up to 256) a short measurement says fits in about a
# minute. Says up front what it will render and about how long it will take. Extra arguments go to
# kiln-render.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh

cores=$(nproc)
cpu_budget_s=60 # the CPU render's target, with room for a busy machine: the render must end within 2 minutes
if [ -e /proc/driver/nvidia/version ] || nvidia-smi -L > /dev/null 2>&1; then
    gpu=1
    build_dir=${KILN_BUILD_DIR:-build}
    cuda_flag=()
else
    # Without a GPU the CUDA kernels (most of the build time: minutes per file on 2 cores) could
    # never run, so the demo builds the CPU-only tools in a folder of their own and leaves ./build,
    # whatever it holds, alone.
    gpu=0
    build_dir=${KILN_BUILD_DIR:-build-cpu}
    cuda_flag=(-DKILN_ENABLE_CUDA=OFF)
fi

echo "demo: building kiln-compile, kiln-render and kiln-dump in $build_dir/ ($cores cores$([ $gpu = 0 ] && echo ', no NVIDIA GPU: CPU backend only'))"
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DKILN_BUILD_TESTS=OFF "${cuda_flag[@]}" > /dev/null
cmake --build "$build_dir" --target kiln-compile kiln-render kiln-dump -j"$cores"

mkdir -p out
"$build_dir/compiler/kiln-compile" scenes/cornell.json -o out/cornell.kiln -v
"$build_dir/tools/kiln-dump" out/cornell.kiln
render=("$build_dir/runtime/app/kiln-render" out/cornell.kiln --backend auto)

# A short measurement (160x160 at 8 spp) gives this machine's samples per second.
"${render[@]}" -q --res 160x160 --spp 8 -o out/calibration.png --stats-json out/calibration.json
json_number() { sed -n "s/.*\"$1\": \([0-9.e+-]*\).*/\1/p" out/calibration.json | head -n 1; }
backend=$(sed -n 's/.*"backend": "\([a-z]*\)".*/\1/p' out/calibration.json)
samples=$(json_number samples)
seconds=$(json_number render)
rm -f out/calibration.png out/calibration.json
rate=$(awk -v n="$samples" -v s="$seconds" 'BEGIN { printf "%.0f", (s > 0 ? n / s : n * 1000) }')

if [ "$backend" = cuda ]; then
    settings=() # the scene's own: 800x800, 256 spp
    pixels=$((800 * 800)) spp=256
    what="800x800 at 256 spp on the GPU"
else
    # 400x400, with the spp that fits the budget at the measured rate (16..256).
    pixels=$((400 * 400))
    spp=$(awk -v r="$rate" -v p="$pixels" -v b="$cpu_budget_s" 'BEGIN { s = int(r * b / p); print (s < 16 ? 16 : (s > 256 ? 256 : s)) }')
    settings=(--res 400x400 --spp "$spp")
    what="400x400 at $spp spp on the CPU ($cores cores; the GPU renders 800x800 at 256 spp)"
fi
estimate=$(awk -v r="$rate" -v n="$((pixels * spp))" 'BEGIN { t = n / r; if (t < 90) printf "%.0f seconds", t; else printf "%.1f minutes", t / 60 }')
echo "demo: rendering $what: about $estimate (measured $(awk -v r="$rate" 'BEGIN { printf "%.2f", r / 1e6 }') M samples/s)"

"${render[@]}" -o out/cornell.png --stats "${settings[@]}" "$@"
echo "image: $(pwd)/out/cornell.png"
