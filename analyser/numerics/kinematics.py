"""Compiled kinematics of a robot: g (IKM), F, A = dF/dX, B = dF/dq, det A, det B (paper, section 2.3).

`compile_robot(robot)` builds each function once with casadi from the symbolic equations,
generates C, compiles it (cached on disk, keyed by the robot and the code generator) and
returns a `Kinematics` whose methods evaluate on whole numpy arrays:

>>> from analyser import load_robot, compile_robot
>>> kin = compile_robot(load_robot("rpr3"))
>>> kin.det_A(X).shape           # X an (N, 3) array of poses      -> (N,)
>>> kin.A(q, X).shape            # q, X (N, 3) arrays               -> (N, 3, 3)
"""

from __future__ import annotations

import sys
from functools import cached_property

import numpy as np

from ..model.errors import InputError
from ..model.robot import Robot
from ..model.symbolic import SymbolicModel
from . import casadi_functions, ccompile, codegen, enclosure, expression_facts, homotopy, interval, interval_c, \
    lifting, monodromy, pose_boxes, regularity, tolerances, tracker, tracker_c, tracker_vm, translate
from .codegen import BatchFunction, build_library
from .conditioning import condition_numbers
from .enclosure import IntervalFunction
from .homotopy import DEFAULT_START_SEED, Homotopy
from .regularity import lifted_det_sign
from .tolerances import IKM_MATCH, RESIDUAL

__all__ = ["Kinematics", "compile_robot", "as_points", "wrap_pose"]


def generator_version() -> str:
    """Changes whenever the code that writes compiled functions changes (a cache key part)."""
    return ccompile.code_version(casadi_functions, codegen, translate, interval, interval_c, enclosure,
                                 expression_facts, pose_boxes, regularity, homotopy, lifting, monodromy, tolerances,
                                 tracker, tracker_c, tracker_vm, sys.modules[__name__])


def as_points(value, n: int, what: str) -> tuple[np.ndarray, bool]:
    """An (N, n) float array from one point (n,) or many (N, n); and whether one point was given.

    Raises InputError naming ``what`` for a wrong shape or a value that is not finite.
    """
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be numbers, got {value!r}") from None
    single = a.ndim == 1
    if single:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != n:
        raise InputError(f"{what} must have {n} values per point (shape ({n},) or (N, {n})), "
                         f"got shape {np.shape(value)}")
    if not np.isfinite(a.sum()):  # fast path; the row-wise check only on failure
        bad = ~np.isfinite(a).all(axis=1)
        if not bad.any():
            return a, single

        raise InputError(f"{what} holds NaN or infinite values (row {int(np.argmax(bad))}: {a[bad][0].tolist()})")
    return a, single


def wrap_pose(robot: Robot, X: np.ndarray) -> np.ndarray:
    """Poses with each periodic coordinate wrapped into [-T/2, T/2)."""
    X = np.array(X, dtype=float, copy=True)
    for i, period in enumerate(robot.periods):
        if period is not None:
            X[..., i] = (X[..., i] + period / 2) % period - period / 2
    return X


