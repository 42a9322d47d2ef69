"""The symbolic declaration of a parallel manipulator: the value every analysis starts from.

A `Robot` holds the paper's kinematic equations F(q, X) = 0 (equation 4) between the pose
X (the platform's configuration, in the operational space) and the actuated joints q, with
the joint limits that bound Q (equation 8), a box for the non-periodic pose axes and the
period of the periodic ones (platform angles: the passive joints are unlimited). It holds no
numerics; `analyser.kinematics.compile_robot` turns it into compiled functions.

Examples
--------
>>> import sympy as sp
>>> x, y, r1, r2 = sp.symbols("x y rho1 rho2")
>>> robot = Robot(name="two-legs", pose=(x, y), joints=(r1, r2),
...               equations=(x**2 + y**2 - r1**2, (x - 10)**2 + y**2 - r2**2),
...               joint_limits=((2, 12), (2, 12)), pose_box={x: (-12, 22), y: (-12, 12)})
>>> robot.n
2
"""

from __future__ import annotations

import hashlib
import itertools
import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Mapping

import sympy as sp

from .errors import RobotError
from .ikm import check_angles_within_limits, solved_ikm

__all__ = ["Robot"]


def _symbols(value, what: str, name: str) -> tuple[sp.Symbol, ...]:
    items = tuple(value) if isinstance(value, (list, tuple)) else None
    if not items:
        raise RobotError(f"robot {name!r}: {what} must be a non-empty sequence of sympy symbols")
    for s in items:
        if not isinstance(s, sp.Symbol):
            raise RobotError(f"robot {name!r}: {what} must be sympy symbols, got {s!r}")
    return items


def _expressions(value, what: str, name: str) -> tuple[sp.Expr, ...]:
    if not isinstance(value, (list, tuple)):
        raise RobotError(f"robot {name!r}: {what} must be a sequence of sympy expressions")
    out = []
    for i, e in enumerate(value):
        try:
            e = sp.sympify(e)
        except (sp.SympifyError, TypeError) as exc:
            raise RobotError(f"robot {name!r}: {what}[{i}] is not an expression: {exc}") from None
        if not isinstance(e, sp.Expr):
            raise RobotError(f"robot {name!r}: {what}[{i}] is not an expression: {e!r}")
        out.append(e)
    return tuple(out)


