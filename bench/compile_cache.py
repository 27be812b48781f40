#!/usr/bin/env python3
"""Cold vs warm kiln-compile with the compile cache (issue 18 part 2).

For each scene: a compile without the cache (--no-cache), a cold compile into an empty cache, an
unchanged warm compile, and the first compile after each edit (only the camera, only one material,
one mesh object moved), each edit starting from a copy of the cache the unchanged scene warmed.
Every run is repeated (--repeats, median reported) and gives its wall time (process start to exit)
and kiln-compile's own stage total (--json total_seconds, stages). The scene copies have their asset
paths made absolute so they can live in a temporary folder.

Per scene it also measures the floor no warm compile can go under on this machine: reading the
scene's input files (the scene, each asset it names, and for a glTF every file in its folder: its
buffers and images) and writing a file of the output's size the way kiln-compile does (a temporary
file, its blocks reserved with fallocate first, renamed over the previous output, no fsync), each
the median of --repeats; add the process start (`--version`) for the whole floor.

Usage: bench/compile_cache.py [--compile build/compiler/kiln-compile] [--repeats 3]
                              [--out bench/results/DATE-compile-cache] [SCENE.json ...]
"""

import argparse
import copy
import datetime
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_SCENES = ["scenes/bench/dragons7m.json", "scenes/gltf/DamagedHelmet.json", "scenes/env/glossy_env.json",
                  "scenes/bench/spheres1m.json"]
ASSET_KEYS = ("FILE", "PATH", "FILENAME")


def absolute_assets(node, folder, inside_camera=False):
    """Asset paths of a scene made absolute (the Camera's FILE is the output name, not a path)."""
    if isinstance(node, dict):
        out = {}
        for k, v in node.items():
            if k in ASSET_KEYS and isinstance(v, str) and not inside_camera and not os.path.isabs(v):
                candidate = os.path.normpath(os.path.join(folder, v))
                out[k] = candidate if os.path.exists(candidate) else v
            else:
                out[k] = absolute_assets(v, folder, inside_camera or k == "Camera")
        return out
    if isinstance(node, list):
        return [absolute_assets(v, folder, inside_camera) for v in node]
    return node


def edit_camera(scene):
    eye = scene["Camera"]["EYE"]
    scene["Camera"]["EYE"] = [eye[0] + 0.25, eye[1], eye[2]]
    return "Camera/EYE x + 0.25"


def edit_material(scene):
    name = next(iter(scene["Materials"]))
    rgb = scene["Materials"][name].get("RGB", [0.5, 0.5, 0.5])
    scene["Materials"][name]["RGB"] = [min(1.0, c * 0.9 + 0.05) for c in rgb]
    return "Materials/%s/RGB changed" % name


def edit_mesh(scene):
    """Moves one mesh object (the first mesh or glTF placement; an analytic shape if none)."""
    for i, o in enumerate(scene.get("Objects", [])):
        if o.get("TYPE", "").lower() in ("mesh", "gltf"):
            o["TRANS"] = [o["TRANS"][0] + 0.1, o["TRANS"][1], o["TRANS"][2]]
            return "Objects/%d/TRANS x + 0.1 (%s)" % (i, os.path.basename(o.get("FILE", "")))
    for i, g in enumerate(scene.get("GLTF", [])):
        t = g.get("TRANS", [0, 0, 0])
        g["TRANS"] = [t[0] + 0.1, t[1], t[2]]
        return "GLTF/%d/TRANS x + 0.1 (%s)" % (i, os.path.basename(g.get("PATH", "")))
    o = scene["Objects"][0]
    o["TRANS"] = [o["TRANS"][0] + 0.1, o["TRANS"][1], o["TRANS"][2]]
    return "Objects/0/TRANS x + 0.1 (%s; no mesh in the scene)" % o.get("TYPE")


