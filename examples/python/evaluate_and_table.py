"""Evaluates a Python policy on a test suite under the C++ harness and puts it in a comparison
table beside built-in rows.

    PYTHONPATH=build/python:examples/python OFFROAD_PPO_POLICY=ppo_state.pt \\
        python3 examples/python/evaluate_and_table.py --policy ppo_state:TorchPolicy --suite slopes --out out/py-table

1. offroad.evaluate() runs the policy on the suite (records, metrics, run folder: as `offroad eval`);
2. a rows file names it as a row (controller py:<module>:<callable>) and `offroad table` builds the
   table of it and the rows given with --with on the three test suites (the same episodes, metrics
   and 95% intervals as every row; --routes N keeps the first N routes of each).
"""

import argparse
import importlib
import json
import os
import pathlib
import subprocess


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policy", required=True, help="module:callable, importable from PYTHONPATH")
    p.add_argument("--suite", default="slopes")
    p.add_argument("--routes", type=int, default=-1, help="first N routes (default: all)")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--label", default=None, help="the row's label in the table (default: the callable's name)")
    p.add_argument("--with", dest="others", default="pid", help="built-in rows beside it (names or a row set)")
    p.add_argument("--offroad", default="build/offroad", help="the offroad binary")
    p.add_argument("--out", default="out/py-table")
    args = p.parse_args()

    import offroad

    module, attribute = args.policy.split(":")
    policy = getattr(importlib.import_module(module), attribute)
    name = f"py:{module}:{attribute}"
    out = pathlib.Path(args.out)
    result = offroad.evaluate(policy, args.suite, name=name, routes=args.routes, jobs=args.jobs, out=out / "eval",
                              overwrite=True, progress=True)
    print(result)
    for key in ("success_rate", "completion", "mean_speed"):
        m = result.metrics[key]
        print(f"  {key}: {m['mean']:.3f} [{m['low']:.3f}, {m['high']:.3f}]")

    row = {"name": attribute.lower(), "label": args.label or attribute, "controller": name, "config": {},
           "sets": ["python"], "paper": None}
    rows_file = out / "rows.json"
    rows_file.write_text(json.dumps({"rows": [row]}, indent=2) + "\n")
    command = [args.offroad, "table", "--plugin", name, "--rows-file", str(rows_file), "--rows",
               f"{row['name']},{args.others}", "--jobs", str(args.jobs), "--out",
               str(out / "table"), "--name", "table", "--overwrite"]
    if args.routes > 0:
        command += ["--routes", str(args.routes)]
    print("running:", " ".join(command))
    subprocess.run(command, check=True, env=dict(os.environ))  # prints the table; files in OUT/table/


if __name__ == "__main__":
    main()
