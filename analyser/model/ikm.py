"""The IKM q = g(X) solved from a robot's equations when its file gives none, and the checks of a
declared one that need its values.

Where each equation involves one joint in closed form (`leg_branches`), `solved_ikm` keeps every
branch that lands within the joint's limits at one of ``IKM_SAMPLES`` seeded poses: each choice
of one branch per joint is a working mode (`analyser.model.robot.Robot.modes`), so a file
without an IKM is analysed in every mode, never in a silent choice of one.
`check_angles_within_limits` refuses a declared branch of an angle with stops that gives a value
a turn outside them.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from .errors import RobotError

__all__ = ["IKM_SAMPLES", "leg_branches", "solved_ikm", "check_angles_within_limits"]


IKM_SAMPLES = 4096   # seeded poses on which a solved branch is tried against the joint limits


def _pose_samples(pose, box, periodic, count: int = IKM_SAMPLES) -> np.ndarray:
    """(count, n) seeded poses uniform in the pose box (a periodic axis over one period)."""
    bounds = np.array([(-periodic[s] / 2, periodic[s] / 2) if s in periodic else box[s] for s in pose])
    return np.random.default_rng(0).uniform(bounds[:, 0], bounds[:, 1], size=(count, len(pose)))


def _values(expr, symbols, points: np.ndarray) -> np.ndarray | None:
    """(N,) the values of ``expr`` at the points (N, k) of ``symbols``, NaN where it is not real;
    None where numpy cannot evaluate it (a function it has not: the compile check names it later)."""
    try:
        f = sp.lambdify(symbols, expr, "numpy")
        with np.errstate(all="ignore"):
            v = np.asarray(f(*points.T), dtype=complex) * np.ones(len(points))
    except Exception:
        return None
    return np.where(np.abs(v.imag) <= 1e-12 * (1 + np.abs(v.real)), v.real, np.nan)


def _is_angle(equations, joint, joints, pose, limits, samples: np.ndarray) -> bool:
    """Whether the equations that involve ``joint`` take it inside sines and cosines and do not
    change when it turns by 2 pi (at the seeded poses ``samples``, joints drawn in their limits):
    an angle, whose values a turn apart are one configuration."""
    eqs = [e for e in equations if joint in e.free_symbols]
    if not any(joint in a.free_symbols for e in eqs for a in e.atoms(sp.sin, sp.cos)):
        return False
    rng = np.random.default_rng(1)
    q = np.array([rng.uniform(lo, hi, len(samples)) for lo, hi in limits]).T
    turned = q.copy()
    turned[:, joints.index(joint)] += 2 * math.pi
    symbols = (*joints, *pose)
    for e in eqs:
        a = _values(e, symbols, np.concatenate([q, samples], axis=1))
        b = _values(e, symbols, np.concatenate([turned, samples], axis=1))
        if a is None or b is None or not np.allclose(a, b, rtol=1e-9, atol=1e-9, equal_nan=True):
            return False
    return True


def check_angles_within_limits(name, equations, pose, joints, limits, box, periodic, ikm) -> None:
    """Refuse a declared IKM branch of an angle with stops (limits within a turn) that gives, at a
    seeded pose, a value outside the limits where the same angle a turn away lies within them:
    the analysis takes g literally and would put that pose outside W for its mode."""
    legs = [b if isinstance(b, tuple) else (b,) for b in ikm]
    samples = None
    for k, joint in enumerate(joints):
        lo, hi = limits[k]
        if joint in periodic or hi - lo > 2 * math.pi * (1 + 1e-12):
            continue
        if samples is None:
            samples = _pose_samples(pose, box, periodic)
        if not _is_angle(equations, joint, joints, pose, limits, samples[:256]):
            continue
        for b, branch in enumerate(legs[k]):
            x = _values(branch, pose, samples)
            if x is None:
                continue
            within = lambda a: (a >= lo) & (a <= hi)   # (NaN, not real: never within)
            bad = np.flatnonzero(~within(x) & (within(x + 2 * math.pi) | within(x - 2 * math.pi)))
            if len(bad):
                i = bad[0]
                same = x[i] + 2 * math.pi if within(x[i] + 2 * math.pi) else x[i] - 2 * math.pi
                where = ", ".join(f"{s.name}={c:.4g}" for s, c in zip(pose, samples[i]))
                label = f"ikm[{k}][{b}]" if len(legs[k]) > 1 else f"ikm[{k}]"
                raise RobotError(f"robot {name!r}: {label} gives {joint.name} = {x[i]:.6g} at ({where}), outside its "
                                 f"limits {lo:g}..{hi:g}, where the same angle, {same:.6g}, lies within them "
                                 f"({len(bad)} of {len(samples)} seeded poses): the analysis would put such poses "
                                 f"outside W. Write the branch within the limits (m + atan2(sin(g - m), cos(g - m)) "
                                 f"about their middle m), or make {joint.name} periodic if it has no stops")


def leg_branches(equation: sp.Expr, joint: sp.Symbol, middle: float = 0.0) -> list[sp.Expr] | None:
    """The closed-form solutions for ``joint`` of ``equation`` = 0, where it is linear in the
    joint, quadratic with a constant leading coefficient (a slider: the two roots), or
    a cos q + b sin q + c (a revolute joint): there, with D = sqrt(a^2 + b^2 - c^2) (real where
    the leg reaches), q = atan2(-c b -+ a D, -c a +- b D), the form a user writes (g's domain
    edge is D's radicand; `analyser.numerics.pose_boxes.domain_edges`), within the turn
    centred on ``middle`` (m + the same with a, b rotated by m: its cut lies at m + pi). None
    for another form (sympy's general ``solve`` is not tried: on the 3-RRR's equations it ran
    for minutes)."""
    e = sp.expand(equation, trig=True)   # (cos(q + phi): cos q cos phi - sin q sin phi)
    if not e.has(sp.sin(joint), sp.cos(joint)):
        try:
            poly = sp.Poly(e, joint)
        except sp.PolynomialError:
            return None
        if poly.degree() == 1:
            c1, c0 = poly.all_coeffs()
            return [-c0 / c1]
        if poly.degree() == 2:
            a, b, c = poly.all_coeffs()
            if not (a.is_number and a != 0):
                return None   # (where a vanishes or changes sign, the roots' labels swap)
            root = sp.sqrt(b**2 - 4 * a * c)
            return [(-b - root) / (2 * a), (-b + root) / (2 * a)]
        return None
    C, S = sp.Dummy("C"), sp.Dummy("S")
    e = sp.expand(e.subs(sp.sin(joint)**2, 1 - sp.cos(joint)**2))   # |leg|^2: the squares cancel
    linear = e.subs({sp.cos(joint): C, sp.sin(joint): S})
    if linear.has(joint):
        return None   # (the joint also outside cos q and sin q, or their multiples)
    try:
        poly = sp.Poly(linear, C, S)
    except sp.PolynomialError:
        return None
    if poly.total_degree() != 1:
        return None
    a, b = poly.coeff_monomial(C), poly.coeff_monomial(S)
    c = poly.coeff_monomial(1)
    shift = sp.S.Zero
    if middle:   # q = m + p: a cos q + b sin q = a' cos p + b' sin p
        shift = sp.Float(middle)
        a, b = a * math.cos(middle) + b * math.sin(middle), b * math.cos(middle) - a * math.sin(middle)
    D = sp.sqrt(a**2 + b**2 - c**2)
    return [shift + sp.atan2(-c * b - a * D, -c * a + b * D), shift + sp.atan2(-c * b + a * D, -c * a - b * D)]


def solved_ikm(equations, pose, joints, limits, box, periodic) -> tuple | None:
    """The IKM solved from F where each equation involves one joint (`leg_branches`): per
    joint, every branch that is real and within the joint's limits (a periodic joint's value
    taken modulo its period, an angle with stops within one turn about its limits' middle) at one
    of ``IKM_SAMPLES`` seeded poses of the pose box at least,
    so that each working mode is one (a square root's + and - branches within a slider's
    stroke: two). n expressions where each joint keeps one branch, n tuples of branches
    otherwise, as `Robot`'s ``ikm``; None where F is not of that form or a joint keeps no
    branch (g unknown: what needs it says so)."""
    used = [e.free_symbols & set(joints) for e in equations]
    if any(len(u) != 1 for u in used) or len({next(iter(u)) for u in used}) != len(joints):
        return None
    samples = _pose_samples(pose, box, periodic)
    legs = {}
    for e, u in zip(equations, used):
        joint = next(iter(u))
        k = joints.index(joint)
        lo, hi = limits[k]
        kept = []
        angle = joint not in periodic and sp.expand(e, trig=True).has(sp.sin(joint), sp.cos(joint))
        if angle and hi - lo > 2 * math.pi * (1 + 1e-12):
            return None   # (an angle with stops wider than a turn: two joint values, g no function)
        solutions = leg_branches(e, joint, (lo + hi) / 2 if angle else 0.0)
        if solutions is None:
            return None   # (no closed form here: g unknown, as without the solving)
        for branch in solutions:
            if branch.free_symbols - set(pose):
                continue
            value = _values(branch, pose, samples)
            if value is None:
                continue
            if joint in periodic:
                value = lo + np.mod(value - lo, periodic[joint])
            if np.any((value >= lo) & (value <= hi)):   # (NaN, not real: never within)
                kept.append(branch)
        if not kept:
            return None
        legs[k] = tuple(kept)
    branches = tuple(legs[k] for k in range(len(joints)))
    return tuple(b[0] for b in branches) if all(len(b) == 1 for b in branches) else branches
