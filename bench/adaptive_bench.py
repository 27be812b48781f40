#!/usr/bin/env python3
"""Adaptive sampling against uniform sampling (kiln-render --target-noise, issue 18 part 1).

For each scene: a reference render at REF_SPP (another seed), uniform renders at a ladder of spp and
adaptive renders at a ladder of --target-noise values for each --adaptive-goal (--spp as the upper
bound); for each, the time and the mean relative error against the reference, mean over pixels and
channels of |I - R| / (R + 0.01), computed by oiiotool. The speed-up at equal error is the uniform
time interpolated (log-log) at the adaptive render's error, over its time; also for the root mean
square of the same relative error (which weighs the worst pixels more).

Time (--clock): cpu = the kiln-render process's user + system CPU seconds (getrusage of the child:
on a loaded machine wall time measures the other jobs too; it includes loading the scene and
writing the image), render = --stats-json stage_seconds.render (wall; the default on cuda).

The reference's own noise floors every measured error (a 64-spp image against a 2048-spp reference
carries 1/32 of the reference's variance, a 512-spp one 1/4). Independent noise adds in quadrature,
e^2 = c^2 / n + f^2 with the floor f^2 = c^2 / REF_SPP, so c^2 is fitted on the uniform ladder (the
mean of e_n^2 / (1/n + 1/REF_SPP)) and every error is also reported corrected, sqrt(e^2 - f^2).
Exact in the mean for the squared (RMS) metric; for the mean absolute metric it is exact where the
noise is Gaussian and the image's noise is proportional to the reference's (uniform renders); where
it is not (adaptive renders) sum sqrt(a^2 + b^2) >= sqrt(sum a^2 + sum b^2) leaves part of the
floor in, so the corrected adaptive errors are if anything too high (speed-ups too low).

Writes bench/results/adaptive/<date>-<backend>.md (table), .json (every point) and one error-vs-time
PNG chart per scene (pure Python: no plotting library on the build machine).

Usage: adaptive_bench.py BUILD_DIR [--backend cpu|cuda] [--res 64x64] [--ref-spp 8192] [--threads 0]
       [--scenes a.json,b.json | --kiln-dir DIR] [--phase all|render|analyze] [--work DIR]
       [--goals mean,mean-samples,pixel] [--clock cpu|render] [--uniform-spp ...] [--targets ...] [--max-spp N]
       [--reuse-ref] [--repeat N] [--name BASE] [--render-args "ARGS"] [--error-tool kiln-exr-error]
--phase render writes only the images and stats (for a GPU machine without oiiotool: carry
kiln-render and compiled scenes there with --kiln-dir); --phase analyze reads them back from --work.
"""

import argparse
import datetime
import json
import math
import os
import re
import resource
import struct
import subprocess
import sys
import zlib

ARGS = None
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_SCENES = [
    "scenes/cornell.json",                                # small-light Cornell box
    "scenes/env/glossy_env.json",                         # glossy, environment-lit
    "scenes/env/rough_glass.json",                        # glass
    "../shared/assets/seed-scenes/scenes/DoFtest.json",   # depth of field
    "bench/adaptive_scenes/sky_object.json",              # env-lit objects on a plain sky (half the image)
]
# The ladders of bench/results/adaptive/2026-12-21-cpu.md (2026-12-20 used uniform to 256 spp,
# targets 0.2-0.03, --max-spp 512 and a 2048-spp reference).
UNIFORM_SPP = [16, 32, 64, 128, 256, 512, 1024]
TARGETS = [0.3, 0.2, 0.1, 0.05]
GOALS = ["mean", "pixel"]


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("failed (%d): %s\n%s" % (r.returncode, " ".join(cmd), r.stderr))
    return r.stdout


def children_cpu_seconds():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def render(args, kiln, out, spp, seed, extra=(), repeat=1):
    """The render's --stats-json, with "process_cpu_seconds" (the kiln-render process; the least
    of `repeat` identical runs: the image is the same, the load of the machine is not) added."""
    stats = out + ".json"
    if args.phase == "analyze":  # rendered elsewhere: read the stats back
        with open(stats) as f:
            return json.load(f)
    cpu = float("inf")
    for _ in range(repeat):
        before = children_cpu_seconds()
        run([args.render, kiln, "--backend", args.backend, "--res", args.res, "--spp", str(spp),
             "--seed", str(seed), "--threads", str(args.threads), "-q", "--stats-json", stats, "-o", out]
            + args.render_args.split() + list(extra))
        cpu = min(cpu, children_cpu_seconds() - before)
    with open(stats) as f:
        s = json.load(f)
    s["process_cpu_seconds"] = cpu
    with open(stats, "w") as f:
        json.dump(s, f)
    return s


