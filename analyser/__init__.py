"""analyser: aspects, characteristic surfaces and uniqueness domains of parallel manipulators.

A robot is declared symbolically (`Robot`, one file per robot in robots/); `compile_robot`
turns it into compiled kinematics; `solve_dkm` finds every direct-kinematic solution of a
joint vector and `track` follows one along a joint-space path; `analyse` runs the paper's
whole method and returns an `Analysis`.

The package's folders are the stages of the data flow:

    model/     the robot: its declaration, validation, loading, symbolic derivations
    numerics/  compiled kinematics, interval enclosures, the DKM homotopy, caches
    sets/      trees and the paper's sets: W, Q, aspects, S_c, regions, domains, checks
    io/        figures, drawings, exports, progress, the command line
    options.py, analysis.py, result.py   the analysis: its options, its steps, its result
    paths.py, cusps.py                   assembly-mode changing trajectories, cusp points

Memory: numpy advises the kernel to back its large arrays with transparent huge pages; where
the kernel must compact memory to find them, as on the small virtual machines this tool is
benchmarked on, first touching fresh memory became 10-20 times slower (400 MB: 5.7 s against
0.3 s) and the default analysis spent a quarter of its time there. Imported before numpy,
analyser turns that advice off unless ``NUMPY_MADVISE_HUGEPAGE`` is already set (numpy reads
it once, at its import; set it to 1 to keep the advice).
"""

import os

os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")

from .analysis import analyse, analyse_modes  # noqa: E402  (numpy reads the variable at its import)
from .model.errors import AnalyserError, InputError, RobotError
from .model.loader import list_robots, load_robot
from .model.robot import Robot
from .numerics.dkm import DKMBatch, DKMResult, Track, solve_dkm, track
from .numerics.kinematics import Kinematics, compile_robot
from .options import Options, PRESETS
from .result import Analysis

__all__ = ["AnalyserError", "InputError", "RobotError", "Robot", "list_robots", "load_robot", "analyse_modes",
           "compile_robot", "Kinematics", "solve_dkm", "track", "DKMResult", "DKMBatch", "Track",
           "analyse", "Options", "PRESETS", "Analysis"]
