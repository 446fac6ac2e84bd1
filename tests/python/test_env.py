"""offroad.make: the Gymnasium API over the C++ training env, equal to it step by step."""

import numpy as np
import pytest

import offroad
from conftest import random_actions


def rollout(env, seed, actions):
    """The Python env driven by `actions` from reset(seed=seed) until the episode ends."""
    obs, info = env.reset(seed=seed)
    steps = [(obs, 0.0, False, False, info)]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        steps.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            break
    return steps


@pytest.mark.parametrize("observation,count", [("state", 400), ("teacher", 25), ("student", 12)])
def test_equals_the_cpp_training_env_step_by_step(observation, count):
    actions = random_actions(count, seed=7)
    env = offroad.make("train", route=1, observation=observation)
    mine = rollout(env, 11, actions)
    reference = offroad._offroad.reference_rollout("train", "1", observation, 11, actions.tolist())
    assert len(mine) == len(reference)
    for t, ((obs, reward, terminated, truncated, _), (ref_vector, ref_image, ref_reward, ref_term, ref_trunc)) in \
            enumerate(zip(mine, reference)):
        vector = obs["vector"] if observation == "student" else obs
        np.testing.assert_array_equal(vector, ref_vector, err_msg=f"step {t}")
        if observation == "student":
            np.testing.assert_array_equal(obs["image"].reshape(-1), ref_image, err_msg=f"step {t}")
        assert reward == ref_reward, f"step {t}"
        assert (terminated, truncated) == (ref_term, ref_trunc), f"step {t}"


def test_spaces_and_observations():
    env = offroad.make("train", route=0, observation="state")
    obs, info = env.reset(seed=1)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape == (offroad.observation_size("state"),)
    assert env.action_space.shape == (2,) and float(env.action_space.low.min()) == -1.0
    assert env.observation_space.contains(obs)
    # the array is a view of the buffer the C++ env filled, not a copy
    assert not obs.flags.owndata
    student = offroad.make("train", route=0, observation="student")
    obs, _ = student.reset(seed=1)
    assert set(obs) == {"vector", "image"}
    assert obs["image"].shape == student.observation_space["image"].shape
    assert obs["image"].ndim == 3 and obs["image"].std() > 0


def test_info_carries_outcome_completion_and_waypoints():
    env = offroad.make("train", route=0, observation="state")
    _, info = env.reset(seed=2)
    assert info["outcome"] == "none" and info["completion"] == 0.0
    assert info["waypoints"].shape == (10, 2)
    for _ in range(30):
        _, _, _, _, info = env.step([0.0, 0.6])
    assert 0.0 < info["completion"] < 1.0 and info["progress_m"] > 1.0
    # the waypoints lie ahead along the route: the first is near the vehicle, the rest spread out
    assert np.all(np.linalg.norm(np.diff(info["waypoints"], axis=0), axis=1) > 1.0)


def test_an_episode_ends_with_its_outcome_and_then_needs_a_reset():
    env = offroad.make("train", route=0, observation="state")
    env.reset(seed=3)
    for _ in range(5000):
        # full lock at full throttle: it leaves the route until the episode ends (rollover, stuck, ...)
        _, reward, terminated, truncated, info = env.step([1.0, 1.0])
        if terminated or truncated:
            break
    assert terminated or truncated
    assert info["outcome"] != "none"
    with pytest.raises(offroad.InputError, match="reset"):
        env.step([0.0, 0.0])
    obs, info = env.reset()
    assert info["outcome"] == "none"


def test_same_seed_same_episode_and_reset_without_seed_moves_on():
    def first_steps(env, seed=None):
        obs, _ = env.reset(seed=seed)
        out = [obs.copy()]
        for _ in range(20):
            obs, *_ = env.step([0.3, 0.8])
            out.append(obs.copy())
        return np.stack(out)

    a = offroad.make("train", observation="state", seed=5)
    b = offroad.make("train", observation="state", seed=5)
    np.testing.assert_array_equal(first_steps(a), first_steps(b))
    np.testing.assert_array_equal(first_steps(a, seed=9), first_steps(b, seed=9))
    # with every route of the suite, later episodes draw other routes: the starts differ
    starts = {tuple(first_steps(a)[0]) for _ in range(4)}
    assert len(starts) > 1


def test_render_returns_an_rgb_image():
    env = offroad.make("train", route=0, observation="state", render_mode="rgb_array", render_size=(160, 120))
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # a picture, not a blank
    env.close()


def test_bad_input_is_an_input_error_naming_it():
    with pytest.raises(offroad.InputError, match="nosuchsuite"):
        offroad.make("nosuchsuite")
    with pytest.raises(offroad.InputError, match="zzz"):
        offroad.make("train", route="zzz")
    with pytest.raises(offroad.InputError, match="pixels"):
        offroad.make("train", observation="pixels")
    env = offroad.make("train", route=0)
    with pytest.raises(offroad.InputError, match="before reset"):
        env.step([0.0, 0.0])
    env.reset(seed=0)
    with pytest.raises(offroad.InputError, match="steer, throttle"):
        env.step([0.0, 0.0, 1.0])


def test_passes_the_gymnasium_env_checker():
    gymnasium = pytest.importorskip("gymnasium", reason="gymnasium is not installed (Debian 12 has no package)")
    from gymnasium.utils.env_checker import check_env

    env = offroad.make("train", route=0, observation="state")
    assert isinstance(env, gymnasium.Env)
    check_env(env, skip_render_check=True)
