"""Episode seeds: the first episode after reset(seed=s) is the C++ env's reset(s); the k-th next
one (reset() without a seed) is seeded from s and k, so a run is the same on every machine."""

_MASK = (1 << 64) - 1


def episode_seed(base, episode):
    """The seed of episode `episode` (0: `base` itself) of a run seeded with `base`."""
    if episode == 0:
        return base & _MASK
    # splitmix64 of (base, episode): a fixed, documented mix
    z = (base + 0x9E3779B97F4A7C15 * (episode + 1)) & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)