def reference(args, kiln, ref):
    """The reference render's stats; with --reuse-ref an existing one of REF_SPP is kept."""
    if args.reuse_ref and os.path.exists(ref) and os.path.exists(ref + ".json"):
        with open(ref + ".json") as f:
            s = json.load(f)
        if s["spp_rendered"] == args.ref_spp:
            s.setdefault("process_cpu_seconds", float("nan"))  # rendered outside the bench
            return s
    return render(args, kiln, ref, args.ref_spp, 1000)


def seconds(args, stats):
    return stats["process_cpu_seconds"] if args.clock == "cpu" else stats["stage_seconds"]["render"]


def fit_floor(uniform, key, ref_spp):
    """The reference's noise floor f^2 for metric `key`, fitted on the uniform ladder (module doc)."""
    c2 = [p[key] ** 2 / (1.0 / p["spp"] + 1.0 / ref_spp) for p in uniform]
    return sum(c2) / len(c2) / ref_spp


def corrected(error, floor2):
    # An error at or below the floor (noise in the fit) stays a small positive number for the log-log fit.
    return math.sqrt(max(error * error - floor2, 0.01 * error * error))


def relative_error(image, reference):
    """(mean, root mean square) over pixels and channels of |I - R| / (R + 0.01): by --error-tool
    (kiln-exr-error) where given, else oiiotool; kept in the image's stats JSON ("bench_error"), so
    a render phase with the tool can send back numbers instead of images and analyze reads them."""
    stats = image + ".json"
    if os.path.exists(image) and (ARGS.error_tool or ARGS.phase != "render"):
        mean, rms = (tool_error if ARGS.error_tool else oiiotool_error)(image, reference)
        with open(stats) as f:
            s = json.load(f)
        s["bench_error"] = [mean, rms]
        with open(stats, "w") as f:
            json.dump(s, f)
        return mean, rms
    if os.path.exists(stats):
        with open(stats) as f:
            kept = json.load(f).get("bench_error")
        if kept:
            return kept[0], kept[1]
    return float("nan"), float("nan")


def tool_error(image, reference):
    fields = run([ARGS.error_tool, reference, image]).split()
    return float(fields[1]), float(fields[2])


def oiiotool_error(image, reference):
    rel = [image, reference, "--absdiff", reference, "--addc", "0.01", "--div"]
    means = []
    for square in (False, True):
        text = run(["oiiotool"] + rel + (["--dup", "--mul"] if square else []) + ["--printstats"])
        m = re.search(r"Stats Avg: ([0-9.eE+-]+) ([0-9.eE+-]+) ([0-9.eE+-]+)", text)
        if not m:
            sys.exit("no stats from oiiotool:\n" + text)
        means.append(sum(float(v) for v in m.groups()) / 3.0)
    return means[0], math.sqrt(means[1])


def pixel_means(image):
    """Mean over the colour channels of every pixel, row by row (oiiotool --dumpdata)."""
    text = run(["oiiotool", "--dumpdata", image])
    return [sum(float(v) for v in m.groups()) / 3.0 for m in
            re.finditer(r"Pixel \(\d+, \d+\): (\S+) (\S+) (\S+)", text)]


def ideal_gain(a, spp_a, b, spp_b, width, floor=0.01):
    """What the best allocation could save, if every pixel's spread were known: the per-sample
    relative spread r from two independent renders a, b (Var(a - b) = sigma^2 (1/n_a + 1/n_b)),
    pooled over 3x3 against max(mean, floor) as the mean goal pools it; returns (mean(r)^2 / M^3,
    mean(r^2) / mean(r)^2): the uniform samples over the r^(2/3) allocation's for equal mean error,
    and the pixel goal's samples over uniform's. The pooling smooths real variation (an
    underestimate), the one pair per pixel adds noise (an overestimate). NaN without the images
    (a render phase that kept only the numbers)."""
    if not (os.path.exists(a) and os.path.exists(b)):
        return float("nan"), float("nan")
    pa, pb = pixel_means(a), pixel_means(b)
    height = len(pa) // width
    scale = 1.0 / (1.0 / spp_a + 1.0 / spp_b)
    r = []
    for y in range(height):
        for x in range(width):
            d2 = total = 0.0
            k = 0
            for v in range(max(0, y - 1), min(height, y + 2)):
                for u in range(max(0, x - 1), min(width, x + 2)):
                    q = v * width + u
                    d2 += scale * (pa[q] - pb[q]) ** 2
                    total += (pa[q] * spp_a + pb[q] * spp_b) / (spp_a + spp_b)
                    k += 1
            r.append(math.sqrt(d2 / k) / max(total / k, floor))
    mean_r = sum(r) / len(r)
    m = sum(v ** (2.0 / 3.0) for v in r) / len(r)
    mean_r2 = sum(v * v for v in r) / len(r)
    return mean_r ** 2 / m ** 3, mean_r2 / mean_r ** 2


