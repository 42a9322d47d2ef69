"""`analyse(robot, options) -> Analysis`: the paper's method, step by step, in its order.

    2.2   the workspace tree W over the pose box (octree model)
    2.3   the type-1 and type-2 singular sets, as leaf sets of W
    3.1   the reachable joint space Q = g(W), from the image of the singular surface
    4     the characteristic surfaces S_c, with W refined around them
    3.1   the aspects: components of W minus the singular surface
    5.1   the basic regions, basic components and joint-space domains
    5.2   the uniqueness domains
    5     sampled checks of Proposition 1 and Theorem 1

This is the only module that sequences the steps; each step is a function of its own
module, callable alone from a research script.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from dataclasses import asdict, dataclass, replace

import numpy as np

from .aspects import find_aspects
from .characteristic import build_characteristic
from .checks import check_domains
from .domains import find_domains, solutions_per_aspect
from .errors import InputError
from .interval import IntervalFunction
from .jointspace import build_joint_space
from .kinematics import compile_robot
from .result import Analysis
from .robot import Robot
from .workspace import OUTSIDE, build_workspace, workspace_expressions

__all__ = ["Options", "PRESETS", "analyse"]


@dataclass(frozen=True)
class Options:
    """What an analysis computes, and how finely.

    depth : the workspace tree's depth (at most 2^depth cells per axis).
    joint_depth : the joint-space grid's depth (default: depth + 1, at most 2^24 cells).
    extra : levels of refinement beyond depth around the characteristic surfaces.
    min_depth : levels subdivided before any classification.
    mean_value : add the centred interval form where the natural one does not decide.
    spread : thickness, in joint cells, of the band that covers g(S) in Q.
    speck_fraction : components below this fraction of vol W are specks, not aspects.
    samples : DKM samples per component of Q - g(S) to count its solutions.
    region_fraction : basic regions below this fraction of their aspect are slivers.
    check_samples : joint vectors drawn for the checks of Proposition 1 and Theorem 1.
    check_margin : their distance to the band around g(S), in joint cells.
    seed : seeds every random choice (the DKM start system, the samples).
    """
    depth: int = 7
    joint_depth: int | None = None
    extra: int = 1
    min_depth: int = 2
    mean_value: bool = True
    spread: float = 2.0
    speck_fraction: float = 1e-4
    samples: int = 3
    region_fraction: float = 1e-4
    check_samples: int = 2000
    check_margin: int = 1
    seed: int = 0

    def __post_init__(self):
        if not isinstance(self.depth, int) or not 1 <= self.depth <= 12:
            raise InputError(f"depth must be an integer from 1 to 12, got {self.depth!r}")
        if self.joint_depth is not None and not 1 <= self.joint_depth <= 12:
            raise InputError(f"joint_depth must be from 1 to 12, got {self.joint_depth!r}")
        if self.spread <= 0 or self.samples < 1 or not 0 <= self.speck_fraction < 1:
            raise InputError("spread must be > 0, samples >= 1 and 0 <= speck_fraction < 1")

    def q_depth(self, n: int) -> int:
        """The joint grid's depth for an n-DOF robot."""
        if self.joint_depth is not None:
            return self.joint_depth
        return min(self.depth + 1, 24 // n)

    def key(self) -> str:
        return hashlib.sha256(json.dumps(asdict(self), sort_keys=True).encode()).hexdigest()[:16]


PRESETS = {"fast": Options(depth=6), "default": Options(depth=7), "fine": Options(depth=8, extra=1)}


class Progress:
    """Step timings, and progress lines on a terminal (stderr), nothing elsewhere."""

    def __init__(self, enabled: bool | None = None):
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.timings: dict[str, float] = {}

    def step(self, name: str):
        progress = self

        class _Step:
            def __enter__(self):
                self.t = time.perf_counter()
                progress.say(f"{name} ...")
                return self

            def __exit__(self, *exc):
                dt = time.perf_counter() - self.t
                progress.timings[name] = round(dt, 3)
                progress.say(f"{name}: {dt:.1f} s", end="\n")
                return False

        return _Step()

    def say(self, text: str, end: str = "") -> None:
        if self.enabled:
            print(f"\r\033[K{text}", end=end, file=sys.stderr, flush=True)

    def levels(self, name: str):
        return lambda level, cells, leaves: self.say(f"{name}: level {level}, {cells:,} cells, {leaves:,} leaves")


def analyse(robot: Robot, options: Options | None = None, progress: bool | None = None) -> Analysis:
    """Run the analysis of ``robot`` (see the module docstring for the steps).

    Parameters
    ----------
    robot : from `load_robot`.
    options : an `Options`, or None for ``PRESETS["default"]``.
    progress : print progress on stderr (default: when stderr is a terminal).
    """
    options = PRESETS["default"] if options is None else options
    rng = np.random.default_rng(options.seed)
    log = Progress(progress)
    n = robot.n
    with log.step("compile"):
        kin = compile_robot(robot)
        g, det_A, _ = workspace_expressions(robot)
        image_bounds = IntervalFunction([*g, det_A], robot.pose, mean_value=options.mean_value)
    with log.step("workspace"):
        ws0 = build_workspace(robot, kin, options.depth, options.min_depth, options.mean_value,
                              progress=log.levels("workspace"))
    with log.step("joint space"):
        singular = np.flatnonzero((ws0.sign == 0) & (ws0.cls != OUTSIDE))
        lo, hi = ws0.tree.bounds(singular)
        js = build_joint_space(kin, image_bounds, lo, hi, options.q_depth(n), options.spread,
                               options.samples, rng)
    with log.step("characteristic surfaces"):
        ws, component = build_characteristic(robot, kin, js, options.depth, options.extra, options.min_depth,
                                             options.mean_value, progress=log.levels("refined workspace"))
    with log.step("aspects"):
        aspects = find_aspects(ws, options.speck_fraction)
    with log.step("basic regions and domains"):
        expected = solutions_per_aspect(kin, ws, aspects, js, rng, options.samples)
        domains = find_domains(ws, aspects, component, js, options.region_fraction, expected=expected)
    with log.step("checks"):
        checks = check_domains(kin, ws, js, domains, options.check_samples, options.check_margin, rng)
        splits: list = []
        for _ in range(3):  # Theorem 1 fails where a region holds two solutions: cut it, check again
            if not checks["double_covered_leaves"]:
                break
            splits += [tuple(p) for p in checks["double_covered_leaves"]]
            domains = find_domains(ws, aspects, component, js, options.region_fraction, expected=expected,
                                   splits=splits)
            checks = check_domains(kin, ws, js, domains, options.check_samples, options.check_margin, rng)
    return Analysis(robot=robot, options=options, workspace=ws, aspects=aspects, joint_space=js,
                    component=component, domains=domains, checks=checks, timings=dict(log.timings))


def with_options(base: str | Options = "default", **changes) -> Options:
    """A preset (or options) with some fields changed: ``with_options("fast", seed=3)``."""
    if isinstance(base, str):
        if base not in PRESETS:
            raise InputError(f"unknown preset {base!r}: the presets are {sorted(PRESETS)}")
        base = PRESETS[base]
    return replace(base, **{k: v for k, v in changes.items() if v is not None})
