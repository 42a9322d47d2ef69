"""The 2-D section planes of the figures: which symbols are fixed, at which values, checked."""

from __future__ import annotations

import math

from ..model.errors import InputError

__all__ = ["section_axes", "pose_section", "joint_section", "check_sections"]


def section_axes(symbols, at: dict | None, bounds, periods, default_axis: int, what: str = "section"):
    """The two free axes, the fixed ones {index: value} and a label of a section of the box
    ``bounds`` over ``symbols``: ``at`` fixes symbols by name (all but two of them), by
    default the middle of ``default_axis`` and then of its neighbours. A periodic axis's value
    is taken into its window; any other must lie within its bounds. InputError names ``what``."""
    names = [s.name for s in symbols]
    fixed = {}
    for key, value in (at or {}).items():
        name = key.name if hasattr(key, "name") else str(key)
        if name not in names:
            raise InputError(f"{what}: {name!r} is not one of {names}")
        k = names.index(name)
        v = float(value)
        lo, hi = bounds[k]
        if not math.isfinite(v):
            raise InputError(f"{what}: {name}={v} is not a finite number")
        if periods[k] is not None and not lo <= v <= hi:
            v = lo + (v - lo) % periods[k]
        elif not lo <= v <= hi:
            raise InputError(f"{what}: {name}={v:g} lies outside {name}'s range {lo:g} .. {hi:g}: "
                             f"the section would be empty")
        fixed[k] = v
    if not fixed:
        n = len(symbols)
        order = list(range(n - 1, -1, -1)) if default_axis == n - 1 else list(range(n))
        for k in order[:max(n - 2, 0)]:
            lo, hi = bounds[k]
            fixed[k] = (lo + hi) / 2
    free = [k for k in range(len(symbols)) if k not in fixed]
    if len(free) != 2:
        raise InputError(f"{what}: fix {len(symbols) - 2} of {names}, leaving two free axes")
    label = ", ".join(f"{names[k]} = {v:g}" for k, v in fixed.items())
    return (free[0], free[1]), fixed, label


def pose_section(robot, at: dict | None, what: str = "w_section"):
    """`section_axes` of the pose box, by default at the middle of the last pose axis."""
    return section_axes(robot.pose, at, robot.pose_bounds, robot.periods, robot.n - 1, what)


def joint_section(robot, at: dict | None, what: str = "q_section"):
    """`section_axes` of the joint box, by default at the middle of the first joint."""
    return section_axes(robot.joints, at, robot.joint_limits, robot.joint_periods, 0, what)


def check_sections(robot, w_section: dict | None, q_section: dict | None,
                   names: tuple[str, str] = ("--w-section", "--q-section")) -> None:
    """Check the figures' section planes of W and Q before the work (the analysis, the drawing);
    ``names`` name them in the messages."""
    pose_section(robot, w_section, names[0])
    joint_section(robot, q_section, names[1])
