#!/usr/bin/env python3
"""Writes scenes/gltf/<model>.json: one glTF model from ../shared/assets/gltf framed by a camera in
front of it (+Z looking at -Z, the glTF forward axis), on a grey floor, lit by a large overhead
panel and a dim emitting dome (a stand-in for a sky until a scene names an environment map).
The frame comes from the model's bounds, measured by compiling it once (kiln-compile + kiln-dump).
Usage: scripts/make_gltf_scenes.py BUILD_DIR MODEL [MODEL ...]"""
import json, math, os, subprocess, sys, tempfile

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
build, models = sys.argv[1], sys.argv[2:]
assets = os.path.join(root, "..", "shared", "assets", "gltf")

def model_path(name):
    d = os.path.join(assets, name)
    for ext in (".gltf", ".glb"):
        if os.path.exists(os.path.join(d, name + ext)):
            return os.path.join(d, name + ext)
    sub = os.path.join(d, "glTF-Binary", name + ".glb")
    if os.path.exists(sub):
        return sub
    raise SystemExit(f"{name}: no .gltf/.glb under {d}")

def scene(name, rel, bounds, res=(480, 360)):
    lo, hi = bounds
    c = [(a + b) / 2 for a, b in zip(lo, hi)]
    size = max(b - a for a, b in zip(lo, hi))
    fovy = 20.0  # half angle
    dist = 0.5 * size / math.tan(math.radians(fovy)) * 1.25 + (hi[2] - lo[2]) / 2
    floor_y = lo[1] - 0.001 * size
    return {
        "Materials": {
            "floor": {"TYPE": "Diffuse", "RGB": [0.55, 0.55, 0.55]},
            "panel": {"TYPE": "Emitting", "RGB": [1.0, 1.0, 1.0], "EMITTANCE": 4.0},
            "sky": {"TYPE": "Emitting", "RGB": [0.4, 0.42, 0.48], "EMITTANCE": 1.0},
        },
        "Camera": {"RES": list(res), "FOVY": fovy, "ITERATIONS": 256, "DEPTH": 8, "FILE": name,
                   "EYE": [c[0], c[1] + 0.15 * size, c[2] + dist], "LOOKAT": c, "UP": [0.0, 1.0, 0.0]},
        "Objects": [
            {"TYPE": "cube", "MATERIAL": "floor", "TRANS": [c[0], floor_y - 0.05 * size, c[2]],
             "ROTAT": [0, 0, 0], "SCALE": [20 * size, 0.1 * size, 20 * size]},
            {"TYPE": "cube", "MATERIAL": "panel", "TRANS": [c[0] + size, hi[1] + 2 * size, c[2] + 1.5 * size],
             "ROTAT": [-30, 0, 20], "SCALE": [2 * size, 0.02 * size, 2 * size]},
            {"TYPE": "sphere", "MATERIAL": "sky", "TRANS": c, "ROTAT": [0, 0, 0],
             "SCALE": [60 * size, 60 * size, 60 * size]},
        ],
        "GLTF": [{"PATH": rel, "TRANS": [0, 0, 0], "ROT": [0, 0, 0], "SCALE": [1, 1, 1], "NodeTransforms": True}],
    }

out_dir = os.path.join(root, "scenes", "gltf")
os.makedirs(out_dir, exist_ok=True)
for name in models:
    path = model_path(name)
    rel = os.path.relpath(path, out_dir)
    probe = scene(name, rel, ([-1, -1, -1], [1, 1, 1]))
    probe["Objects"] = []
    with tempfile.TemporaryDirectory() as tmp:
        js, kf = os.path.join(out_dir, f".probe_{name}.json"), os.path.join(tmp, "m.kiln")
        json.dump(probe, open(js, "w"))
        try:
            subprocess.run([os.path.join(build, "compiler", "kiln-compile"), js, "-o", kf], check=True,
                           stderr=subprocess.DEVNULL)
            dump = json.loads(subprocess.run([os.path.join(build, "tools", "kiln-dump"), kf, "--json"],
                                             check=True, capture_output=True, text=True).stdout)
        finally:
            os.remove(js)
    b = dump["bounds"]
    js = os.path.join(out_dir, name + ".json")
    json.dump(scene(name, rel, (b["min"], b["max"])), open(js, "w"), indent=1)
    print("wrote", os.path.relpath(js, root))
