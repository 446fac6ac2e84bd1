"""Episode seeds: the first episode after reset(seed=s) is the C++ env's reset(s); the k-th next
one (reset() without a seed) is seeded derive_seed(s, [k]) (the C++ derivation, core/random.h), as
make_vec seeds an env's later episodes, so a run is the same on every machine."""

from . import _offroad


def episode_seed(base, episode):
    """The seed of episode `episode` (0: `base` itself) of a run seeded with `base`."""
    return base if episode == 0 else _offroad.derive_seed(base, [episode])
