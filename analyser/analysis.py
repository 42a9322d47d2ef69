"""`analyse(robot, options) -> Analysis`: the paper's method, step by step, in its order.

    2.2   the workspace tree W over the pose box (octree model)
    2.3   the type-1 and type-2 singular sets, as leaf sets of W
    3.1   the reachable joint space Q = g(W), from the image of the singular surface
    4     the characteristic surfaces S_c, with W refined around them
    3.1   the aspects: components of W minus the singular surface
    5.1   the basic regions, basic components and joint-space domains
    5.2   the uniqueness domains
    5     sampled checks of Proposition 1 and Theorem 1

This is the only module that sequences the steps. Each step takes values and returns
values, and is a function of its own module, callable alone from a research script:

>>> kin = compile_robot(load_robot("rpr3"))
>>> ws = build_workspace(kin, depth=6)                          # 2.2, 2.3
>>> lo, hi = ws.tree.bounds(ws.may_meet_singular)
>>> js = build_joint_space(kin, lo, hi, depth=7)                 # 3.1
>>> ws_c, image_domain = characteristic_surfaces(kin, ws, js)    # 4
>>> aspects = find_aspects(ws_c)                                 # 3.1
>>> domains = find_domains(ws_c, aspects, image_domain, js)      # 5
"""

from __future__ import annotations

import numpy as np

from .io.progress import Progress
from .model.robot import Robot
from .numerics.kinematics import compile_robot
from .options import PRESETS, Options
from .result import Analysis
from .sets.aspects import find_aspects
from .sets.characteristic import characteristic_surfaces
from .sets.checks import check_domains
from .sets.domains import find_domains, solutions_per_aspect
from .sets.jointspace import build_joint_space
from .sets.workspace import build_workspace

__all__ = ["analyse"]


def analyse(robot: Robot, options: Options | None = None, progress: bool | None = None) -> Analysis:
    """Run the analysis of ``robot`` (see the module docstring for the steps).

    Parameters
    ----------
    robot : from `load_robot`.
    options : an `Options`, or None for ``PRESETS["default"]``.
    progress : print progress on stderr (default: when stderr is a terminal).
    """
    o = PRESETS["default"] if options is None else options
    rng = np.random.default_rng(o.seed)
    log = Progress(progress)
    with log.step("compile"):
        kin = compile_robot(robot)
        kin.enclosure(centred=False), kin.enclosure(centred=o.mean_value)
    with log.step("workspace"):
        ws = build_workspace(kin, o.depth, o.min_depth, o.mean_value, progress=log.levels("workspace"))
    with log.step("joint space"):
        lo, hi = ws.tree.bounds(ws.may_meet_singular)
        js = build_joint_space(kin, lo, hi, o.q_depth(robot.n), o.band_cells, o.count_samples, rng,
                               o.mean_value, o.dkm_seed)
    with log.step("characteristic surfaces"):
        ws, image_domain = characteristic_surfaces(kin, ws, js, o.characteristic_levels, o.mean_value,
                                                   progress=log.levels("workspace refined around S_c"))
    with log.step("aspects"):
        aspects = find_aspects(ws, o.speck_fraction)
    with log.step("basic regions and domains"):
        expected = solutions_per_aspect(kin, ws, aspects, js, rng, o.count_samples, o.dkm_seed)
        domains = find_domains(ws, aspects, image_domain, js, o.region_fraction, expected=expected)
    with log.step("checks"):
        checks = check_domains(kin, ws, js, domains, o.check_samples, o.check_margin, rng, dkm_seed=o.dkm_seed)
        splits: list = []
        for _ in range(3):  # Theorem 1 fails where a region holds two solutions: cut it, check again
            if not checks["double_covered_leaves"]:
                break
            splits += [tuple(p) for p in checks["double_covered_leaves"]]
            domains = find_domains(ws, aspects, image_domain, js, o.region_fraction, expected=expected,
                                   splits=splits)
            checks = check_domains(kin, ws, js, domains, o.check_samples, o.check_margin, rng,
                                   dkm_seed=o.dkm_seed)
    return Analysis(robot=robot, options=o, workspace=ws, aspects=aspects, joint_space=js,
                    image_domain=image_domain, domains=domains, checks=checks, timings=dict(log.timings))
