"""Python policies the evaluation tests run, importable as py:policies:<name> (tests/python/ is on
the path of a test that runs the binary)."""

import numpy as np


class Follow:
    """Steers toward the state's first dense point (body frame x, y at 8 and 9) at half throttle."""

    observation = "state"

    def __init__(self):
        self.steps = 0
        self.routes = []

    def reset(self, info):
        self.steps = 0
        self.routes.append(info["route"])

    def act(self, obs):
        self.steps += 1
        return np.array([np.clip(3.0 * obs[9], -1.0, 1.0), 0.5])


class FailsOnSecondRoute(Follow):
    """Follow, but raises on slopes-02 after ten decisions."""

    def reset(self, info):
        super().reset(info)
        self.route = info["route"]

    def act(self, obs):
        if self.route == "slopes-02" and self.steps == 10:
            raise RuntimeError("deliberate failure on " + self.route)
        return super().act(obs)


def wrong_shape(obs):
    return [0.0, 0.5, 1.0]
