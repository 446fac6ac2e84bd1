"""offroad.make: one driving env with the Gymnasium API over the C++ training env
(src/python/gym_env.h: learning::DrivingEnv, its reward, termination and observations)."""

import numpy as np

from . import _offroad
from .seeding import episode_seed
from .spaces import HAVE_GYMNASIUM, action_space, observation_space

if HAVE_GYMNASIUM:  # pragma: no cover - depends on what is installed
    import gymnasium

    _Base = gymnasium.Env
else:
    _Base = object

OBSERVATIONS = ("student", "teacher", "state")


def _route_text(route):
    return "" if route is None else str(route)


def observation_of(vector, image):
    """The env's observation: the vector (teacher, state) or {"vector", "image"} (student)."""
    return vector if image is None else {"vector": vector, "image": image}


class DrivingEnv(_Base):
    """A vehicle on a suite's route (or a route drawn per episode from the whole suite).

    reset(seed=None, options=None) -> (obs, info); step(action) -> (obs, reward, terminated,
    truncated, info); render() -> an RGB array (height x width x 3, uint8); close().
    info: route, outcome ("none" while the episode runs, then success, timeout, rollover, ...),
    completion (as the harness records it), progress_m, time_s, collisions and waypoints (k x 2,
    world frame: the guidance the observation encodes)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, suite, route=None, observation="state", seed=0, render_mode=None,
                 render_size=(320, 240), camera="chase"):
        if observation not in OBSERVATIONS:
            raise _offroad.InputError(f'observation "{observation}": expected student, teacher or state')
        if render_mode not in (None, "rgb_array"):
            raise _offroad.InputError(f'render_mode "{render_mode}": only "rgb_array" (or None)')
        self._env = _offroad.Env(suite, _route_text(route), observation)
        self.suite, self.route, self.observation = suite, route, observation
        self.render_mode = render_mode
        self.render_size = tuple(render_size)
        self.camera = camera
        layout = self._env.layout
        self.observation_space = observation_space(layout)
        self.action_space = action_space()
        self._base_seed = int(seed)
        self._episode = 0
        self._done = True

    def reset(self, seed=None, options=None):
        if options:
            raise _offroad.InputError(f"reset(): no options are known, got {sorted(options)}")
        if seed is not None:
            self._base_seed, self._episode = int(seed), 0
        if HAVE_GYMNASIUM:  # pragma: no cover - seeds gymnasium's np_random, as its checker expects
            super().reset(seed=seed)
        vector, image = self._env.reset(episode_seed(self._base_seed, self._episode))
        self._episode += 1
        self._done = False
        return observation_of(vector, image), self._env.info()

    def step(self, action):
        a = np.asarray(action, dtype=np.float32).reshape(-1)
        if a.shape != (2,):
            raise _offroad.InputError(f"step(): the action is (steer, throttle), got shape {np.shape(action)}")
        (vector, image), reward, terminated, truncated = self._env.step(float(a[0]), float(a[1]))
        self._done = terminated or truncated
        return observation_of(vector, image), float(reward), bool(terminated), bool(truncated), self._env.info()

    def render(self):
        width, height = self.render_size
        return self._env.render(int(width), int(height), self.camera)

    def close(self):
        self._env = None

    @property
    def unwrapped(self):
        return self

    def __repr__(self):
        return f"offroad.DrivingEnv(suite={self.suite!r}, route={self.route!r}, observation={self.observation!r})"


def make(suite, route=None, observation="state", seed=0, **kwargs):
    """A DrivingEnv: `suite` a suite name or file, `route` a route id or index (None: every route,
    one drawn per episode), `observation` "student", "teacher" or "state", `seed` the first
    episode's seed (reset(seed=...) overrides it)."""
    return DrivingEnv(suite, route=route, observation=observation, seed=seed, **kwargs)
