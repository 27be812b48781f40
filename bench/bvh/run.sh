#!/usr/bin/env bash
# Runs bench/bvh (Kiln's builders against Embree) over the shared meshes, the large glTF models and
# the bench scenes, one input per process, and writes bench/results/<date>-bvh-vs-embree.{md,json}
# and the chart docs/bvh-vs-embree.png. Not a test. Usage: bench/bvh/run.sh [build-dir] [extra args]
# (e.g. --threads 1 --only kiln-binned). KILN_BVH_TAG=-1t names the results <date>-bvh-vs-embree-1t.
set -euo pipefail
cd "$(dirname "$0")/../.."
build="${1:-build}"
shift || true
cmake --build "$build" --target bvh_embree_bench -j2
bench="${KILN_BVH_BENCH:-$build/bench/bvh/bvh_embree_bench}"
assets=../shared/assets
date=$(date -u +%Y-%m-%d)
commit=$(git rev-parse --short HEAD)$(git diff --quiet || echo "+dirty")
parts=$(mktemp -d)
inputs=(
    "$assets/meshes/stanford-bunny/bun_zipper.ply"
    "$assets/meshes/armadillo/armadillo.obj"
    "$assets/meshes/igea/igea.ply"
    "$assets/meshes/lionstatue/lionstatue.obj"
    "$assets/meshes/nefertiti/nefertiti.obj"
    "$assets/meshes/ogre/ogre.obj"
    "$assets/meshes/tinybvh-gltf/drone/scene.gltf"
    "$assets/gltf/MetalRoughSpheresNoTextures/MetalRoughSpheresNoTextures.gltf"
    scenes/bench/bunny_cornell.json
    scenes/bench/spheres1m.json
    scenes/bench/dragons7m.json
    scenes/bench/dragons_box7m.json
)
i=0
for in in "${inputs[@]}"; do
    i=$((i + 1))
    "$bench" --commit "$commit" --json "$parts/$(printf %02d $i).json" --md "$parts/$(printf %02d $i).md" "$@" "$in" >/dev/null
done
out="bench/results/$date-bvh-vs-embree${KILN_BVH_TAG:-}"
python3 - "$parts" "$out" <<'PY'
import glob, json, sys
parts, out = sys.argv[1], sys.argv[2]
docs = [json.load(open(p)) for p in sorted(glob.glob(parts + "/*.json"))]
merged = docs[0]
merged["inputs"] = [i for d in docs for i in d["inputs"]]
merged["machine"]["load_average_per_input"] = [d["machine"]["load_average_at_end"] for d in docs]
merged["machine"]["load_average_at_end"] = docs[-1]["machine"]["load_average_at_end"]
json.dump(merged, open(out + ".json", "w"), indent=2)
mds = [open(p).read() for p in sorted(glob.glob(parts + "/*.md"))]
head = mds[0].split("\n## ")[0]
head = head.replace(docs[0]["machine"]["load_average_at_end"], docs[-1]["machine"]["load_average_at_end"])
tables = ["## " + m.split("\n## ", 1)[1] for m in mds]
open(out + ".md", "w").write(head.rstrip() + "\n\n" + "\n".join(t.rstrip() + "\n" for t in tables))
PY
chart="docs/bvh/bvh-vs-embree${KILN_BVH_TAG:-}.png"
"$bench" --chart "$out.json" "$chart"
echo "wrote $out.md $out.json $chart"
