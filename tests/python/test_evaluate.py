"""offroad.evaluate and `offroad eval --controller py:module:Callable`: Python policies under the
C++ harness, with its records, metrics and files."""

import json
import os
import pathlib
import subprocess

import pytest

import offroad
import policies

HERE = pathlib.Path(__file__).resolve().parent

# what a record holds that depends on the machine's speed, not on the episode
TIMING = {"time_per_decision_ms", "wall_per_decision_ms", "wall_s", "decision_cpu_s"}


def deterministic(record):
    return {k: v for k, v in record.items() if k not in TIMING and not k.endswith("_ms") and not k.startswith("wall")}


def test_evaluate_writes_the_harness_files_and_metrics(workdir):
    out = workdir / "run"
    result = offroad.evaluate(policies.Follow, "slopes", routes=2, repeats=1, jobs=2, out=out)
    assert len(result.records) == 2
    assert {r["route"] for r in result.records} == {"slopes-01", "slopes-02"}
    assert all(r["controller"] == "py:policies:Follow" for r in result.records)
    assert result.metrics["episodes"] == 2
    for name in ("run.json", "episodes.jsonl", "summary.json"):
        assert (out / name).is_file(), name
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == "py:policies:Follow" and summary["episodes_done"] == 2
    assert summary["metrics"] == result.summary["metrics"]


def test_an_exception_ends_only_its_episode_with_the_traceback():
    result = offroad.evaluate(policies.FailsOnSecondRoute, "slopes", routes=3, jobs=2)
    by_route = {r["route"]: r for r in result.records}
    failed = by_route["slopes-02"]
    assert failed["outcome"] == "controller_error"
    assert "Traceback" in failed["detail"] and "deliberate failure on slopes-02" in failed["detail"]
    assert "policies.py" in failed["detail"]
    assert failed["decisions"] == 11
    for route in ("slopes-01", "slopes-03"):
        assert by_route[route]["outcome"] != "controller_error"
        assert by_route[route]["decisions"] > 11


def test_a_bad_action_is_a_controller_error():
    result = offroad.evaluate(policies.wrong_shape, "slopes", routes=1)
    assert result.records[0]["outcome"] == "controller_error"
    assert "expected two numbers" in result.records[0]["detail"]


def test_the_cli_runs_the_same_episodes(workdir, offroad_binary):
    out = workdir / "cli"
    env = dict(os.environ, PYTHONPATH=f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    subprocess.run([offroad_binary, "eval", "--controller", "py:policies:Follow", "--suite", "slopes", "--routes", "2",
                    "--jobs", "2", "--out", str(out)], check=True, env=env, capture_output=True)
    cli = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    mine = offroad.evaluate(policies.Follow, "slopes", routes=2, jobs=1).records
    key = lambda r: r["route"]  # noqa: E731
    assert [deterministic(r) for r in sorted(cli, key=key)] == [deterministic(r) for r in sorted(mine, key=key)]


def test_the_cli_renders_a_python_controller(workdir, offroad_binary):
    """render takes a py: controller by --controller and in --compare, as eval does."""
    env = dict(os.environ, PYTHONPATH=f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    common = ["--suite", "slopes", "--index", "0", "--max-seconds", "2", "--width", "128", "--height", "72"]
    for args, name in ((["--controller", "py:policies:Follow"], "single.mp4"),
                       (["--compare", "py:policies:Follow,pid"], "compare.mp4")):
        video = workdir / name
        done = subprocess.run([offroad_binary, "render", *args, *common, "--out", str(video)], env=env,
                              capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        assert "py:policies:Follow on slopes-01" in done.stdout
        assert video.stat().st_size > 1000


def test_the_cli_names_a_missing_module_or_callable(offroad_binary):
    env = dict(os.environ, PYTHONPATH=f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    for name, message in (("py:no_such_module:X", "No module named 'no_such_module'"),
                          ("py:policies:Nope", "has no attribute 'Nope'"), ("py:policies", "py:<module>:<callable>")):
        done = subprocess.run([offroad_binary, "eval", "--controller", name, "--suite", "slopes", "--routes", "1"],
                              env=env, capture_output=True, text=True)
        assert done.returncode == 2, name
        assert message in done.stderr, done.stderr


def test_bad_observation_kind_is_an_input_error():
    with pytest.raises(offroad.InputError, match="pixels"):
        offroad.evaluate(policies.Follow, "slopes", routes=1, observation="pixels")
