"""Checks a kiln-dump --json report (argv[1]): the BVH histograms sum to the node counts.

leaf_size_histogram and depth_histogram each sum to leaf_nodes, the per-level node counts sum to
nodes, the per-level leaf counts to leaf_nodes, there is one level per depth 0..depth.max and the
area shares sum to 1. Exit 1 with the first broken identity."""
import json
import math
import sys

with open(sys.argv[1]) as f:
    bvh = json.load(f)["bvh"]

def check(name, got, want):
    if got != want:
        print(f"histogram mismatch: {name} = {got}, expected {want}")
        sys.exit(1)

check("interior_nodes + leaf_nodes", bvh["interior_nodes"] + bvh["leaf_nodes"], bvh["nodes"])
check("sum of leaf_size_histogram", sum(h["leaves"] for h in bvh["leaf_size_histogram"]), bvh["leaf_nodes"])
check("sum of depth_histogram", sum(h["leaves"] for h in bvh["depth_histogram"]), bvh["leaf_nodes"])
check("sum of levels[].nodes", sum(l["nodes"] for l in bvh["levels"]), bvh["nodes"])
check("sum of levels[].leaves", sum(l["leaves"] for l in bvh["levels"]), bvh["leaf_nodes"])
check("levels", [l["depth"] for l in bvh["levels"]], list(range(bvh["depth"]["max"] + 1)))
depth_leaves = {h["depth"]: h["leaves"] for h in bvh["depth_histogram"]}
check("levels[].leaves vs depth_histogram", {l["depth"]: l["leaves"] for l in bvh["levels"] if l["leaves"]}, depth_leaves)
share = sum(l["area_share"] for l in bvh["levels"])
if not math.isclose(share, 1.0, rel_tol=1e-9):
    print(f"histogram mismatch: area shares sum to {share}")
    sys.exit(1)
print("kiln-dump BVH histograms consistent")
