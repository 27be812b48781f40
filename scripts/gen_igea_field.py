#!/usr/bin/env python3
"""Writes scenes/bench/igea_field_1b.json: a field of placed copies of the 268,686-triangle Igea head
(../shared/assets/meshes/igea/igea.ply), one course-JSON object each, under a sky and a sun. With
the default 4,000 copies the scene shows 1.07 billion triangles; kiln-compile stores the head once
(one Blas, 4,000 instances; docs/scene-format.md, "Instancing").

Usage: scripts/gen_igea_field.py [--count N] [--out PATH]
The layout is deterministic (no randomness): a grid of rows x columns, rotations and materials
cycling, so that the file is the same on every run."""

import argparse
import json
import math
import os

MATERIALS = {
    "sky": {"TYPE": "Emitting", "RGB": [0.6, 0.75, 1.0], "EMITTANCE": 0.6},
    "sun": {"TYPE": "Emitting", "RGB": [1.0, 0.9, 0.75], "EMITTANCE": 4.0},
    "floor": {"TYPE": "Diffuse", "RGB": [0.45, 0.45, 0.45]},
    "white": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]},
    "clay": {"TYPE": "Diffuse", "RGB": [0.75, 0.45, 0.3]},
    "gold": {"TYPE": "Pbr", "RGB": [1.0, 0.78, 0.34], "METALLIC": 1.0, "ROUGHNESS": 0.3},
    "copper": {"TYPE": "Pbr", "RGB": [0.95, 0.64, 0.54], "METALLIC": 1.0, "ROUGHNESS": 0.15},
    "plastic": {"TYPE": "Pbr", "RGB": [0.2, 0.35, 0.8], "METALLIC": 0.0, "ROUGHNESS": 0.4},
}
HEAD_MATERIALS = ["white", "clay", "gold", "copper", "plastic"]
MESH = "../../../shared/assets/meshes/igea/igea.ply"  # relative to scenes/bench/
SPACING = 2.4  # the head at SCALE 20 is about 2 units wide


def objects(count):
    columns = math.ceil(math.sqrt(count * 1.6))
    rows = math.ceil(count / columns)
    out = [
        {"TYPE": "sphere", "MATERIAL": "sky", "TRANS": [0, 0, 0], "SCALE": [2000, 2000, 2000]},
        {"TYPE": "cube", "MATERIAL": "sun", "TRANS": [-200, 300, 200], "ROTAT": [45, 0, 30], "SCALE": [250, 5, 250]},
        {"TYPE": "cube", "MATERIAL": "floor", "TRANS": [0, -0.05, 0], "SCALE": [1500, 0.1, 1500]},
    ]
    for i in range(count):
        r, c = divmod(i, columns)
        x = (c - (columns - 1) / 2) * SPACING
        z = -r * SPACING
        out.append({"TYPE": "mesh", "MATERIAL": HEAD_MATERIALS[i % len(HEAD_MATERIALS)], "FILE": MESH,
                    "TRANS": [round(x, 3), 0.99, round(z, 3)], "ROTAT": [0, (i * 37) % 360 - 180, 0],
                    "SCALE": [20, 20, 20]})
    return out, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=4000)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "scenes", "bench", "igea_field_1b.json"))
    a = ap.parse_args()
    objs, rows = objects(a.count)
    depth = rows * SPACING
    scene = {
        "Materials": MATERIALS,
        "Camera": {"RES": [1280, 720], "FOVY": 25.0, "ITERATIONS": 256, "DEPTH": 8, "FILE": "igea_field_1b",
                   "EYE": [0.0, 14.0, 12.0], "LOOKAT": [0.0, 0.0, round(-depth * 0.35, 2)], "UP": [0.0, 1.0, 0.0]},
        "Objects": objs,
    }
    with open(a.out, "w") as f:
        f.write("{\n")
        f.write('    "Materials": ' + json.dumps(scene["Materials"]) + ",\n")
        f.write('    "Camera": ' + json.dumps(scene["Camera"]) + ",\n")
        f.write('    "Objects": [\n')
        f.write(",\n".join("        " + json.dumps(o, separators=(",", ":")) for o in objs))
        f.write("\n    ]\n}\n")


if __name__ == "__main__":
    main()