def _interval(pair, what: str, name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in pair)
    except (TypeError, ValueError):
        raise RobotError(f"robot {name!r}: {what} must be a pair (low, high) of numbers, got {pair!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise RobotError(f"robot {name!r}: {what} = ({lo}, {hi}) is not finite")
    if not lo < hi:
        raise RobotError(f"robot {name!r}: {what} = ({lo}, {hi}) is out of order (low must be < high)")
    return lo, hi


@dataclass(frozen=True)
class Robot:
    """A parallel manipulator declared symbolically, validated on construction.

    Parameters
    ----------
    name : str
    pose : sequence of n sympy symbols, the pose X.
    joints : sequence of n sympy symbols, the actuated joints q.
    equations : sequence of n sympy expressions F_i(q, X), each zero at every assembly.
    joint_limits : n pairs (low, high), the box bounding Q; None for a periodic joint without
        stops (it then spans one period centred on 0).
    pose_box : mapping from each non-periodic pose symbol to (low, high).
    periodic : mapping from each periodic pose symbol or joint to its period (e.g. 2*pi): a
        platform angle, or a revolute actuator whose values are taken modulo the period.
    ikm : optional inverse kinematic model q = g(X): n expressions (one working mode), or per
        joint the sequence of its branches, e.g. ((g1_plus, g1_minus), ...): a working mode
        is a choice of one branch per joint (Chablat and Wenger, 1998). A branch may be real
        on part of the pose box only (a square root of a negative number: the leg cannot
        reach), where the pose is outside W for that mode. Omitted where each equation
        involves one joint in closed form, it is solved from F (`analyser.model.ikm`): every
        branch that lands within the joint's limits at one of 4096 seeded poses, so every
        working mode. A declared branch of an angle with stops must give values within them
        where the same angle does (`analyser.model.ikm.check_angles_within_limits`).
    mode : the working mode this Robot stands for (an index into ``modes``), 0 by default.
    description : free text, shown by `analyser robots`.
    drawing : optional, how to draw the manipulator: {"base": points, "platform": points,
        "legs": (base index, platform index) pairs, "platform_edges": (i, j) pairs}, points
        being 2-D or 3-D tuples of numbers (base) or expressions of the pose (platform).

    Raises
    ------
    RobotError
        With a message naming the robot and the problem.
    """

    name: str
    pose: tuple[sp.Symbol, ...]
    joints: tuple[sp.Symbol, ...]
    equations: tuple[sp.Expr, ...]
    joint_limits: tuple[tuple[float, float], ...]
    pose_box: Mapping[sp.Symbol, tuple[float, float]]
    periodic: Mapping[sp.Symbol, float] = field(default_factory=dict)
    ikm: tuple | None = None
    description: str = ""
    drawing: Mapping | None = None
    mode: int = 0

    def __post_init__(self):
        name = self.name
        if not isinstance(name, str) or not name:
            raise RobotError(f"robot name must be a non-empty string, got {name!r}")
        pose = _symbols(self.pose, "pose", name)
        joints = _symbols(self.joints, "joints", name)
        n = len(pose)
        if len(joints) != n:
            raise RobotError(f"robot {name!r}: {len(joints)} joints for {n} pose symbols "
                             "(only non-redundant manipulators, m = n)")
        seen = {}
        for s in pose + joints:
            if s.name in seen:
                raise RobotError(f"robot {name!r}: symbol {s.name!r} is declared twice")
            seen[s.name] = s
        equations = _expressions(self.equations, "equations", name)
        if len(equations) != n:
            raise RobotError(f"robot {name!r}: {len(equations)} equations for {n} pose symbols")
        known = set(pose) | set(joints)
        for i, e in enumerate(equations):
            unknown = e.free_symbols - known
            if unknown:
                raise RobotError(f"robot {name!r}: equations[{i}] uses unknown symbols "
                                 f"{sorted(s.name for s in unknown)}")
            if not e.free_symbols & set(joints):
                raise RobotError(f"robot {name!r}: equations[{i}] = {e} does not involve the joints")
        periodic = self._periodic(pose, joints, name)
        if not isinstance(self.joint_limits, (list, tuple)) or len(self.joint_limits) != n:
            raise RobotError(f"robot {name!r}: joint_limits must hold {n} pairs (low, high)")
        unbounded = [p is None or (isinstance(p, (list, tuple)) and len(p) == 2 and p[0] is None and p[1] is None)
                     for p in self.joint_limits]             # None or (None, None): no stops
        for i, (j, u) in enumerate(zip(joints, unbounded)):
            if u and j not in periodic:
                raise RobotError(f"robot {name!r}: joint_limits[{i}] ({j.name}) has no limits, but {j.name} is not "
                                 f"in periodic: a joint without stops needs its period (periodic={{{j.name}: "
                                 "2 * math.pi}), a joint with stops its limits (low, high)")
        limits = tuple((-periodic[j] / 2, periodic[j] / 2) if u
                       else _interval(p, f"joint_limits[{i}] ({j.name})", name)
                       for i, (j, p, u) in enumerate(zip(joints, self.joint_limits, unbounded)))
        for j, (lo, hi) in zip(joints, limits):
            if j in periodic and abs(hi - lo - periodic[j]) > 1e-9 * periodic[j]:
                raise RobotError(f"robot {name!r}: the limits of the periodic joint {j.name} span {hi - lo:g}, "
                                 f"not its period {periodic[j]:g} (a joint with stops is not periodic: give its "
                                 "limits and leave it out of periodic)")
        box = self._box(pose, periodic, name)
        if self.ikm is not None:
            ikm = self._ikm(pose, name)
            check_angles_within_limits(name, equations, pose, joints, limits, box, periodic, ikm)
        else:
            ikm = solved_ikm(equations, pose, joints, limits, box, periodic)
        n_modes = math.prod(len(b) for b in ikm) if isinstance(ikm, tuple) and isinstance(ikm[0], tuple) else 1
        if not (isinstance(self.mode, int) and 0 <= self.mode < n_modes):
            raise RobotError(f"robot {name!r}: mode {self.mode!r} is not one of its {n_modes} working modes "
                             f"(0..{n_modes - 1})")
        drawing = self._drawing(pose, name) if self.drawing is not None else None
        object.__setattr__(self, "drawing", drawing)
        for attr, value in [("pose", pose), ("joints", joints), ("equations", equations),
                            ("joint_limits", limits), ("pose_box", MappingProxyType(box)),
                            ("periodic", MappingProxyType(periodic)), ("ikm", ikm)]:
            object.__setattr__(self, attr, value)

    def _ikm(self, pose, name) -> tuple:
        """The declared IKM: n expressions, or (when any joint has several) n tuples of branches."""
        n = len(pose)
        if not isinstance(self.ikm, (list, tuple)) or len(self.ikm) != n:
            got = len(self.ikm) if isinstance(self.ikm, (list, tuple)) else self.ikm
            raise RobotError(f"robot {name!r}: ikm must hold one expression or one sequence of branches per "
                             f"joint ({n}), got {got!r}")
        legs = [_expressions(tuple(b) if isinstance(b, (list, tuple)) else (b,), f"ikm[{i}]", name)
                for i, b in enumerate(self.ikm)]
        for i, branches in enumerate(legs):
            if not branches:
                raise RobotError(f"robot {name!r}: ikm[{i}] has no branch")
            for e in branches:
                if e.free_symbols - set(pose):
                    raise RobotError(f"robot {name!r}: ikm[{i}] uses symbols that are not pose symbols: "
                                     f"{sorted(s.name for s in e.free_symbols - set(pose))}")
            for a in range(len(branches)):
                for b in range(a + 1, len(branches)):
                    if branches[a] == branches[b] or sp.expand(branches[a] - branches[b]) == 0:
                        raise RobotError(f"robot {name!r}: ikm[{i}]'s branches {a + 1} and {b + 1} are the same "
                                         f"expression ({branches[a]}): each branch is a working mode of the leg, "
                                         "the two solutions of its equation for the joint")
        if all(len(b) == 1 and not isinstance(d, (list, tuple)) for b, d in zip(legs, self.ikm)):
            return tuple(b[0] for b in legs)
        return tuple(legs)

    def _drawing(self, pose, name) -> MappingProxyType:
        d = self.drawing
        if not isinstance(d, Mapping) or not {"base", "platform"} <= set(d):
            raise RobotError(f"robot {name!r}: drawing must be a mapping with 'base' and 'platform' points")
        base = tuple(tuple(float(v) for v in p) for p in d["base"])
        platform = tuple(tuple(sp.sympify(v) for v in p) for p in d["platform"])
        dims = {len(p) for p in base + platform}
        if not dims <= {2, 3} or len(dims) != 1:
            raise RobotError(f"robot {name!r}: drawing points must all be 2-D or all 3-D")
        for p in platform:
            for v in p:
                if v.free_symbols - set(pose):
                    raise RobotError(f"robot {name!r}: a platform drawing point uses symbols that are not pose "
                                     f"symbols: {sorted(s.name for s in v.free_symbols - set(pose))}")
        legs = tuple((int(a), int(b)) for a, b in d.get("legs", ()))
        edges = tuple((int(a), int(b)) for a, b in d.get("platform_edges", ()))
        if any(not (0 <= a < len(base) and 0 <= b < len(platform)) for a, b in legs):
            raise RobotError(f"robot {name!r}: a drawing leg names a base or platform point that does not exist")
        if any(not (0 <= a < len(platform) and 0 <= b < len(platform)) for a, b in edges):
            raise RobotError(f"robot {name!r}: a platform edge names a point that does not exist")
        return MappingProxyType({"base": base, "platform": platform, "legs": legs, "platform_edges": edges})

    def _periodic(self, pose, joints, name) -> dict:
        if not isinstance(self.periodic, Mapping):
            raise RobotError(f"robot {name!r}: periodic must be a mapping {{symbol: period}}")
        out = {}
        for s, period in self.periodic.items():
            if s not in pose and s not in joints:
                raise RobotError(f"robot {name!r}: periodic axis {s!r} is neither a pose symbol nor a joint")
            try:
                period = float(period)
            except (TypeError, ValueError):
                raise RobotError(f"robot {name!r}: the period of {s} must be a number, got {period!r}") from None
            if not (math.isfinite(period) and period > 0):
                raise RobotError(f"robot {name!r}: the period of {s} must be positive and finite, got {period}")
            out[s] = period
        return out

    def _box(self, pose, periodic, name) -> dict:
        if not isinstance(self.pose_box, Mapping):
            raise RobotError(f"robot {name!r}: pose_box must be a mapping {{symbol: (low, high)}}")
        for s in self.pose_box:
            if s not in pose:
                raise RobotError(f"robot {name!r}: pose_box names {s!r}, which is not a pose symbol")
            if s in periodic:
                raise RobotError(f"robot {name!r}: pose_box bounds {s}, which is periodic")
        box = {}
        periodic = {s: p for s, p in periodic.items() if s in pose}
        for s in pose:
            if s in periodic:
                continue
            if s not in self.pose_box:
                raise RobotError(f"robot {name!r}: pose_box has no bounds for the non-periodic axis {s}")
            box[s] = _interval(self.pose_box[s], f"pose_box[{s}]", name)
        return box

    @property
    def n(self) -> int:
        """The number of degrees of freedom (pose symbols = joints = equations)."""
        return len(self.pose)

    @property
    def pose_bounds(self) -> tuple[tuple[float, float], ...]:
        """One (low, high) per pose axis; a periodic axis spans one period centred on 0."""
        return tuple((-self.periodic[s] / 2, self.periodic[s] / 2) if s in self.periodic
                     else self.pose_box[s] for s in self.pose)

    @property
    def periods(self) -> tuple[float | None, ...]:
        """The period of each pose axis, None for a non-periodic one."""
        return tuple(self.periodic.get(s) for s in self.pose)

    @property
    def joint_periods(self) -> tuple[float | None, ...]:
        """The period of each joint, None for a joint with stops (not periodic)."""
        return tuple(self.periodic.get(s) for s in self.joints)

    # --- working modes -----------------------------------------------------------------------
    @property
    def branches(self) -> tuple[tuple[sp.Expr, ...], ...] | None:
        """The IKM's branches per joint (one each for a single working mode), or None."""
        if self.ikm is None:
            return None
        return tuple(b if isinstance(b, tuple) else (b,) for b in self.ikm)

    @property
    def modes(self) -> tuple[tuple[int, ...], ...]:
        """Every working mode, as the branch index of each joint (one mode without branches)."""
        b = self.branches
        return (tuple(0 for _ in self.joints),) if b is None else tuple(itertools.product(*(range(len(x)) for x in b)))

    @property
    def mode_ikm(self) -> tuple[sp.Expr, ...] | None:
        """The IKM q = g(X) of this robot's working mode: n expressions, or None."""
        b = self.branches
        return None if b is None else tuple(x[k] for x, k in zip(b, self.modes[self.mode]))

    def in_mode(self, mode: int) -> "Robot":
        """The same robot in working mode ``mode``."""
        return replace(self, mode=mode)

    @property
    def mode_name(self) -> str:
        """'mode k (branches b1 b2 ..)' where the robot has several working modes, else ''."""
        if len(self.modes) == 1:
            return ""
        return f"mode {self.mode} (branches {' '.join(str(k + 1) for k in self.modes[self.mode])})"

    def fingerprint(self, with_ikm: bool = True) -> str:
        """A hash of everything that defines the robot, the key of its caches; ``with_ikm=False``
        leaves out the IKM and the working mode (what F alone determines: the DKM)."""
        parts = [self.name, sp.srepr(self.pose), sp.srepr(self.joints), sp.srepr(self.equations),
                 repr(self.joint_limits), repr(sorted((s.name, v) for s, v in self.pose_box.items())),
                 repr(sorted((s.name, v) for s, v in self.periodic.items()))]
        if with_ikm:
            parts.append(sp.srepr(self.ikm) if self.ikm is not None else "no-ikm")
            if self.mode or len(self.modes) > 1:
                parts.append(f"mode {self.mode}")
        return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:20]

    def __repr__(self) -> str:
        mode = f", {self.mode_name}" if self.mode_name else ""
        return (f"Robot({self.name!r}, pose={[s.name for s in self.pose]}, "
                f"joints={[s.name for s in self.joints]}{mode})")
