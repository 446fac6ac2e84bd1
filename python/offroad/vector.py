"""offroad.make_vec: n driving envs stepped together on C++ threads, the GIL released
(src/python/gym_vec_env.h). Gymnasium's vector API with same-step autoreset: an env whose episode
ended returns the next episode's first observation, and info["final_observation"] /
info["final_info"] (with the masks "_final_observation", "_final_info") hold the ended one's."""

import numpy as np

from . import _offroad
from .env import OBSERVATIONS, _route_text, observation_of
from .spaces import action_space, observation_space


class VecDrivingEnv:
    """n DrivingEnvs on `threads` C++ worker threads (0: one per core). The step's info is empty
    but for the ended episodes' final observations and infos (a DrivingEnv's info each)."""

    metadata = {"render_modes": [], "autoreset_mode": "same-step"}

    def __init__(self, suite, n, route=None, observation="state", seed=0, threads=0):
        if observation not in OBSERVATIONS:
            raise _offroad.InputError(f'observation "{observation}": expected student, teacher or state')
        self._env = _offroad.VecEnv(suite, _route_text(route), observation, int(n), int(threads))
        self.num_envs = int(n)
        layout = self._env.layout
        self.single_observation_space = observation_space(layout)
        self.single_action_space = action_space()
        self.observation_space = observation_space(layout, batch=self.num_envs)
        self.action_space = action_space(batch=self.num_envs)
        self._seed = int(seed)

    def reset(self, seed=None, options=None):
        if options:
            raise _offroad.InputError(f"reset(): no options are known, got {sorted(options)}")
        if seed is not None:
            self._seed = int(seed)
        vectors, images, _, _, _, _ = self._env.reset(self._seed)
        return observation_of(vectors, images), {}

    def step(self, actions):
        vectors, images, rewards, terminated, truncated, finals = self._env.step(actions)
        infos = {}
        if finals:
            final_obs = np.empty(self.num_envs, dtype=object)
            final_info = np.empty(self.num_envs, dtype=object)
            mask = np.zeros(self.num_envs, dtype=bool)
            for env, (vector, image), info in finals:
                final_obs[env] = observation_of(vector, image)
                final_info[env] = info
                mask[env] = True
            infos.update(final_observation=final_obs, _final_observation=mask, final_info=final_info,
                         _final_info=mask.copy())
        return (observation_of(vectors, images), rewards, terminated.view(bool), truncated.view(bool), infos)

    def close(self):
        self._env = None


def make_vec(suite, n, route=None, observation="state", seed=0, threads=0):
    """n envs as make(suite, route, observation) builds one; env e's first episode is seeded from
    `seed` and e, its later ones from that and their count."""
    return VecDrivingEnv(suite, n, route=route, observation=observation, seed=seed, threads=threads)
