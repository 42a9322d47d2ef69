"""Parameter homotopy for the direct kinematics: every complex solution of F(q, X) = 0, for many q at once.

The system. Each periodic pose angle becomes a pair (c, s) with c^2 + s^2 = 1 and each square
root an unknown w with w^2 = its radicand, so the m unknowns z satisfy a polynomial system
G(z; q) = 0 whose coefficients are analytic in q (`analyser.model.symbolic.polynomial_form`).

The family. G is embedded in H(z; q, e) = G(z; q) - [e; 0], parameters p = (q, e) in C^n x C^n.
Its solution variety is the graph of z -> e = G_1..n(z; q) over Xi x C^n (Xi: the circles and
square roots), irreducible when Xi is, so monodromy reaches every solution over a generic
parameter, and a random z* with e* = G(z*; q*) is a first solution for free.

The start system (`StartSystem`, once per robot and seed, cached on disk under a key made of
the robot, this code and how the start system is found):

1. monodromy at p* = (q*, e*), finished by the trace test (`analyser.numerics.monodromy`): the
   root count d, the number of solutions over a generic parameter, certified. No joint
   vector has more than d isolated solutions; the Bezout number and the mixed volume of G
   (`analyser.numerics.rootcount`) are reported beside it. Where joints enter through cos
   and sin (revolute actuators), the trace test runs on the family lifted to free pairs
   (C, S) (`analyser.numerics.lifting`), and its fibre is then moved onto the circle
   C^2 + S^2 = 1 at two random points: the paths that arrive are every isolated solution
   there, those that diverge solutions the circle lacks; both points must agree.
2. the d solutions moved to p0 = (q0, 0), q0 a random complex point near the joint box, and
   from there to a start point near each cell of a grid over the joint box (about CELLS
   cells; the centre of the cell plus a random imaginary part of about half its half-width). When
   they all arrive, distinct, the DKM tracks each joint vector from its cell's start along q
   alone: short paths (1.7 steps each for the 3-RPR, against 2.9 from one start near the box
   and 5 to 9 from p*). Else it tracks from p*.

Target solutions. For a real joint vector q, the paths from the start solutions along the
straight segment from the start parameters to (q, 0) end at every isolated solution of
G(z; q) = 0 (coefficient-parameter continuation, Morgan and Sommese 1989): the start is a
random complex point, so the segment misses the discriminant (a complex hypersurface, real
codimension two) with probability one. Paths that diverge end at infinity, solutions that
the target lacks. The tracker is `analyser.numerics.tracker`.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields, replace
from functools import cached_property

import numpy as np
import sympy as sp

from ..model.robot import Robot
from ..model.symbolic import SymbolicModel
from .cache import cache_dir, save_npz_atomic
from .lifting import lift_joints
from .monodromy import distinct, median_scale, monodromy, trace_test
from .rootcount import bezout_number, mixed_volume
from .tolerances import REAL, SAME_POINT
from .tracker import (CONSERVATIVE_TRACKER, DEFAULT_TRACKER, FAST_TRACKER, Fan, ParametricSystem,
                      TrackerOptions)

__all__ = ["Homotopy", "StartSystem", "TrackerOptions", "DEFAULT_TRACKER", "FAST_TRACKER",
           "CONSERVATIVE_TRACKER", "DEFAULT_START_SEED"]

HOMOTOPY_VERSION = "6"
LIFT_VERSION = "1"   # how a lifted start system is found (a cache key part of those robots only)
DEFAULT_START_SEED = 20260613  # the seed of the monodromy loops that find the start solutions
STABLE_LOOPS = 5     # monodromy loops in a row without a new solution before each trace test
CELLS = 27           # start points near the joint box: about this many cells (3 per axis for n = 3)
MAX_LOOPS = 200      # monodromy loops at most, over all rounds
ROUNDS = 6           # trace tests at most


@dataclass(frozen=True)
class StartSystem:
    """The start solutions of a robot's DKM homotopy, and how they were obtained.

    Attributes
    ----------
    q, e : (n,) complex, the start parameters (e = 0 when the solutions were moved to p0).
    solutions : (d, m) complex, every solution of H(z; q, e) = 0 there.
    root_count : d, the number of isolated solutions over a generic parameter.
    certified : the trace test passed: the solutions over p* were all of them.
    trace_residual : the trace test's residual (`analyser.numerics.monodromy.TraceTest`).
    witnesses : the trace curve's further points.
    seed : the seed of every random choice (p*, p0, the loops, the pencil).
    loops, paths : monodromy loops run (for the fibre and for the witnesses) and paths tracked.
    bezout, mixed_volume : bounds on the isolated solutions of any G(z; q) = 0 (None: not computed).
    moved : the solutions were moved from p* to p0 = (q0, 0).
    cells : cells per joint axis of the grid of start points (1: none, start at (q, e) alone).
    cell_q : (C, n) complex, the start point of each cell (C = cells^n), row-major over the axes.
    cell_solutions : (C, d, m) complex, the solutions there.
    reason : why the trace test did not pass, or "".
    lifted_root_count : the certified count over the lifted family (joints as free (cos, sin)
        pairs), of which root_count lie over the circle; None where no joint is lifted.
    """
    q: np.ndarray
    e: np.ndarray
    solutions: np.ndarray
    root_count: int
    certified: bool
    trace_residual: float
    witnesses: int
    seed: int
    loops: int
    paths: int
    bezout: int
    mixed_volume: int | None
    moved: bool
    cells: int = 1
    cell_q: np.ndarray | None = None
    cell_solutions: np.ndarray | None = None
    reason: str = ""
    lifted_root_count: int | None = None

    def __repr__(self) -> str:
        how = (f"certified by the trace test (residual {self.trace_residual:.1e})" if self.certified
               else f"NOT certified: {self.reason or 'the trace test failed'}")
        if self.lifted_root_count is not None:
            how += (f" over the joints' free (cos, sin) pairs ({self.lifted_root_count} solutions there,"
                    f" {self.root_count} on the circle)")
        bounds = f"Bezout number {self.bezout}" + (f", mixed volume {self.mixed_volume}"
                                                     if self.mixed_volume is not None else "")
        return (f"StartSystem with {self.root_count} solutions, {how}\n"
                f"• bounds: {bounds}\n"
                f"• monodromy: {self.loops} loops, {self.paths} paths, {self.witnesses} trace witnesses\n"
                f"• random seed: {self.seed}")

    def record(self) -> dict:
        """How the start system was obtained, without the arrays (JSON)."""
        out = asdict(self)
        for name in ("q", "e", "solutions", "cell_q", "cell_solutions"):
            out.pop(name)
        return out

    def cell_of(self, q: np.ndarray, joint_limits) -> np.ndarray:
        """(N,) the index of the start cell of each joint vector q (N, n); outside the box, the nearest."""
        lo, hi = np.array(joint_limits).T
        ijk = np.clip(((q - lo) / (hi - lo) * self.cells).astype(np.int64), 0, self.cells - 1)
        return np.ravel_multi_index(ijk.T, (self.cells,) * len(lo)) if len(q) else np.zeros(0, dtype=np.int64)


class Homotopy:
    """The compiled homotopy of one robot and its start system (see the module docstring).

    Attributes
    ----------
    family : the `ParametricSystem` H(z; q, e); system : G(z; q) alone.
    start_system : the `StartSystem`; scale : (m,) the tracker's length scale of the unknowns.
    """

    def __init__(self, robot: Robot, symbolic: SymbolicModel | None = None, seed: int = DEFAULT_START_SEED,
                 key: str | None = None):
        self.robot = robot
        self.seed = seed
        n = robot.n
        symbolic = SymbolicModel(robot) if symbolic is None else symbolic
        poly = self.polynomial = symbolic.polynomial
        self.unknowns, self.angles, self.roots = poly.unknowns, poly.angles, poly.roots
        self.m = len(self.unknowns)
        e = [sp.Dummy(f"e{i + 1}") for i in range(n)]
        label = f"dkm_{robot.name}".replace("-", "_")
        self.family = ParametricSystem(self.unknowns, (*robot.joints, *e),
                                       [g - e[i] if i < n else g for i, g in enumerate(poly.system)],
                                       f"{label}_family", key=None if key is None else f"{key}-family")
        self.system = ParametricSystem(self.unknowns, robot.joints, poly.system, label,
                                       key=None if key is None else f"{key}-system")
        self._key = key
        # revolute actuators: the family over free (cos q, sin q) pairs, for the trace test
        self.lift = lift_joints(poly.system, robot.joints)
        self._e, self._label = e, label
        self.start_system = self._load_or_find()
        self.compiled = self.system.compiled
        st = self.start_system
        tracked = self.system if st.moved else self.family
        self.scale = median_scale(tracked, st.solutions, self._parameters())

    @cached_property
    def _lifted_family(self) -> ParametricSystem:
        """H over the lifted parameters (p, e): built only when a start system is searched."""
        n, e = self.robot.n, self._e
        return ParametricSystem(self.unknowns, (*self.lift.parameters, *e),
                                [g - e[i] if i < n else g for i, g in enumerate(self.lift.system)],
                                f"{self._label}_lifted", key=None if self._key is None else f"{self._key}-lifted")

    @property
    def start(self) -> np.ndarray:
        """(d, m) the start solutions."""
        return self.start_system.solutions

    @property
    def q_start(self) -> np.ndarray:
        return self.start_system.q

    @property
    def e_start(self) -> np.ndarray:
        return self.start_system.e

    def _parameters(self) -> np.ndarray:
        st = self.start_system
        return st.q if st.moved else np.concatenate([st.q, st.e])

    def fan(self, q: np.ndarray, tracker: TrackerOptions = DEFAULT_TRACKER,
            retry: TrackerOptions = CONSERVATIVE_TRACKER, same_tol: float = SAME_POINT,
            real_tol: float = REAL) -> Fan:
        """The start solutions tracked to each real joint vector of q (N, n): a `Fan`."""
        st = self.start_system
        if st.moved:
            return self.system.fan(st.cell_solutions, st.cell_q, q.astype(complex), tracker, retry, self.scale,
                                   same_tol, real_tol, cell=st.cell_of(q, self.robot.joint_limits))
        targets = np.concatenate([q, np.zeros_like(q)], axis=1).astype(complex)
        return self.family.fan(st.solutions, np.concatenate([st.q, st.e]), targets, tracker, retry, self.scale,
                               same_tol, real_tol)

    def residual(self, z: np.ndarray, q: np.ndarray) -> np.ndarray:
        """max |G(z; q)| per row: (P,)."""
        return self.system.residual(z, np.asarray(q, dtype=complex))

    # --- the start system -----------------------------------------------------------------
    def _cache_path(self):
        how = f"v{HOMOTOPY_VERSION}-seed{self.seed}-stable{STABLE_LOOPS}-max{MAX_LOOPS}-rounds{ROUNDS}-cells{CELLS}"
        if self.lift is not None:
            how += f"-lift{LIFT_VERSION}"
        return cache_dir() / "dkm" / f"{self.robot.name}-{self.robot.fingerprint(with_ikm=False)}-{how}.npz"

    def _load_or_find(self) -> StartSystem:
        path = self._cache_path()
        if path.exists():
            with np.load(path) as data:
                record = json.loads(str(data["record"]))
                if record.get("certified"):  # an uncertified start system is found again
                    known = {f.name for f in fields(StartSystem)}
                    return StartSystem(q=data["q"], e=data["e"], solutions=data["z"], cell_q=data["cell_q"],
                                       cell_solutions=data["cell_z"], **{k: v for k, v in record.items() if k in known})
        found = self._find()
        if found.certified:
            save_npz_atomic(path, q=found.q, e=found.e, z=found.solutions, cell_q=found.cell_q,
                            cell_z=found.cell_solutions, record=json.dumps(found.record()))
        else:
            path.unlink(missing_ok=True)
        return found

    def _random_parameters(self, rng: np.random.Generator) -> np.ndarray:
        lo, hi = np.array(self.robot.joint_limits).T
        c, w = (lo + hi) / 2, (hi - lo) / 2
        return c + w * (rng.normal(size=len(c)) + 1j * rng.normal(size=len(c))) / 2

    def _random_point(self, rng: np.random.Generator) -> np.ndarray:
        z = np.zeros(self.m, dtype=complex)
        bounds = self.robot.pose_bounds
        for i, s in enumerate(self.robot.pose):
            if self.robot.periods[i] is None:
                lo, hi = bounds[i]
                z[self.unknowns.index(s)] = (lo + hi) / 2 + (hi - lo) / 4 * (rng.normal() + 1j * rng.normal())
        for _, ci, si, _ in self.angles:
            u = rng.uniform(-np.pi, np.pi) + 0.5j * rng.normal()
            z[ci], z[si] = np.cos(u), np.sin(u)
        return z

    def _point_with_roots(self, z: np.ndarray, q: np.ndarray, system: ParametricSystem | None = None) -> np.ndarray:
        """z (m,) with each square-root unknown w set to a root of its radicand b: a point of Xi."""
        return self.fill_roots(z[None], q[None], system)[0]

    def fill_roots(self, z: np.ndarray, q: np.ndarray, system: ParametricSystem | None = None) -> np.ndarray:
        """z (P, m) with each square-root unknown set to the principal root of its radicand at
        parameters q (P, k) of ``system`` (G itself by default: k = n, the joints)."""
        if not self.roots:
            return z
        z = np.array(z, dtype=complex)
        z[:, list(self.roots)] = 0
        G = (self.system if system is None else system).values(z, q)  # a root equation reads w^2 - b: -b at w = 0
        first = self.m - len(self.roots)
        for i, j in enumerate(self.roots):
            z[:, j] = np.sqrt(-G[:, first + i])
        return z

    def poses_of(self, z: np.ndarray) -> np.ndarray:
        """The poses X (P, n) of the real parts of points z (P, m) of the unknowns."""
        robot = self.robot
        X = np.zeros((len(z), robot.n))
        for i, s in enumerate(robot.pose):
            if robot.periods[i] is None:
                X[:, i] = z[:, self.unknowns.index(s)].real
        for i, ci, si, period in self.angles:
            X[:, i] = np.arctan2(z[:, si].real, z[:, ci].real) * period / (2 * np.pi)
        return X

    def unknowns_of(self, X: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The unknowns z (P, m) of poses X (P, n) at joint vectors q (P, n)."""
        robot = self.robot
        z = np.zeros((len(X), self.m), dtype=complex)
        for i, s in enumerate(robot.pose):
            if robot.periods[i] is None:
                z[:, self.unknowns.index(s)] = X[:, i]
        for i, ci, si, period in self.angles:
            u = X[:, i] * 2 * np.pi / period
            z[:, ci], z[:, si] = np.cos(u), np.sin(u)
        return self.fill_roots(z, q)

    def _e_of(self, z: np.ndarray, q: np.ndarray) -> np.ndarray:
        return self.system.values(z, q)[0, :self.robot.n]

    def _sample(self, rng: np.random.Generator) -> np.ndarray:
        """Random parameters (q, e) of the family, e of the size it takes at random points."""
        q = self._random_parameters(rng)
        return np.concatenate([q, 2 * self._e_of(self._point_with_roots(self._random_point(rng), q), q)])

    def _find(self) -> StartSystem:
        lifted = None if self.lift is None else self._find_lifted(np.random.default_rng([self.seed, 1]))
        if isinstance(lifted, StartSystem):
            return lifted
        found = self._find_in_joints()
        return found if lifted is None else replace(found, reason="; ".join(r for r in (lifted, found.reason) if r))

    @cached_property
    def _bounds(self) -> dict:
        """The Bezout number and the mixed volume of G, reported beside the root count."""
        poly = self.polynomial
        return dict(bezout=bezout_number(poly.system, poly.unknowns), mixed_volume=mixed_volume(poly.system, poly.unknowns))

    def _near_box(self, rng: np.random.Generator) -> np.ndarray:
        """A random complex joint vector near the joint box: the centre plus a quarter of the
        box's widths turned by random phases."""
        lo, hi = np.array(self.robot.joint_limits).T
        return (lo + hi) / 2 + (hi - lo) / 4 * np.exp(2j * np.pi * rng.random(len(lo)))

    def _monodromy_and_trace(self, family, sample, z_star, c_star, rng, role: str):
        """Monodromy loops from z* over c*, each round closed by a trace test, until one passes or
        MAX_LOOPS loops: (the solutions, the last verdict, loops, paths)."""
        S, loops, paths = z_star[None, :], 0, 0
        label = f"dkm_{self.robot.name}_{role}".replace("-", "_")
        for _ in range(ROUNDS):
            S, more_loops, more_paths = monodromy(family, S, c_star, sample, rng, STABLE_LOOPS, MAX_LOOPS - loops)
            verdict = trace_test(family, S, c_star, sample, rng, STABLE_LOOPS, MAX_LOOPS, label,
                                 key=None if self._key is None else f"{self._key}-{role}")
            loops, paths = loops + more_loops + verdict.loops, paths + more_paths + verdict.paths
            if verdict.passed or loops >= MAX_LOOPS:
                break
        return S, verdict, loops, paths

    def _find_in_joints(self) -> StartSystem:
        """The start system by monodromy and the trace test over the joints themselves."""
        n = self.robot.n
        rng = np.random.default_rng(self.seed)
        q_star = self._random_parameters(rng)
        z_star = self._point_with_roots(self._random_point(rng), q_star)
        c_star = np.concatenate([q_star, self._e_of(z_star, q_star)])
        S, verdict, loops, paths = self._monodromy_and_trace(self.family, self._sample, z_star, c_star, rng, "family")
        common = dict(root_count=len(S), certified=verdict.passed, trace_residual=verdict.residual,
                      witnesses=verdict.witnesses, seed=self.seed, loops=loops, paths=paths, **self._bounds,
                      reason=verdict.reason if not verdict.passed else "")
        # move the fibre to p0 = (q0, 0), q0 near the joint box, for shorter paths to real targets
        q0 = self._near_box(rng)
        c0 = np.concatenate([q0, np.zeros(n)])
        z0, status = self.family.track(S, c_star, c0, CONSERVATIVE_TRACKER, median_scale(self.family, S, c_star))
        arrived = z0[status == 0]
        if len(arrived) == len(S) and len(distinct(self.system, np.empty((0, self.m)), arrived, q0)) == len(S):
            cells, cell_q, cell_z = self._cells(q0, arrived, rng)
            return StartSystem(q=q0, e=np.zeros(n, dtype=complex), solutions=arrived, moved=True, cells=cells,
                               cell_q=cell_q, cell_solutions=cell_z, **common)
        return StartSystem(q=q_star, e=c_star[n:], solutions=S, moved=False, cell_q=c_star[None],
                           cell_solutions=S[None], **common)

    def _lifted_point(self, p: np.ndarray, rng: np.random.Generator):
        """A random point z of Xi and its e = G_1..n(z; p) in the lifted family."""
        c = np.concatenate([p, np.zeros(self.robot.n, dtype=complex)])
        z = self._point_with_roots(self._random_point(rng), c, self._lifted_family)
        return z, self._lifted_family.values(z[None], c)[0, :self.robot.n]

    def _lifted_sample(self, rng: np.random.Generator) -> np.ndarray:
        """Random parameters (p, e) of the lifted family (p off the circle)."""
        p = self.lift.generic(self._random_parameters(rng), rng)
        return np.concatenate([p, 2 * self._lifted_point(p, rng)[1]])

    def _find_lifted(self, rng: np.random.Generator) -> StartSystem | str:
        """The start system through the lifted family (see the module docstring, step 1), or why
        it could not be certified."""
        n, family, lift = self.robot.n, self._lifted_family, self.lift
        zero, sample = np.zeros(n, dtype=complex), self._lifted_sample
        p_star = lift.generic(self._random_parameters(rng), rng)
        z_star, e_star = self._lifted_point(p_star, rng)
        c_star = np.concatenate([p_star, e_star])
        S, verdict, loops, paths = self._monodromy_and_trace(family, sample, z_star, c_star, rng, "lifted")
        if not verdict.passed:
            return f"over free (cos, sin) pairs: {verdict.reason or 'the trace test failed'}"
        common = dict(trace_residual=verdict.residual, witnesses=verdict.witnesses, seed=self.seed, loops=loops,
                      paths=paths, **self._bounds, lifted_root_count=len(S))
        # onto the circle at two random points near the joint box: the same count at both
        scale = median_scale(family, S, c_star)
        fibres = []
        for _ in range(2):
            q0 = self._near_box(rng)
            z0, status = family.track(S, c_star, np.concatenate([lift(q0), zero]), CONSERVATIVE_TRACKER, scale)
            arrived = z0[status == 0]
            if ((status != 0) & (status != 1)).any() or len(arrived) == 0 or len(
                    distinct(self.system, np.empty((0, self.m)), arrived, q0)) < len(arrived):
                return "a path from free (cos, sin) pairs to the circle failed"
            fibres.append((q0, arrived))
        if len(fibres[0][1]) != len(fibres[1][1]):
            return f"{len(fibres[0][1])} and {len(fibres[1][1])} solutions reached the circle at two random points"
        q0, arrived = fibres[0]
        cells, cell_q, cell_z = self._cells(q0, arrived, rng)
        # certified where every path arrived: a count short of the lifted one rests on the tracker's
        # divergence flag (a path that only passed through a large norm would be dropped), which
        # proves nothing; such a start system is kept, uncertified, and found again in each process
        whole = len(arrived) == len(S)
        return StartSystem(q=q0, e=zero, solutions=arrived, root_count=len(arrived), certified=whole, moved=True,
                           cells=cells, cell_q=cell_q, cell_solutions=cell_z, **common,
                           reason="" if whole else f"{len(S) - len(arrived)} of the {len(S)} paths from free "
                                                   f"(cos, sin) pairs diverged on the way to the circle: the "
                                                   f"count on the circle is not proved")

    def _cells(self, q0: np.ndarray, S: np.ndarray, rng: np.random.Generator):
        """The start points of the cells of a grid over the joint box, and the solutions moved
        there from q0; a cell whose solutions do not all arrive, distinct, starts from q0."""
        n = self.robot.n
        cells = max(1, int(round(CELLS ** (1 / n))))
        lo, hi = np.array(self.robot.joint_limits).T
        width = (hi - lo) / cells
        idx = np.stack(np.unravel_index(np.arange(cells ** n), (cells,) * n), axis=1)
        # an imaginary offset (a quarter of the cell, give or take a quarter, either sign): a nearly
        # real start would bring the paths near the real discriminant, and cost steps
        size = width / 4 * rng.uniform(0.75, 1.25, (len(idx), n)) * rng.choice([-1.0, 1.0], (len(idx), n))
        cell_q = lo + (idx + 0.5) * width + 1j * size
        scale = median_scale(self.system, S, q0)
        z, status = self.system.track(np.tile(S, (len(idx), 1)), q0, np.repeat(cell_q, len(S), axis=0),
                                      CONSERVATIVE_TRACKER, scale)
        z, status = z.reshape(len(idx), len(S), self.m), status.reshape(len(idx), len(S))
        for c in range(len(idx)):
            if (status[c] != 0).any() or len(distinct(self.system, np.empty((0, self.m)), z[c], cell_q[c])) < len(S):
                cell_q[c], z[c] = q0, S
        return cells, cell_q, z

