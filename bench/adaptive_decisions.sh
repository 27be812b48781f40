#!/usr/bin/env bash
# Where an adaptive render's time goes between passes: for each scene and goal, the render stage,
# the GPU (or CPU) time of the passes, the decision points run and their host seconds (reading the
# sums, the rule, writing the stop words), or their device seconds where the backend decides
# (kiln-render --stats-json "adaptive"), beside the uniform
# render of --min-spp samples. Usage: bench/adaptive_decisions.sh KILN_RENDER SCENE_DIR [BACKEND]
# [RES]; SCENE_DIR holds NAME.kiln for the bench scenes. Prints a Markdown table.
set -euo pipefail
R=$1
S=$2
BACKEND=${3:-cuda}
RES=${4:-512x512}
W=$(mktemp -d)
echo "| scene | goal E 0.2 | render s | passes s | decisions (on device) | sums s | rule s | stop words s | device s | uniform 16 spp s |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for s in cornell glossy_env rough_glass DoFtest sky_object; do
    [ -f "$S/$s.kiln" ] || continue
    "$R" "$S/$s.kiln" --backend "$BACKEND" --res "$RES" --spp 16 --seed 1 -q --stats-json "$W/u.json" -o "$W/u.exr"
    for g in mean pixel; do
        "$R" "$S/$s.kiln" --backend "$BACKEND" --res "$RES" --spp 1024 --target-noise 0.2 --min-spp 16 \
            --adaptive-goal $g --seed 1 -q --stats-json "$W/a.json" -o "$W/a.exr"
        python3 - "$W/a.json" "$W/u.json" "$s" "$g" <<'PY'
import json, sys
a, u = (json.load(open(p)) for p in sys.argv[1:3])
d = a["adaptive"]["decision_seconds"]
passes = sum(a.get("stage_ms", {}).values()) / 1000.0
print("| %s | %s | %.3f | %.3f | %d (%d) | %.3f | %.3f | %.3f | %.3f | %.3f |" % (
    sys.argv[3], sys.argv[4], a["stage_seconds"]["render"], passes, a["adaptive"]["decisions"],
    a["adaptive"].get("decisions_on_device", 0), d["read"], d["rule"], d["write"], d.get("device", 0.0),
    u["stage_seconds"]["render"]))
PY
    done
done
rm -rf "$W"
