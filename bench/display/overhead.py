#!/usr/bin/env python3
"""The cost of kiln-render --display-server: the same render without a viewer option, streaming to a
local tev stand-in (tev_sink.py) every 2 s (the default) and every 0.25 s (a stress case: an update
after every pass), and with the option but no viewer listening. Runs are interleaved, ABCD ABCD ...,
so drift in the machine's load spreads over all modes; the table gives the median render seconds
(--stats-json stage_seconds "render": the pass loop) and total seconds (the process's whole run,
the last image sent after the files are written included), each against the baseline's median,
and the live view's own account of its cost, which machine noise does not blur.

    overhead.py KILN_RENDER SCENE.kiln [--spp N] [--res WxH] [--repeats R] [--threads T]
                [--backend cpu|cuda]
"""
import argparse
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def render(exe, scene, extra, args, tmp):
    stats = os.path.join(tmp, "stats.json")
    cmd = [exe, scene, "--spp", str(args.spp), "--res", args.res, "-o",
           os.path.join(tmp, "out.exr"), "--stats-json", stats] + extra
    if args.threads:
        cmd += ["--threads", str(args.threads)]
    if args.backend:
        cmd += ["--backend", args.backend]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"kiln-render failed ({r.returncode}): {' '.join(cmd)}\n{r.stderr}")
    with open(stats) as f:
        s = json.load(f)
    # The client's own account (kiln-render prints it at the end unless -q): the render thread's
    # seconds in the live view and the sender thread's CPU seconds.
    m = re.search(r"; ([0-9.]+) s on the render thread, ([0-9.]+) s of sender CPU", r.stderr)
    own = (float(m.group(1)), float(m.group(2))) if m else (0.0, 0.0)
    return s["stage_seconds"]["render"], s["stage_seconds"]["total"], own, s["threads"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("exe")
    ap.add_argument("scene")
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--res", default="800x800")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--backend", default="")
    args = ap.parse_args()
    port = free_port()
    sink = subprocess.Popen([sys.executable, os.path.join(HERE, "tev_sink.py"), str(port)],
                            stdout=subprocess.PIPE, text=True)
    sink.stdout.readline()  # "listening"
    absent = free_port()
    modes = {
        "no --display-server": [],
        "viewer, every 2 s": ["--display-server", f"127.0.0.1:{port}"],
        "viewer, every 0.25 s": ["--display-server", f"127.0.0.1:{port}",
                                 "--display-interval", "0.25"],
        "no viewer listening": ["--display-server", f"127.0.0.1:{absent}"],
    }
    times = {m: [] for m in modes}
    totals = {m: [] for m in modes}
    shares = {m: [] for m in modes}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            for mode, extra in modes.items():
                t, total, (fill_s, sender_cpu_s), threads = render(args.exe, args.scene, extra,
                                                                   args, tmp)
                times[mode].append(t)
                totals[mode].append(total)
                shares[mode].append((fill_s / t, sender_cpu_s / (t * threads)))
    sink.terminate()
    summary = sink.communicate()[0].strip()
    base = statistics.median(times["no --display-server"])
    base_total = statistics.median(totals["no --display-server"])
    print(f"scene {os.path.basename(args.scene)}, {args.res}, {args.spp} spp, "
          f"backend {args.backend or 'auto'}, "
          f"{args.repeats} runs per mode, interleaved; {time.strftime('%Y-%m-%d %H:%M')}")
    print()
    print("| mode | median render s (min-max) | render overhead | median total s | total overhead "
          "| render thread in the live view | sender CPU / render CPU |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for mode, ts in times.items():
        med = statistics.median(ts)
        tot = statistics.median(totals[mode])
        fill = max(f for f, _ in shares[mode])
        cpu = max(c for _, c in shares[mode])
        print(f"| {mode} | {med:.3f} ({min(ts):.3f}-{max(ts):.3f}) | "
              f"{100.0 * (med - base) / base:+.1f} % | {tot:.3f} | "
              f"{100.0 * (tot - base_total) / base_total:+.1f} % | {100.0 * fill:.3f} % | "
              f"{100.0 * cpu:.3f} % |")
    print()
    print("The last two columns are the worst run's: the render thread's seconds filling the "
          "live view's snapshot over the render seconds, and the sender thread's CPU seconds over "
          "the render's CPU seconds (render seconds x threads), as kiln-render reports them.")
    print()
    print(f"sink: {summary}")


if __name__ == "__main__":
    main()