class Kinematics:
    """The compiled functions of one robot, each evaluated on (N, n) arrays in one call.

    Attributes
    ----------
    robot : the Robot it was built from.
    symbolic : its `SymbolicModel` (g, det A, det B as expressions of the pose), built once.
    compiled : True when the functions run as compiled C, False on casadi's virtual machine.
    """

    def __init__(self, robot: Robot):
        self.robot = robot
        self.symbolic = SymbolicModel(robot)
        version = generator_version()
        self.key = f"{robot.fingerprint()}-{version}"
        # the interval functions over pose boxes are keyed by the generator's version and their
        # own expressions (`IntervalFunction`): the working modes share those that are the same
        # (F of (X, q), an edge's g where the branches that differ meet, the radicands)
        self.version = version
        # what depends on F alone (the compiled F, A, B, ..., the DKM's start system) is shared by
        # the working modes of a robot
        self.equations_key = f"{robot.fingerprint(with_ikm=False)}-{version}"
        self._homotopies: dict[int, Homotopy] = {}
        functions = casadi_functions.equation_functions(robot)
        ikm_functions = casadi_functions.ikm_functions(robot, self.symbolic.g)
        name = robot.name.replace('-', '_')
        lib = build_library(functions, f"kin_{name}", key=self.equations_key)
        self._f = {f.name(): BatchFunction(f, lib) for f in functions}
        self.compiled = lib is not None
        if ikm_functions:
            lib_g = build_library(ikm_functions, f"ikm_{name}", key=self.key)
            self._f.update({f.name(): BatchFunction(f, lib_g) for f in ikm_functions})
            self.compiled &= lib_g is not None

    def __repr__(self) -> str:
        return f"Kinematics({self.robot.name!r}, {'compiled C' if self.compiled else 'casadi VM'})"

    # --- evaluation -------------------------------------------------------------------
    def _call(self, name: str, *args, shape=None):
        n = self.robot.n
        pts = []
        single = True
        for arg, what in zip(args, ("q", "X") if len(args) == 2 else ("X",)):
            a, s = as_points(arg, n, what)
            pts.append(a)
            single &= s
        if len(pts) == 2 and len(pts[0]) != len(pts[1]) and 1 not in (len(pts[0]), len(pts[1])):
            raise InputError(f"q has {len(pts[0])} points and X has {len(pts[1])}")
        out = self._f[name](*pts)[0]
        if shape is not None:
            out = out.reshape(len(out), *shape)
        return out[0] if single else out

    def F(self, q, X) -> np.ndarray:
        """F(q, X), (N, n): zero at every assembly."""
        return self._call("F", q, X)

    def A(self, q, X) -> np.ndarray:
        """A = dF/dX, (N, n, n)."""
        return self._call("A", q, X, shape=(self.robot.n, self.robot.n))

    def B(self, q, X) -> np.ndarray:
        """B = dF/dq, (N, n, n)."""
        return self._call("B", q, X, shape=(self.robot.n, self.robot.n))

    def det_A(self, q, X=None) -> np.ndarray:
        """det A (N,); zero on the type-2 singular set. With one argument, q = g(X)."""
        q, X = self._joints_for(q, X)
        return self._call("det_A", q, X)[..., 0]

    def det_B(self, q, X=None) -> np.ndarray:
        """det B (N,); zero on the type-1 singular set. With one argument, q = g(X)."""
        q, X = self._joints_for(q, X)
        return self._call("det_B", q, X)[..., 0]

    def _joints_for(self, q, X):
        return (self.g(q), q) if X is None else (q, X)

    def g(self, X) -> np.ndarray:
        """The IKM q = g(X), (N, n): the robot's explicit ikm (or one solved from F in closed form),
        else Newton on F(., X) = 0 in q from the centre of the joint box (one IKM solution,
        the paper's hypothesis), stopped once every row solves F to RESIDUAL relative to the
        equations' magnitude; a row that does not within 50 steps is NaN."""
        if "g" in self._f:
            return self.wrap_joints(self._call("g", X))
        Xa, single = as_points(X, self.robot.n, "X")
        q = np.tile([(lo + hi) / 2 for lo, hi in self.robot.joint_limits], (len(Xa), 1))
        converged = np.zeros(len(Xa), dtype=bool)
        for _ in range(50):
            q = self._f["newton_q"](q, Xa)[0]
            converged = self.relative_residual(q, Xa) <= RESIDUAL
            if converged.all():
                break
        q[~converged] = np.nan
        return q[0] if single else q

    def wrap_joints(self, q: np.ndarray) -> np.ndarray:
        """q with each periodic joint taken modulo its period into its window [low, low + T)."""
        if not any(p is not None for p in self.robot.joint_periods):
            return q
        q = np.array(q, dtype=float, copy=True)
        for i, period in enumerate(self.robot.joint_periods):
            if period is not None:
                low = self.robot.joint_limits[i][0]
                q[..., i] = low + (q[..., i] - low) % period
        return q

    def joint_difference(self, q: np.ndarray, q0: np.ndarray) -> np.ndarray:
        """q - q0 (N, n), a periodic joint's difference wrapped into [-T/2, T/2)."""
        d = np.asarray(q, dtype=float) - q0
        for i, period in enumerate(self.robot.joint_periods):
            if period is not None:
                d[..., i] = (d[..., i] + period / 2) % period - period / 2
        return d

    def in_mode(self, q: np.ndarray, X: np.ndarray) -> np.ndarray:
        """(M,) bool: each pose X reproduces its joint vector q by this robot's IKM, g(X) = q to
        IKM_MATCH (its working mode's branches; NaN where a branch is not real: False). Without
        an explicit IKM every pose does."""
        if "g" not in self._f or len(X) == 0:
            return np.ones(len(X), dtype=bool)
        with np.errstate(invalid="ignore"):
            d = np.abs(self.joint_difference(self._f["g"](X)[0], q))
        return np.all(d <= IKM_MATCH * self._joint_span, axis=1)

    def modes_of(self, q, X) -> np.ndarray:
        """(M, n_modes) bool: the working modes of ``robot.modes`` whose branches reproduce q at
        X (a pose where two branches meet, a leg stretched, belongs to both)."""
        Xa, _ = as_points(X, self.robot.n, "X")
        qa, _ = as_points(q, self.robot.n, "q")
        modes = self.robot.modes
        if "g_branches" not in self._f:
            return self.in_mode(qa, Xa)[:, None]
        values = self._f["g_branches"](Xa)[0]
        offsets = np.cumsum([0] + [len(b) for b in self.robot.branches])
        ok = np.ones((len(Xa), len(modes)), dtype=bool)
        with np.errstate(invalid="ignore"):
            for i in range(self.robot.n):
                vals = values[:, offsets[i]:offsets[i + 1]]
                d = vals - qa[:, i:i + 1]
                period = self.robot.joint_periods[i]
                if period is not None:
                    d = (d + period / 2) % period - period / 2
                hit = np.abs(d) <= IKM_MATCH * self._joint_span[i]          # (M, branches of joint i)
                ok &= hit[:, [m[i] for m in modes]]
        return ok

    @property
    def stops(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) (n,) each the joints' limits, -inf and inf for a periodic joint (no stop: every
        value is within its window modulo the period), what g(X) is tested against."""
        lo, hi = np.array(self.robot.joint_limits, dtype=float).T
        free = np.array([p is not None for p in self.robot.joint_periods])
        return np.where(free, -np.inf, lo), np.where(free, np.inf, hi)

    @property
    def _joint_span(self) -> np.ndarray:
        return np.array([hi - lo for lo, hi in self.robot.joint_limits])

    def g_jacobian(self, X) -> np.ndarray:
        """dg/dX, (N, n, n); needs an explicit or solvable IKM."""
        if "g_jacobian" not in self._f:
            raise InputError(f"robot {self.robot.name!r} has no explicit IKM g(X) (give ikm=... in its file)")
        return self._call("g_jacobian", X, shape=(self.robot.n, self.robot.n))

    def F_magnitude(self, q, X) -> np.ndarray:
        """(N, n) the magnitude of each equation at (q, X): its value with every sum taken as a
        sum of absolute values, what a residual |F_i| is relative to."""
        return self._call("F_magnitude", q, X)

    def X_scale(self, q, X) -> np.ndarray:
        """(N, n) the length scale of each pose axis at (q, X), min_i |F_i|~ / |dF_i/dX_j|~: what a
        difference of poses is relative to (`analyser.numerics.tolerances`)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self._call("X_scale", q, X)

    def polish(self, q: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, ...]:
        """Two Newton steps on F(q, .) = 0 from X (N, n), and at the poses reached: their relative
        residuals (N,), length scales (N, n), A (N, n, n), the equations' magnitudes (N, n) and
        the residuals max |F_i| (N,)."""
        n = self.robot.n
        with np.errstate(divide="ignore", invalid="ignore"):
            X2, F, mag, L, A = self._f["polish"](q, X)
            F = np.abs(F)
            rel = np.max(F / mag, axis=1, initial=0.0)
        residual = np.max(F, axis=1, initial=0.0)
        return X2, np.where(np.isfinite(rel), rel, np.inf), L, A.reshape(len(X2), n, n), mag, residual

    def relative_residual(self, q, X) -> np.ndarray:
        """(N,) max_i |F_i(q, X)| / |F_i|~, NaN and infinite values as inf."""
        F = np.abs(self._call("F", q, X))
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.max(F / self._call("F_magnitude", q, X), axis=-1, initial=0.0)
        return np.where(np.isfinite(r), r, np.inf)

    def condition(self, q, X, A: np.ndarray | None = None, magnitude: np.ndarray | None = None,
                  scale: np.ndarray | None = None) -> np.ndarray:
        """(N,) the condition number of A with its rows divided by the equations' magnitudes and
        its columns multiplied by the pose axes' length scales: a number without units, the
        same for F and for F written in other units or forms (squared or unsquared lengths).
        A, the magnitudes and the scales at (q, X) may be given when already computed."""
        qa, _ = as_points(q, self.robot.n, "q")
        Xa, _ = as_points(X, self.robot.n, "X")
        if len(Xa) == 0:
            return np.empty(0)
        A = self.A(qa, Xa).reshape(len(Xa), self.robot.n, self.robot.n) if A is None else A
        magnitude = self.F_magnitude(qa, Xa) if magnitude is None else magnitude
        scale = self.X_scale(qa, Xa) if scale is None else scale
        with np.errstate(divide="ignore", invalid="ignore"):
            scaled = A / magnitude[:, :, None] * scale[:, None, :]
        return condition_numbers(scaled)

    def newton_X(self, q: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One Newton step on F(q, .) = 0 from X: (X_next, F(q, X)), arrays (N, n)."""
        return tuple(self._f["newton_X"](q, X))

    def corrector(self, q0: np.ndarray, q1: np.ndarray, X: np.ndarray):
        """Continuation of solutions X (N, n) of F(q0, .) = 0 to q1 in one compiled call (one
        predictor-corrector step), no input checks. Returns (X at q1, bad: <= 1 where every step
        converged, det A at (q0, X), det A at (q1, X at q1))."""
        Xn, bad, d0, d1 = self._f["corrector"](q0, q1, X)
        return Xn, bad[:, 0], d0[:, 0], d1[:, 0]

    def within_limits(self, q, margin: float = 0.0) -> np.ndarray:
        """(N,) bool: each joint vector lies in the joint box shrunk by ``margin``."""
        qa, single = as_points(q, self.robot.n, "q")
        free = np.array([p is not None for p in self.robot.joint_periods])   # no stops: always within
        lo = np.array([l for l, _ in self.robot.joint_limits]) + margin
        hi = np.array([h for _, h in self.robot.joint_limits]) - margin
        ok = (((qa >= lo) & (qa <= hi)) | free).all(axis=1)
        return ok[0] if single else ok

    # --- what is built once per robot, on first use ---------------------------------------
    def start_system(self, seed: int = DEFAULT_START_SEED) -> Homotopy:
        """The homotopy of the direct kinematics and its start solutions for ``seed`` (cached on disk)."""
        if seed not in self._homotopies:   # one per F and seed in a process: the modes share it
            key = (self.equations_key, seed, self.compiled)   # compiled or on casadi's VM, as the kinematics
            if key not in _HOMOTOPIES:
                _HOMOTOPIES[key] = Homotopy(self.robot, self.symbolic, seed=seed, key=self.equations_key)
            self._homotopies[seed] = _HOMOTOPIES[key]
        return self._homotopies[seed]

    @property
    def dkm(self) -> Homotopy:
        """The direct-kinematics homotopy with the default start-system seed."""
        return self.start_system()

    # --- interval enclosures over pose boxes (`analyser.numerics.pose_boxes`), built once -----
    conditions = cached_property(pose_boxes.conditions)
    edges = cached_property(pose_boxes.domain_edges)
    sign_test = cached_property(pose_boxes.sign_test)
    singular_enclosure = cached_property(pose_boxes.singular_enclosure)   # what the pieces of S are cut with
    lifted_a = cached_property(pose_boxes.lifted_a)                       # A of (X, q), for it
    lifted_f = cached_property(pose_boxes.lifted_f)                       # F of (X, q): pieces in (X, q)
    g_real = cached_property(pose_boxes.g_real)                           # g and where it is real

    def lifted_det_sign(self, lo, hi, q_lo, q_hi) -> np.ndarray:
        """The sign of det A(X, q) over boxes of (X, q) (`analyser.numerics.regularity.lifted_det_sign`)."""
        return lifted_det_sign(self.lifted_a, self.robot.n, lo, hi, q_lo, q_hi)

    def enclosure(self, centred: bool) -> IntervalFunction:
        """Sound enclosures over pose boxes of (g_1..g_n, det A, det B, conditions), with q = g(X)
        (`analyser.numerics.pose_boxes.enclosure`)."""
        name = "_enclosure_centred" if centred else "_enclosure_natural"
        if name not in self.__dict__:
            self.__dict__[name] = pose_boxes.enclosure(self, centred)
        return self.__dict__[name]

    def g_jacobian_enclosure(self) -> "pose_boxes.RootedJacobian":
        """Sound enclosures over pose boxes of dg/dX (n^2 outputs, row-major), natural interval form
        with g's square roots from their radicands' centred form (`pose_boxes.RootedJacobian`)."""
        if "_g_jacobian" not in self.__dict__:
            self.__dict__["_g_jacobian"] = pose_boxes.g_jacobian_enclosure(self)
        return self.__dict__["_g_jacobian"]


_COMPILED: dict[str, Kinematics] = {}
_HOMOTOPIES: dict[tuple[str, int, bool], Homotopy] = {}


def compile_robot(robot: Robot) -> Kinematics:
    """The compiled kinematics of ``robot``; built once per robot and process, cached on disk."""
    key = robot.fingerprint()
    if key not in _COMPILED:
        _COMPILED[key] = Kinematics(robot)
    return _COMPILED[key]
