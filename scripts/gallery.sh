#!/usr/bin/env bash
# Renders the README gallery (docs/gallery/*.png) with the CPU backend from the seed's material
# showcase scenes in ../shared/assets/seed-scenes. Needs a build (scripts/build.sh) and python3.
# mats.json has no light of its own (the seed lit it with an environment map picked in its UI;
# environment maps come with the light-sampling work), so its gallery copy adds a dim emitting dome
# (a stand-in for a uniform sky) and one key panel above the camera: out/gallery/mats_lit.json
# shows exactly what was added.
set -euo pipefail
cd "$(dirname "$0")/.."
SEED=../shared/assets/seed-scenes/scenes
RES=${GALLERY_RES:-400x400}
SPP=${GALLERY_SPP:-512}
mkdir -p out/gallery docs/gallery
python3 - "$SEED/mats.json" out/gallery/mats_lit.json <<'PY'
import json, sys
scene = json.load(open(sys.argv[1], encoding="utf-8-sig"))
scene["Materials"]["gallery_light"] = {"TYPE": "Emitting", "RGB": [1.0, 1.0, 1.0], "EMITTANCE": 3.0}
scene["Materials"]["gallery_sky"] = {"TYPE": "Emitting", "RGB": [0.35, 0.38, 0.45], "EMITTANCE": 1.0}
scene["Objects"].append({"TYPE": "cube", "MATERIAL": "gallery_light", "TRANS": [1.5, 14.0, 26.0],
                         "ROTAT": [-35.0, 0.0, 0.0], "SCALE": [40.0, 0.2, 20.0]})
scene["Objects"].append({"TYPE": "sphere", "MATERIAL": "gallery_sky", "TRANS": [1.5, 0.0, 10.0],
                         "ROTAT": [0.0, 0.0, 0.0], "SCALE": [300.0, 300.0, 300.0]})
json.dump(scene, open(sys.argv[2], "w"), indent=1)
PY
render() { # name scene.json
    ./build/compiler/kiln-compile "$2" -o "out/gallery/$1.kiln" 2> >(grep -v '^warning' >&2)
    ./build/runtime/app/kiln-render "out/gallery/$1.kiln" --backend cpu --res "$RES" --spp "$SPP" \
        --quiet --stats -o "docs/gallery/$1.png" | grep -E "rays/s|render  "
}
render cornell "$SEED/cornell.json"
render microfacets "$SEED/microfacets.json"
render DoFtest "$SEED/DoFtest.json"
render mats_lit out/gallery/mats_lit.json
render kiln_cornell scenes/cornell.json
