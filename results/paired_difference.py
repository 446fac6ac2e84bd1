#!/usr/bin/env python3
"""Paired difference in success rate between two rows of a table run, route by route.

    python3 results/paired_difference.py TABLE_DIR ROW_A ROW_B SUITE [SUITE ...]

TABLE_DIR is an `offroad table --out` folder (its runs/<row>/[seed<S>/]<suite>/episodes.jsonl).
For each suite: the success rate of A minus that of B over the routes both ran, with a 95%
percentile interval from a bootstrap that resamples the routes (shared by A and B: the pairing)
and, independently, each learned row's seeds (the cluster bootstrap of docs/metrics.md, applied to
a difference); 10 000 resamples, seeded, so a rerun prints the same figures. Also the routes only
A succeeds on (seed-averaged success above B's) and only B. Standard library only.
"""
import json
import os
import random
import sys


def seed_runs(table_dir, row, suite):
    """{seed_folder: {route: success 0/1}} for one row and suite ("" for a row without seeds)."""
    base = os.path.join(table_dir, "runs", row)
    if not os.path.isdir(base):
        sys.exit(f"{base}: no such row in the table run")
    folders = sorted(d for d in os.listdir(base) if d.startswith("seed") and os.path.isdir(os.path.join(base, d)))
    out = {}
    for folder in folders or [""]:
        path = os.path.join(base, folder, suite, "episodes.jsonl")
        if not os.path.exists(path):
            sys.exit(f"{path}: no records (is the row evaluated on {suite}?)")
        runs = {}
        with open(path) as f:
            for line in f:
                e = json.loads(line)
                runs.setdefault(e["route"], []).append(1.0 if e["outcome"] == "success" else 0.0)
        out[folder] = {route: sum(v) / len(v) for route, v in runs.items()}
    return out


def mean_success(seeds, seed_sample, routes):
    total = 0.0
    for s in seed_sample:
        runs = seeds[s]
        total += sum(runs[r] for r in routes) / len(routes)
    return total / len(seed_sample)


def compare(table_dir, row_a, row_b, suite, resamples=10000):
    a, b = seed_runs(table_dir, row_a, suite), seed_runs(table_dir, row_b, suite)
    routes = sorted(set.intersection(*(set(v) for v in list(a.values()) + list(b.values()))))
    if not routes:
        sys.exit(f"{suite}: no route that both rows ran")
    seeds_a, seeds_b = sorted(a), sorted(b)
    diff = mean_success(a, seeds_a, routes) - mean_success(b, seeds_b, routes)
    rng = random.Random(0)
    draws = []
    for _ in range(resamples):
        rs = [rng.choice(routes) for _ in routes]
        sa = [rng.choice(seeds_a) for _ in seeds_a]
        sb = [rng.choice(seeds_b) for _ in seeds_b]
        draws.append(mean_success(a, sa, rs) - mean_success(b, sb, rs))
    draws.sort()
    low, high = draws[int(0.025 * resamples)], draws[int(0.975 * resamples) - 1]
    per_route_a = {r: sum(a[s][r] for s in seeds_a) / len(seeds_a) for r in routes}
    per_route_b = {r: sum(b[s][r] for s in seeds_b) / len(seeds_b) for r in routes}
    only_a = sum(1 for r in routes if per_route_a[r] > per_route_b[r])
    only_b = sum(1 for r in routes if per_route_b[r] > per_route_a[r])
    return diff, low, high, len(routes), len(seeds_a), len(seeds_b), only_a, only_b


def main():
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    table_dir, row_a, row_b = sys.argv[1:4]
    print(f"| suite | {row_a} - {row_b} | 95% interval | routes | seeds | routes better for {row_a} / {row_b} |")
    print("|---|---|---|---|---|---|")
    for suite in sys.argv[4:]:
        diff, low, high, n, ka, kb, only_a, only_b = compare(table_dir, row_a, row_b, suite)
        print(f"| {suite} | {diff:+.2f} | [{low:+.2f}, {high:+.2f}] | {n} | {ka} / {kb} | {only_a} / {only_b} |")


if __name__ == "__main__":
    main()
