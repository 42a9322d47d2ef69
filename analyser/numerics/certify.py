"""Certified DKM solutions: the Krawczyk test on boxes of the polynomial system, for one joint
vector or for every joint vector of a joint-space box at once.

The test (Krawczyk 1969, Moore 1977; with parameters, Neumaier 1990, ch. 5). Let Z be a box of
complex unknowns (a rectangle in real and imaginary parts), Q a box of joint vectors, c the
centre of Z and Y any complex matrix (here the inverse of the midpoint of J(Z, Q)). If

    K(Z, Q) = c - Y G(c, Q) + (I - Y J(Z, Q)) (Z - c)  lies in the interior of Z,

then for every q in Q the system G(z; q) = 0 has exactly one solution in Z, and it is
nonsingular (G, J = dG/dz enclosed by the sound interval arithmetic of
`analyser.numerics.certify_c`, or of `analyser.numerics.certify_np` without a compiler).

Reality. For real q, G has real coefficients, so the conjugate of a solution is one. When Z
is symmetric under conjugation (a real centre) the unique solution in Z is its own
conjugate: real. When K excludes the real points (an imaginary part away from 0) it is not
real. The solution also lies in K, a smaller box.

The real count. The certified root count d (`analyser.numerics.homotopy.StartSystem`) bounds
the isolated solutions of every G(z; q) = 0. When d solutions are certified in pairwise
disjoint boxes, each real or not real, they are all the isolated solutions, and the real
solutions of F are the real ones whose square-root unknowns are positive.

Examples
--------
>>> kin = compile_robot(load_robot("rpr3"))
>>> res = solve_dkm(kin, [14.98, 15.38, 12.0], certify=True)
>>> res.count_certified, res.certified
(True, (True, True, True, True, True, True))
>>> cert = certify_boxes(kin, q_lo, q_hi, z_centre, z_radius)   # (N, n), (N, n), (N, m), (N, m)
>>> cert.ok          # for every q of box i, exactly one nonsingular solution in box i
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from ..model.errors import InputError
from .ccompile import GENERATED, compile_c, code_version, threads
from . import certify_c, interval, interval_c
from .certify_c import krawczyk_source
from .certify_np import krawczyk_numpy
from .kinematics import Kinematics, as_points
from .tolerances import CERTIFY_RADIUS

__all__ = ["certify_boxes", "BoxCertificate", "Krawczyk", "krawczyk_operator", "certify_targets", "REASONS",
           "CERTIFIED", "REAL", "NONREAL", "GENUINE"]

# the bits of each endpoint in `certify_targets`: its box certified; real (a box symmetric under
# conjugation); not real; a real solution of F (its square roots positive); a square root negative
CERTIFIED, REAL, NONREAL, GENUINE, SPURIOUS = 1, 2, 4, 8, 16
# why a joint vector's count is not certified, by the code of `certify_targets`
REASONS = ("", "the start system is not certified", "paths did not all reach a finite solution",
           "a box failed (a near-singular solution)", "two solutions lie in overlapping boxes",
           "a box does not decide whether its solution is real", "a box does not decide the sign of a square root")


@dataclass(frozen=True)
class BoxCertificate:
    """The Krawczyk test on N pairs (joint box Q_i, box Z_i of unknowns).

    ok : (N,) bool, K(Z_i, Q_i) lies in the interior of Z_i: for every q in Q_i, exactly one
        solution of G(z; q) = 0 in Z_i, nonsingular.
    real : (N,) bool, ok, Z_i symmetric under conjugation and Q_i real: that solution is real.
    nonreal : (N,) bool, ok and K excludes the real points: that solution is not real.
    k_lo, k_hi : (N, m) complex, the corners of K (real and imaginary bounds): the solution
        lies in K, a smaller box than Z.
    contraction : (N,) the largest ratio of a width of K to the width of Z (< 1 where ok).
    """
    ok: np.ndarray
    real: np.ndarray
    nonreal: np.ndarray
    k_lo: np.ndarray
    k_hi: np.ndarray
    contraction: np.ndarray


class Krawczyk:
    """The compiled Krawczyk operator of one robot's polynomial system (see the module docstring)."""

    def __init__(self, kinematics: Kinematics):
        poly = kinematics.symbolic.polynomial
        self.robot = kinematics.robot
        self.m, self.n = len(poly.unknowns), kinematics.robot.n
        self.roots = poly.roots
        self._args = (poly.system, poly.unknowns, kinematics.robot.joints)
        version = code_version(certify_c, interval, interval_c)
        lib = compile_c(lambda: krawczyk_source(*self._args), f"krawczyk_{self.robot.name.replace('-', '_')}",
                        key=f"{kinematics.equations_key}-krawczyk-{version}", optimise=GENERATED)
        self._c = None
        if lib is not None:
            self._c = lib.krawczyk
            self._c.restype = ctypes.c_int
            vp, ll, i = ctypes.c_void_p, ctypes.c_longlong, ctypes.c_int
            self._c.argtypes = [vp, vp, vp, vp, ll, vp, vp, vp, vp, i]
            lib.certify_targets.restype = i
            lib.certify_targets.argtypes = [vp, vp, vp, vp, ll, ll, vp, i, ctypes.c_double, i, ll, i, vp, vp, vp, vp, i]
            self._lib = lib
        self.backend = "c" if self._c is not None else "numpy"

    def __call__(self, zc: np.ndarray, zr: np.ndarray, plo: np.ndarray, phi: np.ndarray):
        """Split arrays: centres zc and radii zr (N, 2m), parameter bounds plo, phi (N, 2n)
        -> ok (N,), klo, khi (N, 2m), contraction (N,)."""
        zc, zr, plo, phi = (np.ascontiguousarray(a, dtype=float) for a in (zc, zr, plo, phi))
        N = len(zc)
        if self._c is None:
            return krawczyk_numpy(*self._args, zc, zr, plo, phi)
        ok = np.empty(N, dtype=np.int8)
        klo, khi, ratio = np.empty((N, 2 * self.m)), np.empty((N, 2 * self.m)), np.empty(N)
        self._c(zc.ctypes.data, zr.ctypes.data, plo.ctypes.data, phi.ctypes.data, N, ok.ctypes.data,
                klo.ctypes.data, khi.ctypes.data, ratio.ctypes.data, threads() if N >= 256 else 1)
        return ok.astype(bool), klo, khi, ratio


