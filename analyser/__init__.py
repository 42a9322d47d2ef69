"""analyser: aspects, characteristic surfaces and uniqueness domains of parallel manipulators.

A robot is declared symbolically (`Robot`, one file per robot in robots/); `compile_robot`
turns it into compiled kinematics; `solve_dkm` finds every direct-kinematic solution of a
joint vector and `track` follows one along a joint-space path.
"""

from .errors import AnalyserError, InputError, RobotError
from .robot import Robot
from .loader import list_robots, load_robot

__all__ = ["AnalyserError", "InputError", "RobotError", "Robot", "list_robots", "load_robot",
           "compile_robot", "Kinematics", "solve_dkm", "track", "DKMResult", "DKMBatch", "Track"]


def __getattr__(name):
    # The numerical modules import casadi; keep `import analyser` (and robot files) light.
    if name in ("compile_robot", "Kinematics"):
        from . import kinematics
        return getattr(kinematics, name)
    if name in ("solve_dkm", "track", "DKMResult", "DKMBatch", "Track"):
        from . import dkm
        return getattr(dkm, name)
    raise AttributeError(f"module 'analyser' has no attribute {name!r}")
