"""offroad.evaluate: a Python policy under the C++ harness (run_evaluation), as `offroad eval`
runs a C++ controller: the same episodes, records, metrics and output folder (docs/python.md)."""

import json

from . import _offroad


class Evaluation:
    """What an evaluation returned: summary (summary.json's content), metrics and records (one
    dict per episode, episodes.jsonl's lines)."""

    def __init__(self, result):
        self.summary = result["summary"]
        self.metrics = result["metrics"]
        self.records = result["records"]

    def __repr__(self):
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(self.metrics.get("outcomes", {}).items()))
        return f"Evaluation({len(self.records)} episodes: {outcomes})"


def policy_name(policy):
    """py:<module>:<qualified name> for a function or class, py:<module>:<class> for an instance."""
    target = policy if hasattr(policy, "__qualname__") else type(policy)
    return f"py:{target.__module__}:{target.__qualname__}"


def evaluate(policy, suite, *, observation=None, name=None, routes=-1, repeats=1, seed=0, jobs=1, out=None,
             overwrite=False, resume=False, decision_limit=10.0, progress=False):
    """Runs `policy` on `suite` (its first `routes` routes, `repeats` episodes each, seeds seed,
    seed+1, ...) on `jobs` harness threads, writing run.json, episodes.jsonl and summary.json to
    `out` if given. The policy: a callable obs -> (steer, throttle), or an object with act(obs)
    (and optionally reset(info)); a class is instantiated per harness thread. `observation`
    (default: the policy's `observation` attribute, else "state") is what it is shown, exactly as
    make(..., observation=...) shows it. An exception in the policy ends only its episode, as
    controller_error with the traceback in the record's detail."""
    if observation is None:
        observation = getattr(policy, "observation", "state")
    config = _offroad.EvalConfig()
    config.controller = name or policy_name(policy)
    config.suite = str(suite)
    config.routes, config.repeats, config.seed, config.jobs = int(routes), int(repeats), int(seed), int(jobs)
    config.out = "" if out is None else str(out)
    config.overwrite, config.resume, config.progress = bool(overwrite), bool(resume), bool(progress)
    config.decision_limit = float(decision_limit)
    return Evaluation(json.loads(_offroad.evaluate(policy, observation, config)))