_OPERATORS: dict[str, Krawczyk] = {}


def krawczyk_operator(kinematics: Kinematics) -> Krawczyk:
    """The Krawczyk operator of ``kinematics``' robot, built once per process (compiled C cached on disk)."""
    if kinematics.key not in _OPERATORS:
        _OPERATORS[kinematics.key] = Krawczyk(kinematics)
    return _OPERATORS[kinematics.key]


def _complex_box(value, N: int, m: int, what: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=complex)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be numbers") from None
    if a.shape != (N, m) or not np.isfinite(a).all():
        raise InputError(f"{what} must be a finite (N, {m}) array matching q_lo (N = {N}), got shape {a.shape}")
    return a


def certify_boxes(kinematics: Kinematics, q_lo, q_hi, z_centre, z_radius) -> BoxCertificate:
    """The Krawczyk test on N pairs (joint box [q_lo, q_hi], box of unknowns), vectorised.

    Parameters
    ----------
    kinematics : from `compile_robot`.
    q_lo, q_hi : (N, n) real joint boxes (a point where q_lo = q_hi).
    z_centre : (N, m) complex centres of the boxes of unknowns z of the robot's polynomial
        system (`Kinematics.symbolic.polynomial.unknowns`: the non-periodic pose axes, (cos,
        sin) of the periodic ones, the square roots); a real centre makes a box symmetric
        under conjugation, so that a certified solution in it is real.
    z_radius : (N, m) real radii, for the real and the imaginary parts alike, or complex:
        the real part the radius of the real parts, the imaginary part that of the imaginary
        parts.

    Returns
    -------
    BoxCertificate : ``ok[i]``: for every q in box i, G(z; q) = 0 has exactly one solution in
        box i, nonsingular; ``real[i]``, ``nonreal[i]``: and it is real, not real.

    Raises
    ------
    InputError
        For arrays of the wrong shape, non-finite values or q_lo > q_hi.
    """
    n = kinematics.robot.n
    lo, _ = as_points(q_lo, n, "q_lo")
    hi, _ = as_points(q_hi, n, "q_hi")
    if lo.shape != hi.shape or (lo > hi).any():
        raise InputError("q_lo and q_hi must have the same shape, with q_lo <= q_hi")
    op = krawczyk_operator(kinematics)
    N, m = len(lo), op.m
    zc = _complex_box(np.atleast_2d(z_centre), N, m, "z_centre")
    rad = np.atleast_2d(z_radius)
    rad = _complex_box(rad if np.iscomplexobj(rad) else rad * (1 + 1j), N, m, "z_radius")
    if (rad.real < 0).any() or (rad.imag < 0).any():
        raise InputError("z_radius must be >= 0")
    return _certify(op, lo, hi, zc, rad)