def run_compile(compile_path, scene_path, out_path, cache_args):
    cmd = [compile_path, scene_path, "-o", out_path, "--json"] + cache_args
    start = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if p.returncode != 0:
        sys.exit("kiln-compile failed: %s\n%s" % (" ".join(cmd), p.stderr))
    summary = json.loads(p.stdout)
    return {"wall": wall, "total": summary["total_seconds"],
            "stages": {s["name"]: s["seconds"] for s in summary["stages"]}, "cache": summary.get("cache"),
            "bytes": summary["output"]["bytes"]}


def startup_seconds(compile_path, repeats):
    """Median wall time of `kiln-compile --version`: the process start (dynamic loader, static
    initialisers of the linked libraries) that every compile pays before its first stage."""
    walls = []
    for _ in range(max(repeats, 5)):
        start = time.perf_counter()
        subprocess.run([compile_path, "--version"], capture_output=True, check=True)
        walls.append(time.perf_counter() - start)
    return statistics.median(walls)


def asset_files(scene):
    """The input files a compile of `scene` reads: the assets it names (made absolute) and, for a
    glTF, the files beside it (its .bin buffers and images)."""
    files = set()

    def walk(node, inside_camera=False):
        if isinstance(node, dict):
            for k, v in node.items():
                if k in ASSET_KEYS and isinstance(v, str) and not inside_camera and os.path.isfile(v):
                    files.add(v)
                    if v.lower().endswith((".gltf", ".glb")):
                        folder = os.path.dirname(v)
                        files.update(os.path.join(folder, f) for f in os.listdir(folder)
                                     if os.path.isfile(os.path.join(folder, f)))
                else:
                    walk(v, inside_camera or k == "Camera")
        elif isinstance(node, list):
            for v in node:
                walk(v, inside_camera)
    walk(scene)
    return sorted(files)


def floor_seconds(scene_path, scene, out_bytes, folder, repeats):
    """Median seconds to read the compile's input files, and to write `out_bytes` bytes as
    kiln-compile writes its output (temporary file beside it, renamed over the previous one)."""
    inputs = [scene_path] + asset_files(scene)
    reads, writes = [], []
    block = bytes(range(256)) * 4096  # 1 MiB
    target = os.path.join(folder, "floor.out")
    for _ in range(max(repeats, 3)):
        start = time.perf_counter()
        for path in inputs:
            with open(path, "rb") as f:
                while f.read(1 << 24):
                    pass
        reads.append(time.perf_counter() - start)
        start = time.perf_counter()
        temp = target + ".tmp"
        with open(temp, "wb") as f:
            if out_bytes > 0 and hasattr(os, "posix_fallocate"):
                os.posix_fallocate(f.fileno(), 0, out_bytes)  # kiln-compile reserves its output too
            left = out_bytes
            while left > 0:
                left -= f.write(block[:min(left, len(block))])
        os.rename(temp, target)
        writes.append(time.perf_counter() - start)
    os.remove(target)
    return {"read_inputs": statistics.median(reads), "write_output": statistics.median(writes),
            "input_bytes": sum(os.path.getsize(p) for p in inputs), "output_bytes": out_bytes}


