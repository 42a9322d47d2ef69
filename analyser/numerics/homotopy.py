"""Parameter homotopy for the direct kinematics: every complex solution of F(q, X) = 0, for many q at once.

The system. Each periodic pose angle becomes a pair (c, s) with c^2 + s^2 = 1, so the
unknowns z (m of them) satisfy a polynomial system G(z; q) = 0 whose coefficients are
analytic in q (`analyser.symbolic.polynomial_form`). It is embedded in the family

    H(z; q, e) = G(z; q) - [e; 0] = 0,       parameters p = (q, e) in C^n x C^n,

whose solution variety {(z, q, e) : e = G_1..n(z; q), c^2 + s^2 = 1} is the graph of a map
over the irreducible variety of (z, q): it is irreducible, so the monodromy group of the
family acts transitively on the solutions over a generic parameter.

Start solutions (once per robot, cached on disk). A random complex z* and q* give one
solution at p* = (q*, G(z*; q*)) for free. Monodromy loops p* -> p1 -> p2 -> p* through
random complex parameters carry the known solutions to others; by transitivity every
solution over p* is reached. The loops stop when `stable_loops` loops in a row find no
new solution (a probabilistic test; the count is also bounded by the Bezout number).

Target solutions. For a real joint vector q, the paths z(t) from the start solutions along
the straight segment p(t) = (1 - t) p* + t (q, 0) end at every isolated solution of
G(z; q) = 0 (coefficient-parameter continuation, Morgan and Sommese 1989): since p* is a
random complex point, the segment misses the discriminant (a complex hypersurface, real
codimension two) with probability one. Paths that diverge end at infinity, solutions that
the target lacks. The tracker below is a predictor-corrector (RK4 predictor, two Newton
corrections whose contraction is tested, adaptive step) compiled from casadi into C;
endpoints that collide (a sign of path jumping) are tracked again with smaller steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model.robot import Robot
from ..model.symbolic import SymbolicModel
from .cache import cache_dir, save_npz_atomic
from .codegen import BatchFunction, build_library
from .translate import Complex, to_casadi_complex

__all__ = ["Homotopy", "TrackerOptions", "DEFAULT_TRACKER", "FAST_TRACKER", "CONSERVATIVE_TRACKER",
           "DEFAULT_START_SEED"]

HOMOTOPY_VERSION = "1"
DEFAULT_START_SEED = 20260613  # the seed of the monodromy loops that find the start solutions


@dataclass(frozen=True)
class TrackerOptions:
    """Step control of the path tracker (t runs from 0 to 1)."""
    initial_step: float = 0.1
    max_step: float = 0.5
    min_step: float = 1e-9
    predictor_tol: float = 3e-3     # first Newton correction, relative to 1 + |z|
    divergence: float = 1e8         # |z| beyond which a path is at infinity
    max_iterations: int = 4000


# Path jumping that loses a solution makes two paths end together, which solve_dkm detects and
# tracks again with CONSERVATIVE_TRACKER; the second Newton correction must contract tenfold.
DEFAULT_TRACKER = TrackerOptions()
FAST_TRACKER = TrackerOptions(initial_step=0.3, max_step=1.0, predictor_tol=3e-2)
CONSERVATIVE_TRACKER = TrackerOptions(initial_step=0.01, max_step=0.02, predictor_tol=1e-4)


def _split(prefix: str, k: int) -> tuple[ca.SX, ca.SX, list[Complex]]:
    re, im = ca.SX.sym(prefix + "r", k), ca.SX.sym(prefix + "i", k)
    return re, im, [Complex(a, b) for a, b in zip(ca.vertsplit(re), ca.vertsplit(im))]


def _csolve(Jr, Ji, br, bi):
    """Solve the complex system (Jr + i Ji) x = br + i bi by Gaussian elimination with partial pivoting.

    Complex arithmetic on (re, im) pairs costs about a third of casadi's symbolic QR of the
    real 2m x 2m form. casadi graphs have no branches: the pivot row is selected with 0/1
    indicator weights (the first row of largest modulus), which the compiled code evaluates
    as arithmetic.
    """
    m = Jr.size1()
    rows = [[Complex(Jr[i, j], Ji[i, j]) for j in range(m)] + [Complex(br[i], bi[i])] for i in range(m)]
    for k in range(m):
        cand = range(k, m)
        mag = {i: rows[i][k].re * rows[i][k].re + rows[i][k].im * rows[i][k].im for i in cand}
        weight = {}
        for i in cand:
            w = ca.SX(1.0)
            for j in cand:
                if j < i:
                    w = w * (mag[i] > mag[j])
                elif j > i:
                    w = w * (mag[i] >= mag[j])
            weight[i] = w
        pivot = [Complex(sum((weight[i] * rows[i][c].re for i in cand), ca.SX(0)),
                         sum((weight[i] * rows[i][c].im for i in cand), ca.SX(0))) for c in range(m + 1)]
        for i in cand:
            if i > k:  # the row chosen as pivot takes the place of row k
                rows[i] = [Complex(a.re + weight[i] * (b.re - a.re), a.im + weight[i] * (b.im - a.im))
                           for a, b in zip(rows[i], rows[k])]
        rows[k] = pivot
        inv = pivot[k].reciprocal()
        for i in range(k + 1, m):
            f = rows[i][k] * inv
            rows[i] = rows[i][:k + 1] + [rows[i][c] + Complex(-f.re, -f.im) * pivot[c] for c in range(k + 1, m + 1)]
    x = [None] * m
    for k in reversed(range(m)):
        acc = rows[k][m]
        for c in range(k + 1, m):
            p = rows[k][c] * x[c]
            acc = acc + Complex(-p.re, -p.im)
        x[k] = acc * rows[k][k].reciprocal()
    return ca.vertcat(*[v.re for v in x]), ca.vertcat(*[v.im for v in x])


class Homotopy:
    """The compiled homotopy of one robot and its start system (see the module docstring)."""

    def __init__(self, robot: Robot, symbolic: SymbolicModel | None = None, seed: int = DEFAULT_START_SEED,
                 stable_loops: int = 10, key: str | None = None):
        self.robot = robot
        self.seed = seed
        n = robot.n
        symbolic = SymbolicModel(robot) if symbolic is None else symbolic
        self.unknowns, system, self.angles = symbolic.polynomial
        m = self.m = len(self.unknowns)
        zr, zi, z = _split("z", m)
        qr, qi, q = _split("q", n)
        env = {**dict(zip(self.unknowns, z)), **dict(zip(robot.joints, q))}
        G = [to_casadi_complex(e, env) for e in system]
        Gr, Gi = ca.vertcat(*[g.re for g in G]), ca.vertcat(*[g.im for g in G])
        # G is holomorphic: its complex derivative is d(Re G)/d(Re z) + i d(Im G)/d(Re z)
        g_fun = ca.Function("G", [zr, zi, qr, qi],
                            [Gr, Gi, ca.jacobian(Gr, zr), ca.jacobian(Gi, zr),
                             ca.jacobian(Gr, qr), ca.jacobian(Gi, qr)])
        step = self._step_function(g_fun, m, n)
        gen = ca.Function("G_eval", [zr, zi, qr, qi], [ca.densify(Gr), ca.densify(Gi)])
        lib = build_library([step, gen], f"dkm_{robot.name.replace('-', '_')}",
                            key=None if key is None else f"{key}-homotopy")
        self._step = BatchFunction(step, lib)
        self._G = BatchFunction(gen, lib)
        self.compiled = lib is not None
        self.stable_loops = stable_loops
        self.q_start, self.e_start, self.start = self._start_solutions()

    @staticmethod
    def _step_function(g_fun: ca.Function, m: int, n: int) -> ca.Function:
        """One predictor-corrector step: Z = (Re z, Im z), th = (t, h), C = the segment's ends
        (q0, dq, e0, de, each real then imaginary parts) -> the corrected point at t + h and the
        sizes of the two Newton corrections relative to 1 + |z|."""
        Z, th, C = ca.SX.sym("Z", 2 * m), ca.SX.sym("th", 2), ca.SX.sym("C", 8 * n)
        zr, zi = Z[:m], Z[m:]
        t, h = th[0], th[1]
        q0r, q0i, dqr, dqi, e0r, e0i, der, dei = ca.vertsplit(C, n)
        pad = ca.SX.zeros(m - n)

        def H(ar, ai, tau):
            Gr, Gi, Jr, Ji, Jqr, Jqi = g_fun(ar, ai, q0r + tau * dqr, q0i + tau * dqi)
            Hr = Gr - ca.vertcat(e0r + tau * der, pad)
            Hi = Gi - ca.vertcat(e0i + tau * dei, pad)
            Htr = Jqr @ dqr - Jqi @ dqi - ca.vertcat(der, pad)
            Hti = Jqr @ dqi + Jqi @ dqr - ca.vertcat(dei, pad)
            return Hr, Hi, Jr, Ji, Htr, Hti

        def velocity(ar, ai, tau):
            _, _, Jr, Ji, Htr, Hti = H(ar, ai, tau)
            return _csolve(Jr, Ji, -Htr, -Hti)

        k1 = velocity(zr, zi, t)
        k2 = velocity(zr + h / 2 * k1[0], zi + h / 2 * k1[1], t + h / 2)
        k3 = velocity(zr + h / 2 * k2[0], zi + h / 2 * k2[1], t + h / 2)
        k4 = velocity(zr + h * k3[0], zi + h * k3[1], t + h)
        pr = zr + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        pi = zi + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        scale = 1 + ca.norm_inf(ca.vertcat(pr, pi))
        corrections = []
        for _ in range(2):
            Hr, Hi, Jr, Ji, _, _ = H(pr, pi, t + h)
            dr, di = _csolve(Jr, Ji, -Hr, -Hi)
            pr, pi = pr + dr, pi + di
            corrections.append(ca.norm_inf(ca.vertcat(dr, di)) / scale)
        return ca.Function("track_step", [Z, th, C],
                           [ca.densify(ca.vertcat(pr, pi)), ca.densify(ca.vertcat(*corrections))])

    # --- tracking -----------------------------------------------------------------------
    def track(self, z0: np.ndarray, p0: tuple[np.ndarray, np.ndarray], p1: tuple[np.ndarray, np.ndarray],
              options: TrackerOptions = DEFAULT_TRACKER) -> tuple[np.ndarray, np.ndarray]:
        """Track P paths of H(z; p(t)) = 0, p(t) = (1 - t) p0 + t p1, from z0 at t = 0 to t = 1.

        Parameters
        ----------
        z0 : (P, m) complex start points.
        p0, p1 : pairs (q, e) of (P, n) complex arrays, the segment's ends per path.

        Returns
        -------
        z : (P, m) complex endpoints (the last point reached for failed paths).
        status : (P,) int8: 0 reached t = 1, 1 diverged (at infinity), 2 step size too small,
            3 step size too small after t = 0.9 (a singular endpoint: solutions merging at the target).
        """
        P, n, m = len(z0), self.robot.n, self.m
        Z = np.concatenate([np.real(z0), np.imag(z0)], axis=1)
        q0, e0 = (np.broadcast_to(a, (P, n)).astype(complex) for a in p0)
        dq = np.broadcast_to(p1[0], (P, n)) - q0
        de = np.broadcast_to(p1[1], (P, n)) - e0
        C = np.concatenate([q0.real, q0.imag, dq.real, dq.imag, e0.real, e0.imag, de.real, de.imag], axis=1)
        t = np.zeros(P)
        h = np.full(P, options.initial_step)
        streak = np.zeros(P, dtype=np.int8)
        status = np.full(P, -1, dtype=np.int8)
        active = np.arange(P)
        for _ in range(options.max_iterations):
            if active.size == 0:
                break
            a = active
            whole = a.size == P  # no gathering while every path is still running
            hh = np.minimum(h[a], 1.0 - t[a])
            Zn, r = self._step(Z if whole else Z[a], np.stack([t[a], hh], axis=1), C if whole else C[a])
            r1, r2 = r[:, 0], r[:, 1]
            ok = (r1 < options.predictor_tol) & (r2 < 0.1 * r1 + 1e-13)  # False for NaN
            acc = a[ok]
            Z[acc] = Zn[ok]
            t[acc] += hh[ok]
            streak[acc] += 1
            grow = acc[streak[acc] >= 3]
            h[grow] = np.minimum(2 * h[grow], options.max_step)
            streak[grow] = 0
            rej = a[~ok]
            h[rej] /= 2
            streak[rej] = 0
            status[rej[h[rej] < options.min_step]] = 2
            status[acc[np.abs(Zn[ok]).max(axis=1) > options.divergence]] = 1
            status[acc[(t[acc] >= 1.0) & (status[acc] < 0)]] = 0
            active = a[status[a] < 0]
        status[status < 0] = 2
        status[(status == 2) & (t > 0.9)] = 3
        done = np.flatnonzero(status == 0)
        if done.size:  # a zero-length step is two Newton corrections at t = 1
            Z[done] = self._step(Z[done], np.stack([np.ones(done.size), np.zeros(done.size)], axis=1),
                                 C[done])[0]
        return Z[:, :m] + 1j * Z[:, m:], status

    def residual(self, z: np.ndarray, q: np.ndarray, e: np.ndarray) -> np.ndarray:
        """max |H(z; q, e)| per row: (P,)."""
        Gr, Gi = self._G(z.real, z.imag, np.real(q), np.imag(q))
        G = Gr + 1j * Gi
        G[:, : self.robot.n] -= e
        return np.abs(G).max(axis=1)

    # --- the start system -----------------------------------------------------------------
    def _random_parameters(self, rng: np.random.Generator, k: int = 1) -> np.ndarray:
        lo, hi = np.array(self.robot.joint_limits).T
        c, w = (lo + hi) / 2, (hi - lo) / 2
        return c + w * (rng.normal(size=(k, len(c))) + 1j * rng.normal(size=(k, len(c)))) / 2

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

    def _e_of(self, z: np.ndarray, q: np.ndarray) -> np.ndarray:
        Gr, Gi = self._G(z.real, z.imag, q.real, q.imag)
        return (Gr + 1j * Gi)[:, : self.robot.n]

    def _start_solutions(self):
        key = f"{self.robot.fingerprint()}-{HOMOTOPY_VERSION}-{self.seed}-{self.stable_loops}"
        path = cache_dir() / "dkm" / f"{self.robot.name}-{key}.npz"
        if path.exists():
            with np.load(path) as data:
                return data["q"], data["e"], data["z"]
        rng = np.random.default_rng(self.seed)
        q_star = self._random_parameters(rng)
        z = self._random_point(rng)[None, :]
        e_star = self._e_of(z, q_star)
        start = self._monodromy(z, q_star, e_star, rng)
        save_npz_atomic(path, q=q_star, e=e_star, z=start)
        return q_star, e_star, start

    def _monodromy(self, S, q_star, e_star, rng) -> np.ndarray:
        quiet = 0
        for _ in range(500):
            z = S
            p = (q_star, e_star)
            ok = np.ones(len(S), dtype=bool)
            for leg in range(3):
                if leg < 2:
                    zq = self._random_parameters(rng)
                    nxt = (zq, self._e_of(self._random_point(rng)[None, :], zq) * 2)
                else:
                    nxt = (q_star, e_star)
                z, status = self.track(z, p, nxt, CONSERVATIVE_TRACKER)
                ok &= status == 0
                p = nxt
            found = _new_points(S, z[ok])
            if len(found):
                S = np.vstack([S, found])
                quiet = 0
            else:
                quiet += 1
                if quiet >= self.stable_loops:
                    break
        return S


def _new_points(S: np.ndarray, z: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Rows of z that are not within tol (relative) of a row of S nor of an earlier row of z."""
    out = []
    for row in z:
        ref = np.vstack([S] + out) if out else S
        d = np.abs(ref - row).max(axis=1) / (1 + np.abs(row).max())
        if d.min() > tol:
            out.append(row[None, :])
    return np.vstack(out) if out else np.empty((0, S.shape[1]), dtype=complex)