def _certify(op: Krawczyk, lo: np.ndarray, hi: np.ndarray, zc: np.ndarray, rad: np.ndarray) -> BoxCertificate:
    zero = np.zeros_like(lo)
    ok, klo, khi, ratio = op(np.concatenate([zc.real, zc.imag], axis=1), np.concatenate([rad.real, rad.imag], axis=1),
                             np.concatenate([lo, zero], axis=1), np.concatenate([hi, zero], axis=1))
    m = op.m
    k_lo, k_hi = klo[:, :m] + 1j * klo[:, m:], khi[:, :m] + 1j * khi[:, m:]
    real = ok & (zc.imag == 0).all(axis=1)
    nonreal = ok & ((k_lo.imag > 0) | (k_hi.imag < 0)).any(axis=1)
    return BoxCertificate(ok=ok, real=real, nonreal=nonreal, k_lo=k_lo, k_hi=k_hi, contraction=ratio)


def certify_points(kinematics: Kinematics, q: np.ndarray, z: np.ndarray, scale: np.ndarray,
                   widenings: int = 3) -> tuple[BoxCertificate, np.ndarray, np.ndarray]:
    """Certify approximate solutions z (P, m) of G(z; q) = 0 at real joint vectors q (P, n).

    Each box has radius CERTIFY_RADIUS L_j (``scale``: the length scales) around z, or
    around Re z (symmetric under conjugation) where |Im z| is well inside that radius; a box
    that fails is widened tenfold, up to ``widenings`` times. Returns the certificate and the
    boxes' centres and radii (P, m), complex (real parts: of the real parts).
    """
    op = krawczyk_operator(kinematics)
    L = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
    out = {f: None for f in ("ok", "real", "nonreal", "k_lo", "k_hi", "contraction")}
    centres, radii = np.empty_like(z), np.empty_like(z)
    todo = np.arange(len(z))
    radius = CERTIFY_RADIUS
    for attempt in range(widenings + 1):
        r = radius * L[todo] * (1 + 1j)
        symmetric = (np.abs(z[todo].imag) <= 0.25 * r.imag).all(axis=1)
        centres[todo] = np.where(symmetric[:, None], z[todo].real + 0j, z[todo])
        radii[todo] = r
        part = _certify(op, q[todo], q[todo], centres[todo], r)
        for f in out:
            if attempt == 0:
                out[f] = getattr(part, f).copy()
            else:
                out[f][todo] = getattr(part, f)
        todo = todo[~part.ok]
        radius *= 10
        if todo.size == 0:
            break
    return BoxCertificate(**out), centres, radii


