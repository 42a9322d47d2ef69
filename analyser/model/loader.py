"""Robot files: `load_robot(name or path) -> Robot`, and the list of the robots shipped in robots/.

A robot file is any Python file that defines ``make(**geometry) -> Robot``, with the
geometry as keyword defaults and a docstring citing its source. The robots shipped with
analyser live in the top-level ``robots/`` folder (installed as ``analyser.robots``).
"""

from __future__ import annotations

import importlib.util
import inspect
import math
import numbers
import sys
from pathlib import Path

import casadi as ca

from .. import robots
from ..numerics.translate import to_casadi
from .degenerate import check_not_degenerate
from .errors import AnalyserError, InputError, RobotError
from .robot import Robot

__all__ = ["load_robot", "list_robots", "robots_dir", "robot_file", "geometry_parameters", "check_geometry_value",
           "as_geometry_value"]


def robots_dir() -> Path:
    """The folder of the robot files shipped with analyser."""
    return Path(robots.__file__).parent


def list_robots() -> dict[str, Path]:
    """The shipped robots: name -> file, sorted by name."""
    return {p.stem: p for p in sorted(robots_dir().glob("*.py")) if not p.stem.startswith("_")}


def _resolve(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    if text.endswith(".py") or "/" in text or "\\" in text:
        path = Path(text)
        if not path.is_file():
            raise RobotError(f"{path}: no such robot file")
        return path
    shipped = list_robots()
    if text not in shipped:
        raise RobotError(f"unknown robot {text!r}: the shipped robots are {sorted(shipped)}, "
                         "or give the path of a .py file")
    return shipped[text]


def _module(path: Path):
    spec = importlib.util.spec_from_file_location(f"analyser_robot_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise RobotError(f"{path}: cannot be loaded as a Python file")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except SyntaxError as exc:
        raise RobotError(f"{path}: syntax error at line {exc.lineno}: {exc.msg}") from None
    except Exception as exc:
        raise RobotError(f"{path}: importing the file raised {type(exc).__name__}: {exc}") from None
    return module


def robot_file(name_or_path: str | Path) -> Path:
    """The file of a shipped robot's name or of a path (RobotError if there is none)."""
    return _resolve(name_or_path).resolve()


def geometry_parameters(name_or_path: str | Path) -> dict[str, object]:
    """The keyword arguments of a robot file's ``make`` with their defaults (None if it has none)."""
    path = _resolve(name_or_path)
    make = getattr(_module(path), "make", None)
    if make is None or not callable(make):
        raise RobotError(f"{path}: defines no function make(**geometry) -> Robot")
    return {name: (None if p.default is inspect.Parameter.empty else p.default)
            for name, p in inspect.signature(make).parameters.items()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def as_geometry_value(value, default):
    """A geometry argument's value as analyse, dkm and sweep read it: 0 and 1 as False and True
    where make()'s default is a bool."""
    if isinstance(default, bool) and not isinstance(value, bool) and value in (0, 1):
        return bool(value)
    return value


def check_geometry_value(key: str, value, default, item: str) -> None:
    """Refuse a geometry argument's value given as ``--param item`` (analyse, dkm, sweep): an
    InputError where it is a number that is not finite, or is not a bool (a number) where make()'s
    default is one."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool) and not math.isfinite(value):
        raise InputError(f"--param {item}: {key} must be a finite number")
    if isinstance(default, bool) and not isinstance(value, bool):
        raise InputError(f"--param {item}: {key} takes True or False (default {default})")
    if isinstance(default, (int, float)) and not isinstance(default, bool) and \
            (isinstance(value, bool) or not isinstance(value, numbers.Real)):
        raise InputError(f"--param {item}: {key} takes a number (default {default:g})")


def load_robot(name_or_path: str | Path, **geometry) -> Robot:
    """Load a robot by the name of a file in robots/ or by the path of any .py file.

    Parameters
    ----------
    name_or_path : a shipped robot's name ("rpr3") or a path ("my_robots/five_bar.py").
    **geometry : keyword arguments passed to the file's ``make``.

    Raises
    ------
    RobotError
        Naming the file and the problem: missing file, syntax error, no ``make``,
        ``make`` raising or returning something other than a `Robot`, a `Robot`
        that fails validation, or a degenerate one (an equation without pose symbols,
        det A or det B vanishing identically: `analyser.model.degenerate`).
    """
    path = _resolve(name_or_path)
    module = _module(path)
    make = getattr(module, "make", None)
    if make is None or not callable(make):
        raise RobotError(f"{path}: defines no function make(**geometry) -> Robot")
    try:
        inspect.signature(make).bind(**geometry)
    except TypeError as exc:
        raise RobotError(f"{path}: make() does not accept {sorted(geometry)}: {exc}") from None
    try:
        robot = make(**geometry)
    except AnalyserError as exc:
        raise RobotError(f"{path}: {exc}") from None
    except Exception as exc:
        call = ", ".join(f"{k}={v!r}" for k, v in geometry.items())
        raise RobotError(f"{path}: make({call}) raised {type(exc).__name__}: {exc}") from None
    if not isinstance(robot, Robot):
        raise RobotError(f"{path}: make() returned {type(robot).__name__}, not an analyser Robot")
    _check_functions(robot, path)
    try:
        check_not_degenerate(robot)
    except RobotError as exc:
        raise RobotError(f"{path}: {exc}") from None
    return robot


def _check_functions(robot: Robot, path: Path) -> None:
    """Refuse, at load, a function or value that the compiled code cannot evaluate, naming the
    file, the equation or IKM entry, and the function (what the interval code alone lacks is
    said where an analysis builds it, with the expression as written)."""
    env = {s: ca.SX.sym(s.name) for s in (*robot.pose, *robot.joints)}
    named = [(f"equations[{i}]", e) for i, e in enumerate(robot.equations)]
    for j, branches in enumerate(robot.branches or ()):
        several = len(branches) > 1
        named += [(f"ikm[{j}][{k}]" if several else f"ikm[{j}]", e) for k, e in enumerate(branches)]
    for name, e in named:
        try:
            to_casadi(e, env)
        except RobotError as exc:
            raise RobotError(f"{path}: {name} = {e}: {exc}") from None


def robot_doc(name_or_path: str | Path) -> tuple[str, list[tuple[str, object]], str]:
    """A robot file's docstring, its geometry arguments (name, default) and make()'s docstring."""
    path = _resolve(name_or_path)
    module = sys.modules.get(f"analyser_robot_{path.stem}") or _module(path)
    make = getattr(module, "make", None)
    if make is None or not callable(make):
        raise RobotError(f"{path}: defines no function make(**geometry) -> Robot")
    args = [(p.name, p.default if p.default is not inspect.Parameter.empty else None)
            for p in inspect.signature(make).parameters.values()]
    return inspect.getdoc(module) or "", args, inspect.getdoc(make) or ""


def robot_summary(path: Path) -> str:
    """The first line of a robot file's docstring, without running it twice."""
    module = sys.modules.get(f"analyser_robot_{path.stem}") or _module(path)
    doc = inspect.getdoc(module) or ""
    return doc.splitlines()[0] if doc else ""
