"""Reads a dataset `offroad dataset` wrote, with numpy and json only (no offroad import), and
prints what it holds; the arrays are what an offline learner (BC, IQL, ...) trains on.

    ./build/offroad dataset --controller teacher --suite train --observation state --out out/teacher-data
    python3 examples/python/read_dataset.py out/teacher-data
"""

import json
import pathlib
import sys

import numpy as np


def load(folder):
    """The index and the concatenated transitions (s, a, r, s', terminal, truncated, success)."""
    folder = pathlib.Path(folder)
    index = json.loads((folder / "index.json").read_text())
    parts = {k: [] for k in ("observations", "actions", "rewards", "next_observations", "terminals", "truncations",
                             "success")}
    for episode in index["episodes"]:
        with np.load(folder / episode["shard"]) as shard:
            obs = shard["observations"]  # steps + 1 rows: transition t goes from row t to row t + 1
            parts["observations"].append(obs[:-1])
            parts["next_observations"].append(obs[1:])
            parts["actions"].append(shard["actions"])
            parts["rewards"].append(shard["rewards"])
            parts["terminals"].append(shard["terminals"])
            parts["truncations"].append(shard["truncations"])
            parts["success"].append(np.full(len(shard["rewards"]), bool(shard["success"])))
    return index, {k: np.concatenate(v) for k, v in parts.items()}


def main():
    index, data = load(sys.argv[1] if len(sys.argv) > 1 else "out/teacher-data")
    outcomes = {}
    for e in index["episodes"]:
        outcomes[e["outcome"]] = outcomes.get(e["outcome"], 0) + 1
    print(f"{index['controller']} on {index['suite']}, {index['observation']} observation "
          f"({index['observation_size']} values): {len(index['episodes'])} episodes {outcomes}, "
          f"{index['transitions']} transitions")
    for key, array in data.items():
        print(f"  {key:18s} {str(array.shape):14s} {array.dtype}")
    print(f"  mean reward {data['rewards'].mean():.4f}; transitions from successful episodes: "
          f"{data['success'].mean():.0%}")


if __name__ == "__main__":
    main()