def median_run(runs):
    """The run with the median wall time (its stages and counts kept together)."""
    ordered = sorted(runs, key=lambda r: r["wall"])
    return ordered[len(ordered) // 2]


def cache_counts(r):
    c = r["cache"]
    return "-" if c is None else "%d/%d/%d" % (c["hits"], c["misses"], c["stored"])


def bench_scene(compile_path, scene_rel, repeats, work):
    src = os.path.join(ROOT, scene_rel)
    with open(src) as f:
        base = absolute_assets(json.load(f), os.path.dirname(src))
    name = os.path.splitext(os.path.basename(src))[0]
    folder = os.path.join(work, name)
    os.makedirs(folder)

    def write_scene(label, scene):
        path = os.path.join(folder, label + ".json")
        with open(path, "w") as f:
            json.dump(scene, f, indent=1)
        return path

    base_path = write_scene("base", base)
    out = os.path.join(folder, "out.kiln")
    rows = {}
    rows["no cache"] = median_run([run_compile(compile_path, base_path, out, ["--no-cache"]) for _ in range(repeats)])
    cold_runs = []
    warm_cache = os.path.join(folder, "warm-cache")
    for i in range(repeats):
        cache = os.path.join(folder, "cold-%d" % i)
        cold_runs.append(run_compile(compile_path, base_path, out, ["--cache", cache]))
        if i == 0:
            shutil.copytree(cache, warm_cache)
        shutil.rmtree(cache)
    rows["cold"] = median_run(cold_runs)
    rows["warm, unchanged"] = median_run(
        [run_compile(compile_path, base_path, out, ["--cache", warm_cache]) for _ in range(repeats)])
    edits = {}
    for label, edit in (("camera", edit_camera), ("material", edit_material), ("mesh moved", edit_mesh)):
        scene = copy.deepcopy(base)
        edits[label] = edit(scene)
        path = write_scene(label.replace(" ", "_"), scene)
        runs = []
        for i in range(repeats):
            cache = os.path.join(folder, "edit-cache")
            shutil.copytree(warm_cache, cache)
            runs.append(run_compile(compile_path, path, out, ["--cache", cache]))
            shutil.rmtree(cache)
        rows["warm, " + label] = median_run(runs)
    floor = floor_seconds(base_path, base, rows["cold"]["bytes"], folder, repeats)
    return name, rows, edits, floor


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="*", default=DEFAULT_SCENES)
    ap.add_argument("--compile", default=os.path.join(ROOT, "build/compiler/kiln-compile"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=os.path.join(ROOT, "bench/results",
                                                  datetime.date.today().isoformat() + "-compile-cache"))
    args = ap.parse_args()
    work = tempfile.mkdtemp(prefix="kiln-cache-bench-")
    results = {}
    startup = startup_seconds(args.compile, args.repeats)
    print("kiln-compile --version: %.3f s wall (median)" % startup, flush=True)
    lines = ["| scene | run | wall s | stages s | % of cold (wall) | % of cold (stages) | hits/misses/stored | "
             "parse+import | trees | emit | write |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    floors = ["| scene | inputs MiB | read inputs s | output MiB | write output s | floor s (start + read + write) |",
              "|---|---|---|---|---|---|"]
    try:
        for scene in args.scenes:
            name, rows, edits, floor = bench_scene(args.compile, scene, args.repeats, work)
            results[name] = {"runs": rows, "edits": edits, "floor": floor}
            floors.append("| %s | %.1f | %.3f | %.1f | %.3f | %.3f |" % (
                name, floor["input_bytes"] / 2**20, floor["read_inputs"], floor["output_bytes"] / 2**20,
                floor["write_output"], startup + floor["read_inputs"] + floor["write_output"]))
            cold = rows["cold"]
            for label, r in rows.items():
                st = r["stages"]
                trees = st.get("bvh build", 0.0) + st.get("blas build", 0.0)
                lines.append("| %s | %s | %.3f | %.3f | %.0f %% | %.0f %% | %s | %.3f | %.3f | %.3f | %.3f |" % (
                    name, label, r["wall"], r["total"], 100.0 * r["wall"] / cold["wall"],
                    100.0 * r["total"] / cold["total"], cache_counts(r), st.get("parse + import", 0.0), trees,
                    st.get("emit", 0.0), st.get("write", 0.0)))
            print("\n".join(lines[-len(rows):]), flush=True)
            print(floors[-1], flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    with open(args.out + ".json", "w") as f:
        json.dump({"compile": args.compile, "repeats": args.repeats, "startup_seconds": startup, "scenes": results},
                  f, indent=1)
    with open(args.out + ".table.md", "w") as f:
        f.write("kiln-compile --version: %.3f s wall (median)\n\n" % startup)
        f.write("\n".join(lines) + "\n\n")
        f.write("\n".join(floors) + "\n")
    print("wrote %s.json and %s.table.md" % (args.out, args.out))


if __name__ == "__main__":
    main()
