"""`offroad dataset`: transitions numpy reads without the project, equal to the env's own."""

import json
import subprocess

import numpy as np
import pytest

import offroad


def record(binary, out, *args):
    return subprocess.run([binary, "dataset", "--suite", "slopes", "--out", str(out), *args], capture_output=True,
                          text=True)


@pytest.fixture
def dataset(workdir, offroad_binary):
    out = workdir / "pid"
    done = record(offroad_binary, out, "--controller", "pid", "--routes", "2", "--observation", "state", "--jobs", "2")
    assert done.returncode == 0, done.stderr
    return out


def test_the_index_lists_every_episode_and_its_shard(dataset):
    index = json.loads((dataset / "index.json").read_text())
    assert index["format"] == "offroad-dataset" and index["observation"] == "state"
    assert [e["route"] for e in index["episodes"]] == ["slopes-01", "slopes-02"]
    total = 0
    for e in index["episodes"]:
        with np.load(dataset / e["shard"]) as shard:
            t = e["steps"]
            assert shard["observations"].shape == (t + 1, index["observation_size"])
            assert shard["actions"].shape == (t, 2) and shard["rewards"].shape == (t,)
            assert shard["terminals"].dtype == bool and shard["truncations"].dtype == bool
            # the last step, and only it, ends the episode
            assert (shard["terminals"] | shard["truncations"]).nonzero()[0].tolist() == [t - 1]
            assert bool(shard["success"]) == e["success"] == (e["outcome"] == "success")
            assert np.isclose(shard["rewards"].sum(), e["return"])
        total += e["steps"]
    assert index["transitions"] == total


def test_transitions_are_the_envs_for_the_same_actions(dataset):
    index = json.loads((dataset / "index.json").read_text())
    e = index["episodes"][0]
    with np.load(dataset / e["shard"]) as shard:
        env = offroad.make("slopes", route=e["route"], observation="state")
        obs, _ = env.reset(seed=e["seed"])
        np.testing.assert_array_equal(obs, shard["observations"][0])
        for t, action in enumerate(shard["actions"]):
            obs, reward, terminated, truncated, info = env.step(action)
            np.testing.assert_array_equal(obs, shard["observations"][t + 1], err_msg=f"step {t}")
            assert reward == shard["rewards"][t]
            assert (terminated, truncated) == (shard["terminals"][t], shard["truncations"][t])
        assert info["outcome"] == e["outcome"]


def test_failed_episodes_are_kept_and_labelled(workdir, offroad_binary):
    out = workdir / "straight"
    # `straight` drives straight ahead: on the slopes suite's winding routes it fails
    done = record(offroad_binary, out, "--controller", "straight", "--routes", "3", "--observation", "state")
    assert done.returncode == 0, done.stderr
    index = json.loads((out / "index.json").read_text())
    failed = [e for e in index["episodes"] if not e["success"]]
    assert len(index["episodes"]) == 3 and failed
    for e in failed:
        assert e["outcome"] not in ("success", "none")
        assert (out / e["shard"]).is_file()


def test_student_observations_keep_the_images(workdir, offroad_binary):
    out = workdir / "student"
    done = record(offroad_binary, out, "--controller", "pid", "--routes", "1", "--observation", "student")
    assert done.returncode == 0, done.stderr
    index = json.loads((out / "index.json").read_text())
    with np.load(out / index["episodes"][0]["shard"]) as shard:
        assert shard["images"].shape == (index["episodes"][0]["steps"] + 1, *index["image_shape"])
        assert shard["images"].std() > 0


def test_bad_input_exits_2_naming_it(dataset, offroad_binary):
    done = record(offroad_binary, dataset, "--controller", "pid", "--routes", "1")
    assert done.returncode == 2 and "--overwrite" in done.stderr
    done = record(offroad_binary, dataset.parent / "x", "--controller", "pid", "--observation", "pixels")
    assert done.returncode == 2 and "pixels" in done.stderr
    done = record(offroad_binary, dataset.parent / "y", "--controller", "nosuchcontroller")
    assert done.returncode == 2 and "nosuchcontroller" in done.stderr
