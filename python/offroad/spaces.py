"""Observation and action spaces: gymnasium.spaces when gymnasium is importable, otherwise small
classes with the same attributes (Debian 12 packages no gymnasium; docs/python.md)."""

import numpy as np

try:  # pragma: no cover - depends on what is installed
    from gymnasium.spaces import Box, Dict

    HAVE_GYMNASIUM = True
except ImportError:
    HAVE_GYMNASIUM = False

    class Box:
        """A box in R^n: low, high, shape and dtype as gymnasium.spaces.Box has them."""

        def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
            self.dtype = np.dtype(dtype)
            if shape is None:
                shape = np.shape(low)
            self.shape = tuple(int(n) for n in shape)
            self.low = np.full(self.shape, low, dtype=self.dtype)
            self.high = np.full(self.shape, high, dtype=self.dtype)
            self._rng = np.random.default_rng(seed)

        def seed(self, seed=None):
            self._rng = np.random.default_rng(seed)
            return [seed]

        def sample(self):
            """Uniform in the bounded dimensions, standard normal in the unbounded ones."""
            low = np.where(np.isfinite(self.low), self.low, -1.0)
            high = np.where(np.isfinite(self.high), self.high, 1.0)
            x = self._rng.uniform(low, high)
            unbounded = ~(np.isfinite(self.low) & np.isfinite(self.high))
            x[unbounded] = self._rng.standard_normal(int(unbounded.sum()))
            return x.astype(self.dtype)

        def contains(self, x):
            x = np.asarray(x)
            return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

        __contains__ = contains

        def __repr__(self):
            return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"

    class Dict:
        """Named sub-spaces, as gymnasium.spaces.Dict: .spaces and item access."""

        def __init__(self, spaces, seed=None):
            self.spaces = dict(spaces)
            self.shape = None
            self.dtype = None

        def __getitem__(self, key):
            return self.spaces[key]

        def keys(self):
            return self.spaces.keys()

        def seed(self, seed=None):
            for k, s in enumerate(self.spaces.values()):
                s.seed(None if seed is None else seed + k)
            return [seed]

        def sample(self):
            return {k: s.sample() for k, s in self.spaces.items()}

        def contains(self, x):
            return isinstance(x, dict) and x.keys() == self.spaces.keys() and all(
                s.contains(x[k]) for k, s in self.spaces.items())

        __contains__ = contains

        def __repr__(self):
            return "Dict(" + ", ".join(f"{k}: {s!r}" for k, s in self.spaces.items()) + ")"


def observation_space(layout, batch=None):
    """The space of an observation with `layout` (the C++ env's sizes), batched if `batch` is set."""
    lead = () if batch is None else (batch,)
    vector = Box(-np.inf, np.inf, shape=lead + (layout["vector_size"],), dtype=np.float32)
    if layout["image_shape"] is None:
        return vector
    image = Box(-np.inf, np.inf, shape=lead + tuple(layout["image_shape"]), dtype=np.float32)
    return Dict({"vector": vector, "image": image})


def action_space(batch=None):
    """(steer, throttle) in [-1, 1]^2 (batched: one row per env)."""
    lead = () if batch is None else (batch,)
    return Box(-1.0, 1.0, shape=lead + (2,), dtype=np.float32)
