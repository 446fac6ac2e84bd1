"""The Python package's speed (docs/python.md, "Speed"): env.step on an observation against the plain
C++ training env's step, interleaved in one process (medians of the per-step times of alternating
blocks, so machine load hits both alike), and the vectorised env's steps/s on `--threads` threads,
with the camera (student observation) and without (state).

    PYTHONPATH=build/python python3 bench/python_env_bench.py [--blocks 15] [--block-steps 200]
"""

import argparse
import statistics
import time

import numpy as np

import offroad


def step_overhead(observation, blocks, block_steps, route):
    env = offroad.make("train", route=route, observation=observation)
    env.reset(seed=0)
    cpp, python = [], []
    action = np.array([0.05, 0.4], dtype=np.float32)
    for _ in range(blocks):
        cpp.append(offroad._offroad.time_training_env("train", route, observation, 0, block_steps, 0.05, 0.4)
                   / block_steps)
        spent = 0.0
        for _ in range(block_steps):
            t0 = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(action)
            spent += time.perf_counter() - t0
            if terminated or truncated:
                env.reset()
        python.append(spent / block_steps)
    c, p = statistics.median(cpp), statistics.median(python)
    print(f"{observation:8s} step: C++ {c * 1e3:.3f} ms, Python {p * 1e3:.3f} ms, Python/C++ {p / c:.3f} "
          f"(medians of {blocks} blocks of {block_steps} steps)")


def vec_throughput(observation, n, threads, seconds, route):
    vec = offroad.make_vec("train", n, route=route, observation=observation, seed=0, threads=threads)
    vec.reset()
    actions = np.tile(np.array([0.05, 0.4], dtype=np.float32), (n, 1))
    vec.step(actions)  # the first step builds the renderers
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        vec.step(actions)
        steps += n
    rate = steps / (time.perf_counter() - t0)
    print(f"make_vec {observation:8s} n={n} threads={threads}: {rate:.0f} env steps/s")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--blocks", type=int, default=15)
    p.add_argument("--block-steps", type=int, default=200)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seconds", type=float, default=20.0, help="per vectorised configuration")
    p.add_argument("--route", default="train-25")
    args = p.parse_args()
    step_overhead("state", args.blocks, args.block_steps, args.route)
    for observation in ("state", "student"):
        for n in (args.threads, 4 * args.threads):
            vec_throughput(observation, n, args.threads, args.seconds, args.route)


if __name__ == "__main__":
    main()
