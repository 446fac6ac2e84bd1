"""offroad.make_vec: n envs on C++ threads, each the single env it stands for."""

import numpy as np

import offroad
from conftest import random_actions


def test_each_env_is_the_single_env_with_its_derived_seed():
    n, steps = 3, 60
    vec = offroad.make_vec("train", n, route=0, observation="state", seed=4, threads=2)
    obs, _ = vec.reset()
    assert obs.shape == (n, offroad.observation_size("state")) and vec.observation_space.shape == obs.shape
    actions = np.stack([random_actions(steps, seed=e) for e in range(n)], axis=1)  # steps x n x 2
    vec_obs, vec_rewards = [obs.copy()], []
    for t in range(steps):
        obs, rewards, terminated, truncated, _ = vec.step(actions[t])
        assert not terminated.any() and not truncated.any()
        vec_obs.append(obs.copy())
        vec_rewards.append(rewards.copy())
    for e in range(n):
        single = offroad.make("train", route=0, observation="state")
        o, _ = single.reset(seed=offroad._offroad.derive_seed(4, [e]))
        np.testing.assert_array_equal(o, vec_obs[0][e])
        for t in range(steps):
            o, r, *_ = single.step(actions[t, e])
            np.testing.assert_array_equal(o, vec_obs[t + 1][e], err_msg=f"env {e} step {t}")
            assert r == vec_rewards[t][e]


def test_thread_count_does_not_change_results():
    def run(threads):
        vec = offroad.make_vec("train", 4, observation="state", seed=8, threads=threads)
        obs, _ = vec.reset()
        out = [obs.copy()]
        for t in range(40):
            obs, *_ = vec.step(np.tile([0.2, 0.7], (4, 1)))
            out.append(obs.copy())
        return np.stack(out)

    np.testing.assert_array_equal(run(1), run(2))


def test_an_ended_episode_is_reset_and_its_final_observation_kept():
    vec = offroad.make_vec("train", 2, route=0, observation="state", seed=1, threads=2)
    vec.reset()
    for _ in range(5000):
        # env 0 drives off at full lock until its episode ends; env 1 waits
        obs, _, terminated, truncated, info = vec.step(np.array([[1.0, 1.0], [0.0, 0.0]], dtype=np.float32))
        if terminated[0] or truncated[0]:
            break
    assert terminated[0] or truncated[0]
    assert info["_final_observation"].tolist() == [True, False]
    assert info["final_info"][0]["outcome"] != "none"
    final = info["final_observation"][0]
    assert final.shape == obs[0].shape and not np.array_equal(final, obs[0])
    # the new episode starts at the route's start, at rest
    single = offroad.make("train", route=0, observation="state")
    start, _ = single.reset(seed=0)
    np.testing.assert_allclose(obs[0][:8], start[:8], atol=1e-3)


def test_student_observations_are_batched_with_images():
    vec = offroad.make_vec("train", 2, route=0, observation="student", seed=0, threads=2)
    obs, _ = vec.reset()
    assert obs["vector"].shape[0] == 2 and obs["image"].shape[0] == 2 and obs["image"].ndim == 4
    obs, *_ = vec.step(np.zeros((2, 2), dtype=np.float32))
    assert obs["image"].std() > 0