def certify_targets(kinematics: Kinematics, q: np.ndarray, z: np.ndarray, status: np.ndarray, scale: np.ndarray,
                    root_count: int, start_certified: bool, widenings: int = 3):
    """Certify the k endpoints of each of N real joint vectors q (N, n): z (N, k, m) complex,
    statuses (N, k) of `analyser.numerics.tracker.Fan`, length scales (N, k, m).

    Returns bits (N, k) (CERTIFIED, REAL, NONREAL, GENUINE, SPURIOUS), the boxes' centres
    (N, k, m) complex and radii (N, k, m), and per joint vector the code (N,) of the first
    reason (REASONS) against its count: that there are root_count finite endpoints, each in a
    certified box, real or not, its square roots' signs decided, the boxes pairwise apart.
    """
    op = krawczyk_operator(kinematics)
    N, k, m = z.shape
    roots = np.array(op.roots, dtype=np.int64)
    if op._c is None:
        return _targets_numpy(kinematics, q, z, status, scale, root_count, start_certified, widenings)
    z = np.ascontiguousarray(z, dtype=complex)
    st, L, qa = (np.ascontiguousarray(a, dtype=t) for a, t in ((status, np.int8), (scale, float), (q, float)))
    bits, reason = np.empty((N, k), dtype=np.int8), np.empty(N, dtype=np.int8)
    centre, radius = np.empty((N, k, m), dtype=complex), np.empty((N, k, m))
    op._lib.certify_targets(z.ctypes.data, st.ctypes.data, L.ctypes.data, qa.ctypes.data, N, k, roots.ctypes.data,
                            len(roots), CERTIFY_RADIUS, widenings, root_count, int(start_certified),
                            bits.ctypes.data, centre.ctypes.data, radius.ctypes.data, reason.ctypes.data,
                            threads() if N >= 64 else 1)
    return bits, centre, radius, reason


def _targets_numpy(kinematics, q, z, status, scale, root_count, start_certified, widenings):
    """`certify_targets` without a compiler: the same decisions, from `certify_points`."""
    op = krawczyk_operator(kinematics)
    N, k, m = z.shape
    zf, Lf, owner = z.reshape(-1, m), scale.reshape(-1, m), np.repeat(np.arange(N), k)
    finite = (np.isin(status.ravel(), (0, 3)) & np.isfinite(zf).all(axis=1) & np.isfinite(Lf).all(axis=1))
    idx = np.flatnonzero(finite)
    bits = np.zeros(N * k, dtype=np.int8)
    centre, radius = zf.copy(), np.zeros((N * k, m))
    if idx.size:
        cert, c, r = certify_points(kinematics, q[owner[idx]], zf[idx], Lf[idx], widenings)
        roots = list(op.roots)
        pos = (cert.k_lo[:, roots].real > 0).all(axis=1) if roots else np.ones(len(idx), dtype=bool)
        neg = (cert.k_hi[:, roots].real < 0).any(axis=1) if roots else np.zeros(len(idx), dtype=bool)
        bits[idx] = (cert.ok * CERTIFIED + cert.real * REAL + cert.nonreal * NONREAL
                     + (cert.real & pos) * GENUINE + (cert.real & neg) * SPURIOUS).astype(np.int8)
        centre[idx], radius[idx] = c, r.real
    per = lambda a: np.bincount(owner, weights=a, minlength=N) > 0  # noqa: E731
    ok = (bits & CERTIFIED) > 0
    failed = per(finite & ~ok)
    open_real = per(ok & ((bits & (REAL | NONREAL)) == 0))
    open_sign = per(ok & ((bits & REAL) > 0) & ((bits & (GENUINE | SPURIOUS)) == 0)) if op.roots else np.zeros(N, bool)
    C, R, okk = centre.reshape(N, k, m), radius.reshape(N, k, m), ok.reshape(N, k)
    gap = (R[:, :, None] + R[:, None]) * (1 + 1e-12)
    apart = ((np.abs(C.real[:, :, None] - C.real[:, None]) > gap)
             | (np.abs(C.imag[:, :, None] - C.imag[:, None]) > gap)).any(axis=3)
    overlap = (okk[:, :, None] & okk[:, None] & ~apart & np.triu(np.ones((k, k), dtype=bool), 1)).any(axis=(1, 2))
    finite_count = np.bincount(owner, weights=finite, minlength=N)
    reason = np.select([np.full(N, not start_certified), finite_count < root_count, failed, overlap, open_real,
                        open_sign], [1, 2, 3, 4, 5, 6], 0).astype(np.int8)
    return bits.reshape(N, k), centre.reshape(N, k, m), radius.reshape(N, k, m), reason
