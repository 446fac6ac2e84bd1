"""offroad-bench in Python (docs/python.md): Gymnasium-style driving envs over the C++ training env
(make, make_vec), Python policies under the C++ evaluation harness (evaluate), and the spaces.

The compiled part is offroad._offroad (src/python/); with the build tree, PYTHONPATH=<build>/python.
"""

from ._offroad import InputError, __version__, observation_size
from .env import DrivingEnv, make
from .evaluation import Evaluation, evaluate
from .spaces import HAVE_GYMNASIUM
from .vector import VecDrivingEnv, make_vec

__all__ = ["DrivingEnv", "Evaluation", "HAVE_GYMNASIUM", "InputError", "VecDrivingEnv", "__version__", "evaluate",
           "make", "make_vec", "observation_size"]
