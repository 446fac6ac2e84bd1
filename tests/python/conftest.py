"""Shared fixtures of the Python package's tests (run from ctest: tests/python/CMakeLists.txt sets
PYTHONPATH to the build tree's package, OFFROAD_BINARY and OFFROAD_TEST_TMP)."""

import os
import pathlib
import tempfile

import numpy as np
import pytest


@pytest.fixture
def workdir():
    """A fresh folder under the build tree's test_tmp (or the system's temporary folder)."""
    root = pathlib.Path(os.environ.get("OFFROAD_TEST_TMP", tempfile.gettempdir()))
    root.mkdir(parents=True, exist_ok=True)
    return pathlib.Path(tempfile.mkdtemp(prefix="python-", dir=root))


@pytest.fixture
def offroad_binary():
    binary = os.environ.get("OFFROAD_BINARY")
    if not binary:
        pytest.skip("OFFROAD_BINARY is not set (run from ctest)")
    return binary


def random_actions(count, seed):
    """`count` (steer, throttle) pairs, mostly forward, reproducible."""
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, size=(count, 2)).astype(np.float32)
    actions[:, 1] = np.abs(actions[:, 1])
    return actions