def interpolate_time(uniform, error, key, cost="seconds"):
    """Uniform render `cost` (time, or "spp") at `error` (of metric `key`), log-log between the
    ladder points around it."""
    pts = sorted(uniform, key=lambda p: -p[key])  # error falls as time grows
    for a, b in zip(pts, pts[1:]):
        if b[key] <= error <= a[key]:
            t = (math.log(error) - math.log(a[key])) / (math.log(b[key]) - math.log(a[key]))
            return math.exp(math.log(a[cost]) + t * (math.log(b[cost]) - math.log(a[cost])))
    # Outside the ladder: extend the nearest segment.
    a, b = (pts[-2], pts[-1]) if error < pts[-1][key] else (pts[0], pts[1])
    slope = (math.log(b[cost]) - math.log(a[cost])) / (math.log(b[key]) - math.log(a[key]))
    return math.exp(math.log(b[cost]) + slope * (math.log(error) - math.log(b[key])))


# --- A small PNG line chart (3x5 pixel font) ---------------------------------------------------
FONT = {
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111", "3": "111001111001111",
    "4": "101101111001001", "5": "111100111001111", "6": "111100111101111", "7": "111001001001001",
    "8": "111101111101111", "9": "111101111001111", ".": "000000000000010", "-": "000000111000000",
    "_": "000000000000111", " ": "000000000000000", "/": "001001010100100", "%": "101001010100101",
    "A": "010101111101101", "B": "110101110101110", "C": "111100100100111", "D": "110101101101110",
    "E": "111100110100111", "F": "111100110100100", "G": "111100101101111", "H": "101101111101101",
    "I": "111010010010111", "J": "001001001101111", "K": "101101110101101", "L": "100100100100111",
    "M": "101111111101101", "N": "110101101101101", "O": "111101101101111", "P": "111101111100100",
    "Q": "111101101111001", "R": "110101110101101", "S": "111100111001111", "T": "111010010010010",
    "U": "101101101101111", "V": "101101101101010", "W": "101101111111101", "X": "101101010101101",
    "Y": "101101010010010", "Z": "111001010100111", "(": "010100100100010", ")": "010001001001010",
    ":": "000010000010000", "=": "000111000111000",
}


