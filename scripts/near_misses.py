#!/usr/bin/env python3
"""Near misses in committed evaluation records (issue 17, item 3).

For every `stuck` failure in results/runs/*/.../episodes.jsonl: whether it came within 20 m of its
route's goal (the records keep a 1 Hz trajectory), whether its recorded completion is >= 0.999, and
whether it was still moving (> 30 m driven over its last 15 s) when the stuck rule ended it.
Usage: python3 scripts/near_misses.py [RUNS_DIR]  (default results/runs)
"""
import collections
import glob
import json
import math
import os
import sys

runs = sys.argv[1] if len(sys.argv) > 1 else "results/runs"
goals = {}
for path in glob.glob("scenarios/*.json"):
    suite = json.load(open(path))
    routes = suite.get("routes")
    for route in routes if isinstance(routes, list) else []:
        goals[route["id"]] = (route["goal"]["x"], route["goal"]["y"])

counts = collections.Counter()
for path in glob.glob(os.path.join(runs, "**", "episodes.jsonl"), recursive=True):
    for line in open(path):
        e = json.loads(line)
        if e["outcome"] != "stuck" or e["route"] not in goals:
            continue
        gx, gy = goals[e["route"]]
        trajectory = e["trajectory"]
        closest = min(math.hypot(x - gx, y - gy) for x, y in trajectory)
        last = trajectory[-16:]
        driven = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(last, last[1:]))
        counts[("near" if closest < 20 else "far", "cp>=0.999" if e["completion"] >= 0.999 else "cp<0.999",
                "moving" if driven > 30 else "still")] += 1
for key, n in sorted(counts.items()):
    print(" ".join(key), n)
