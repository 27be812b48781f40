#!/usr/bin/env bash
# Renders the glTF gallery (docs/gallery/gltf/*.png) on the CPU from scenes/gltf/*.json (written by
# scripts/make_gltf_scenes.py): the beauty image plus the albedo, normal and metal-roughness AOVs of
# each model. Needs a build (scripts/build.sh) and ../shared/assets. GALLERY_RES / GALLERY_SPP override.
set -euo pipefail
cd "$(dirname "$0")/.."
RES=${GALLERY_RES:-360x270}
SPP=${GALLERY_SPP:-128}
mkdir -p out/gallery/gltf docs/gallery/gltf
models=${*:-DamagedHelmet NormalTangentTest AlphaBlendModeTest TransmissionTest TextureCoordinateTest OrientationTest VertexColorTest TextureTransformTest TransmissionRoughnessTest}
for m in $models; do
    ./build/compiler/kiln-compile "scenes/gltf/$m.json" -o "out/gallery/gltf/$m.kiln" 2> >(grep -v '^warning' >&2) > /dev/null
    ./build/runtime/app/kiln-render "out/gallery/gltf/$m.kiln" --backend cpu --res "$RES" --spp "$SPP" --quiet \
        --aov albedo normal metal_rough -o "docs/gallery/gltf/$m.png" --stats | grep -E "rays/s" || true
done
ls docs/gallery/gltf