class Canvas:
    def __init__(self, w, h):
        self.w, self.h = w, h
        self.px = bytearray([255] * (w * h * 3))

    def dot(self, x, y, c):
        if 0 <= x < self.w and 0 <= y < self.h:
            i = 3 * (y * self.w + x)
            self.px[i:i + 3] = bytes(c)

    def line(self, x0, y0, x1, y1, c, width=1):
        n = max(abs(x1 - x0), abs(y1 - y0), 1)
        for k in range(n + 1):
            x = round(x0 + (x1 - x0) * k / n)
            y = round(y0 + (y1 - y0) * k / n)
            for dx in range(width):
                for dy in range(width):
                    self.dot(x + dx, y + dy, c)

    def text(self, x, y, s, c=(0, 0, 0), scale=2):
        for ch in s.upper():
            glyph = FONT.get(ch, FONT[" "])
            for r in range(5):
                for col in range(3):
                    if glyph[r * 3 + col] == "1":
                        for dx in range(scale):
                            for dy in range(scale):
                                self.dot(x + col * scale + dx, y + r * scale + dy, c)
            x += 4 * scale

    def png(self, path):
        raw = b"".join(b"\x00" + bytes(self.px[3 * self.w * y:3 * self.w * (y + 1)]) for y in range(self.h))

        def chunk(kind, data):
            return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        with open(path, "wb") as f:
            f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", self.w, self.h, 8, 2, 0, 0, 0))
                    + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def chart(path, title, series, y_label, x_label="RENDER SECONDS"):
    """Log-log error (y) against render seconds (x); `series`: (name, colour, [(t, e)...])."""
    W, H, L, R, T, B = 640, 420, 80, 20, 40, 50
    c = Canvas(W, H)
    ts = [t for _, _, pts in series for t, _ in pts]
    es = [e for _, _, pts in series for _, e in pts]
    lt0, lt1 = math.floor(math.log10(min(ts))), math.ceil(math.log10(max(ts)))
    le0, le1 = math.floor(math.log10(min(es)) * 2) / 2, math.ceil(math.log10(max(es)) * 2) / 2
    lt1 = max(lt1, lt0 + 1)
    le1 = max(le1, le0 + 0.5)

    def xy(t, e):
        x = L + (math.log10(t) - lt0) / (lt1 - lt0) * (W - L - R)
        y = H - B - (math.log10(e) - le0) / (le1 - le0) * (H - T - B)
        return round(x), round(y)
    c.line(L, H - B, W - R, H - B, (0, 0, 0))
    c.line(L, T, L, H - B, (0, 0, 0))
    for k in range(lt0, lt1 + 1):
        x, _ = xy(10 ** k, 10 ** le0)
        c.line(x, H - B, x, H - B + 5, (0, 0, 0))
        c.text(x - 10, H - B + 10, "%g" % (10 ** k))
    e = le0
    while e <= le1 + 1e-9:
        _, y = xy(10 ** lt0, 10 ** e)
        c.line(L - 5, y, L, y, (0, 0, 0))
        c.text(4, y - 5, "%.3g" % (10 ** e))
        e += 0.5
    c.text(L, 10, title)
    c.text(W // 2 - 60, H - 18, x_label)
    for i, (name, colour, pts) in enumerate(series):
        pts = sorted(pts)
        for (t0, e0), (t1, e1) in zip(pts, pts[1:]):
            c.line(*xy(t0, e0), *xy(t1, e1), colour, 2)
        for t, e in pts:
            x, y = xy(t, e)
            for d in range(-3, 4):
                c.dot(x + d, y, colour)
                c.dot(x, y + d, colour)
        c.text(W - 200, T + 10 + 16 * i, name, colour)
    c.text(W - 200, T + 10 + 16 * len(series), "Y: " + y_label)
    c.png(path)


def main():
    global ARGS, UNIFORM_SPP, TARGETS, GOALS
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--backend", default="cpu")
    ap.add_argument("--res", default="64x64")
    ap.add_argument("--ref-spp", type=int, default=8192)
    ap.add_argument("--max-spp", type=int, default=1024, help="adaptive --spp upper bound")
    ap.add_argument("--min-spp", type=int, default=16)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--scenes", default=",".join(DEFAULT_SCENES))
    ap.add_argument("--uniform-spp", default=",".join(str(v) for v in UNIFORM_SPP))
    ap.add_argument("--targets", default=",".join("%g" % v for v in TARGETS))
    ap.add_argument("--goals", default=",".join(GOALS), help="--adaptive-goal values to run")
    ap.add_argument("--clock", default="", choices=["", "cpu", "render"],
                    help="cpu: process CPU s (default on cpu), render: render-stage wall s (default on cuda)")
    ap.add_argument("--kiln-dir", default="", help="compiled scenes NAME.kiln here (no compile)")
    ap.add_argument("--phase", default="all", choices=["all", "render", "analyze"])
    ap.add_argument("--work", default="", help="where the images go (default BUILD_DIR/adaptive_bench)")
    ap.add_argument("--reuse-ref", action="store_true", help="keep a reference of --ref-spp already in --work")
    ap.add_argument("--repeat", type=int, default=1, help="runs per uniform/adaptive point; the least CPU time counts")
    ap.add_argument("--name", default="", help="output file base in bench/results/adaptive (default DATE-BACKEND)")
    ap.add_argument("--error-tool", default="", help="kiln-exr-error (bench/exr_error) instead of oiiotool for the errors")
    ap.add_argument("--render-args", default="", help="more kiln-render options for every render (e.g. --spread-samples off)")
    args = ap.parse_args()
    ARGS = args
    UNIFORM_SPP = [int(v) for v in args.uniform_spp.split(",")]
    TARGETS = [float(v) for v in args.targets.split(",")]
    GOALS = args.goals.split(",")
    args.clock = args.clock or ("cpu" if args.backend == "cpu" else "render")
    args.render = os.path.join(args.build, "runtime/app/kiln-render")
    compile_tool = os.path.join(args.build, "compiler/kiln-compile")
    date = datetime.date.today().isoformat()
    out_dir = os.path.join(ROOT, "bench/results/adaptive")
    work = args.work or os.path.join(args.build, "adaptive_bench")
    os.makedirs(out_dir, exist_ok=True)
    os.makedirs(work, exist_ok=True)
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip() or "unknown"
    results = []
    for scene in args.scenes.split(","):
        name = os.path.splitext(os.path.basename(scene))[0]
        kiln = os.path.join(args.kiln_dir or work, name + ".kiln")
        if not args.kiln_dir and args.phase != "analyze":
            run([compile_tool, os.path.join(ROOT, scene), "-o", kiln])
        ref = os.path.join(work, name + "-ref.exr")
        ref_stats = reference(args, kiln, ref)
        uniform, adaptive = [], []
        for spp in UNIFORM_SPP:
            img = os.path.join(work, "%s-u%d.exr" % (name, spp))
            s = render(args, kiln, img, spp, 1, repeat=args.repeat)
            err, rms = relative_error(img, ref)
            uniform.append({"spp": spp, "seconds": seconds(args, s), "rays": s["rays"], "error": err, "rms": rms})
        for goal in GOALS:
            for target in TARGETS:
                img = os.path.join(work, "%s-%s%g.exr" % (name, goal, target))
                s = render(args, kiln, img, args.max_spp, 1, ["--target-noise", str(target), "--min-spp",
                                                              str(args.min_spp), "--adaptive-goal", goal],
                           repeat=args.repeat)
                err, rms = relative_error(img, ref)
                adaptive.append({"goal": goal, "target": target, "seconds": seconds(args, s), "rays": s["rays"],
                                 "error": err,
                                 "rms": rms, "spp_mean": s["adaptive"]["spp_mean"],
                                 "stopped_early": s["adaptive"]["stopped_early"]})
                print("%s %s %g: %.3f s, error %.4f (rms %.4f), mean spp %.1f" % (
                    name, goal, target, adaptive[-1]["seconds"], err, rms, adaptive[-1]["spp_mean"]), flush=True)
        if args.phase == "render":
            continue
        floors = {key: fit_floor(uniform, key, args.ref_spp) for key in ("error", "rms")}
        for p in uniform + adaptive:
            for key in ("error", "rms"):
                p[key + "_corrected"] = corrected(p[key], floors[key])
        for a in adaptive:
            for key in ("error", "rms", "error_corrected", "rms_corrected"):
                a["speedup_" + key] = interpolate_time(uniform, a[key], key) / a["seconds"]
            # In samples: free of timing noise and of the per-sample cost differences.
            a["sample_gain"] = interpolate_time(uniform, a["error_corrected"], "error_corrected", "spp") / a["spp_mean"]
            # In rays (closest-hit rays traced, from --stats-json): deterministic like samples, and it
            # counts that the pixels a rule favours may trace longer paths.
            a["ray_gain"] = interpolate_time(uniform, a["error_corrected"], "error_corrected", "rays") / a["rays"]
        top = max(uniform, key=lambda p: p["spp"])
        gain_mean, cost_pixel = ideal_gain(os.path.join(work, "%s-u%d.exr" % (name, top["spp"])), top["spp"], ref,
                                           args.ref_spp, int(args.res.split("x")[0]))
        results.append({"scene": scene, "ref_seconds": seconds(args, ref_stats), "floor_error": math.sqrt(floors["error"]),
                        "ideal_gain_mean": gain_mean, "ideal_cost_pixel": cost_pixel,
                        "floor_rms": math.sqrt(floors["rms"]), "uniform": uniform, "adaptive": adaptive})
        colours = {"mean": (220, 110, 20), "pixel": (20, 150, 60)}
        for key, label in (("error_corrected", "MEAN REL ERROR"), ("rms_corrected", "RMS REL ERROR")):
            series = [("UNIFORM", (40, 90, 200), [(p["seconds"], p[key]) for p in uniform])]
            series += [(goal.upper() + " GOAL", colours.get(goal, (120, 120, 120)),
                        [(a["seconds"], a[key]) for a in adaptive if a["goal"] == goal]) for goal in GOALS]
            chart(os.path.join(out_dir, "%s-%s%s.png" % (args.name or date + "-" + args.backend, name,
                                                          "" if key == "error_corrected" else "-rms")),
                  name.replace("_", " ") + " " + args.backend + " (REFERENCE NOISE TAKEN OUT)", series, label,
                  "CPU SECONDS" if args.clock == "cpu" else "RENDER SECONDS")
    if args.phase == "render":
        return
    device = ""
    if args.backend == "cuda":
        with open(os.path.join(work, os.path.splitext(os.path.basename(args.scenes.split(",")[0]))[0] + "-ref.exr.json")) as f:
            device = json.load(f).get("cuda", {}).get("device", "")
    meta = {"date": date, "device": device, "commit": commit, "backend": args.backend, "res": args.res, "ref_spp": args.ref_spp,
            "max_spp": args.max_spp, "min_spp": args.min_spp, "threads": args.threads, "clock": args.clock, "host": os.uname().nodename,
            "cpus": os.cpu_count(), "render_args": args.render_args, "results": results}
    base = os.path.join(out_dir, args.name or "%s-%s" % (date, args.backend))
    with open(base + ".json", "w") as f:
        json.dump(meta, f, indent=1)
    clock = "process CPU seconds (user + system)" if args.clock == "cpu" else "render-stage wall seconds"
    if args.repeat > 1:
        clock += ", the least of %d runs" % args.repeat
    width, height = (int(v) for v in args.res.split("x"))
    pixels = width * height
    lines = ["# Adaptive vs uniform sampling, %s backend (%s, commit %s)" % (args.backend, date, commit), "",
             "Resolution %s; reference %d spp (seed 1000); uniform %s spp; adaptive --target-noise %s for "
             "--adaptive-goal %s with --spp %d --min-spp %d (seed 1). Error: mean over pixels and channels of "
             "|I - R| / (R + 0.01); 'corr.': with the reference's own noise taken out (module doc of "
             "bench/adaptive_bench.py). Time: %s. Speed-up: uniform time interpolated (log-log) at the "
             "adaptive error / adaptive time; sample gain, ray gain: the same with samples per pixel, closest-hit rays instead of time. Host %s, %d CPUs%s." % (
                 args.res, args.ref_spp, UNIFORM_SPP, TARGETS, ", ".join(GOALS), args.max_spp, args.min_spp, clock,
                 meta["host"], meta["cpus"], ", device " + device if device else " (shared with other jobs)")
             + (" kiln-render options: `%s`." % args.render_args if args.render_args else ""),
             "", "| scene | goal | target | s | mean spp | rays/sample | stopped early | mean error | corr. | speed-up | "
             "speed-up corr. | sample gain corr. | ray gain corr. | RMS error | corr. | speed-up RMS corr. |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        for a in r["adaptive"]:
            lines.append("| %s | %s | %g | %.2f | %.1f | %.2f | %.0f %% | %.4f | %.4f | %.2fx | **%.2fx** | %.2fx | %.2fx | %.4f | %.4f | %.2fx |" % (
                os.path.basename(r["scene"]), a["goal"], a["target"], a["seconds"], a["spp_mean"],
                a["rays"] / (a["spp_mean"] * pixels), 100 * a["stopped_early"], a["error"], a["error_corrected"],
                a["speedup_error"], a["speedup_error_corrected"], a["sample_gain"], a["ray_gain"], a["rms"],
                a["rms_corrected"], a["speedup_rms_corrected"]))
    lines += ["", "| scene | uniform spp | s | rays/sample | mean error | corr. | RMS error | corr. |",
              "|---|---|---|---|---|---|---|---|"]
    for r in results:
        for u in r["uniform"]:
            lines.append("| %s | %d | %.2f | %.2f | %.4f | %.4f | %.4f | %.4f |" % (
                os.path.basename(r["scene"]), u["spp"], u["seconds"], u["rays"] / (u["spp"] * pixels), u["error"],
                u["error_corrected"], u["rms"], u["rms_corrected"]))
    lines += ["", "Reference noise floor fitted on the uniform ladder; the ideal allocation (bench/adaptive_bench.py "
              "ideal_gain: spreads from the top uniform render and the reference): uniform samples over the "
              "r^(2/3) allocation's for equal mean error (the most any per-pixel allocation can gain, sample "
              "for sample), and the pixel goal's samples over uniform's.", "",
              "| scene | reference s | floor, mean error | floor, RMS | ideal mean-goal gain | pixel-goal cost |",
              "|---|---|---|---|---|---|"]
    for r in results:
        lines.append("| %s | %.1f | %.4f | %.4f | %.2fx | %.2fx |" % (
            os.path.basename(r["scene"]), r["ref_seconds"], r["floor_error"], r["floor_rms"], r["ideal_gain_mean"],
            r["ideal_cost_pixel"]))
    with open(base + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote " + base + ".md")


if __name__ == "__main__":
    main()
