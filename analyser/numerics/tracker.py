"""Path tracking for a parametric polynomial system P(z; c) = 0, compiled once per system.

`ParametricSystem(unknowns, parameters, equations, label)` takes m sympy equations,
polynomial in the m unknowns z and analytic in the k parameters c, and compiles (casadi
-> C, cached on disk by ``key``) the evaluation of P, J = dP/dz and dP/dt along a segment
c(t) = c0 + t dc, the equations' length scale of each unknown, and the tracker loop of
`analyser.numerics.tracker_c` over batches of paths. Complex numbers are split into real
and imaginary parts (casadi has none). Without a compiler, the same algorithm runs on
casadi's virtual machine (`analyser.numerics.tracker_vm`).

The length scale. At a point z, unknown j has the length scale

    L_j = min_i |P_i| / |dP_i/dz_j|     (magnitudes: sums of absolute values of terms),

how far z_j moves before equation i changes by its own size; it has the units of z_j and
does not change when an equation is multiplied by a constant. Every distance between
points is measured in it (`RELATIVE_TOLERANCES` of `analyser.numerics.dkm` says which).
The tracker's corrections are relative to S_j + |z_j|, S the length scale at the start
points, and a path diverges where |z_j| exceeds ``divergence`` S_j.
"""

from __future__ import annotations

import ctypes
from dataclasses import astuple, dataclass

import casadi as ca
import numpy as np
import sympy as sp

from .ccompile import threads
from .codegen import BatchFunction, build_library
from .tracker_c import runtime
from .tracker_vm import fan_vm, track_paths_vm
from .translate import Complex, to_casadi_complex, to_casadi_magnitude

__all__ = ["ParametricSystem", "TrackerOptions", "DEFAULT_TRACKER", "FAST_TRACKER", "CONSERVATIVE_TRACKER",
           "Fan"]


@dataclass(frozen=True)
class TrackerOptions:
    """Step control of the path tracker (t runs from 0 to 1)."""
    initial_step: float = 0.1
    max_step: float = 0.5
    min_step: float = 1e-9
    predictor_tol: float = 3e-3     # first Newton correction, relative to S_j + |z_j|
    divergence: float = 1e8         # |z_j| / S_j beyond which a path is at infinity
    max_iterations: int = 4000
    noise: float = 1e-10            # a second correction below this is rounding (ill-conditioned points)

    def array(self) -> np.ndarray:
        return np.array(astuple(self), dtype=float)


# Path jumping that loses a solution makes two paths end together, which `fan` detects and
# tracks again with the retry options; the second Newton correction must contract tenfold.
# From a start near each joint vector's cell of the box (`analyser.numerics.homotopy`) a step
# of the whole segment often passes: 1.7 steps per path for the 3-RPR with the default options.
DEFAULT_TRACKER = TrackerOptions(initial_step=1.0, max_step=1.0, predictor_tol=1e-2)
FAST_TRACKER = TrackerOptions(initial_step=1.0, max_step=1.0, predictor_tol=3e-2)
CONSERVATIVE_TRACKER = TrackerOptions(initial_step=0.01, max_step=0.02, predictor_tol=1e-4)


@dataclass(frozen=True)
class Fan:
    """Start solutions tracked to N targets, k paths each.

    z : (N, k, m) complex endpoints; status : (N, k) int8 (0 reached t = 1, 1 diverged,
    2 step size too small, 3 too small after t = 0.9: a singular endpoint); scale : (N, k, m)
    length scales at the endpoints; imag : (N, k) the largest |Im z_j| / L_j of each endpoint
    (inf where undefined); retried : (N,) bool, the target's paths collided and
    were tracked again with the retry options; failed : (N,) bool, a path with a non-real
    end collided again, or failed early (a path failure); double : (N,) bool, two real
    endpoints still agree (a real double point: the target is singular); steps : the
    number of predictor-corrector steps taken.
    """
    z: np.ndarray
    status: np.ndarray
    scale: np.ndarray
    retried: np.ndarray
    failed: np.ndarray
    double: np.ndarray
    steps: int
    imag: np.ndarray


def _flat(M):
    """Row-major flattening of a dense matrix."""
    return ca.reshape(ca.densify(M).T, -1, 1)


class ParametricSystem:
    """P(z; c) = 0, compiled for tracking (see the module docstring).

    Attributes
    ----------
    m, k : the number of unknowns and of (complex) parameters.
    eval : BatchFunction (Z (2m), C (4k), t) -> (P (2m), J (2 m^2), dP/dt (2m)) along c0 + t dc.
    compiled : True when the loop runs as compiled C.
    """

    def __init__(self, unknowns, parameters, equations, label: str, key: str | None = None):
        self.unknowns, self.parameters, self.equations = tuple(unknowns), tuple(parameters), tuple(equations)
        m, k = self.m, self.k = len(unknowns), len(parameters)
        Z, Cp = ca.SX.sym("Z", 2 * m), ca.SX.sym("Cp", 2 * k)
        env = {**{u: Complex(Z[j], Z[m + j]) for j, u in enumerate(unknowns)},
               **{p: Complex(Cp[j], Cp[k + j]) for j, p in enumerate(parameters)}}
        P = [to_casadi_complex(e, env) for e in equations]
        base = ca.Function("P", [Z, Cp], [ca.vertcat(*[p.re for p in P], *[p.im for p in P])])
        C, t = ca.SX.sym("C", 4 * k), ca.SX.sym("t")
        Zs = ca.SX.sym("Zs", 2 * m)
        Pv = base(Zs, ca.vertcat(C[:k] + t * C[2 * k:3 * k], C[k:2 * k] + t * C[3 * k:]))
        # P is holomorphic in z: its complex derivative is d(Re P)/d(Re z) + i d(Im P)/d(Re z)
        J = ca.vertcat(_flat(ca.jacobian(Pv[:m], Zs[:m])), _flat(ca.jacobian(Pv[m:], Zs[:m])))
        name = label.replace("-", "_")
        eval_fun = ca.Function(f"{name}_eval", [Zs, C, t], [ca.densify(Pv), ca.densify(J),
                                                              ca.densify(ca.jacobian(Pv, t))])
        scale_fun = ca.Function(f"{name}_scale", [Z, Cp], [self._length_scales(equations, env, Z, Cp)])
        self._functions = (eval_fun, scale_fun)
        sizes = {s: max(getattr(f, s)() for f in self._functions) for s in ("sz_arg", "sz_res", "sz_iw", "sz_w")}
        extra = runtime(m, k, eval_fun.name(), scale_fun.name(), sizes)
        lib = build_library(list(self._functions), f"track_{name}", key=key, extra_source=extra)
        self.eval, self._scale = (BatchFunction(f, lib) for f in self._functions)
        self.compiled = lib is not None
        self._lib = lib
        if lib is not None:
            vp, ll, d, i = ctypes.c_void_p, ctypes.c_longlong, ctypes.c_double, ctypes.c_int
            for fname, types in (("track_paths", [vp, vp, ll, vp, vp, vp, vp, vp, i]),
                                 ("fan", [vp, ll, vp, vp, vp, ll, vp, vp, vp, d, d, vp, vp, vp, vp, vp, vp, vp, i])):
                getattr(lib, fname).restype = ctypes.c_int
                getattr(lib, fname).argtypes = types
        self.last_steps = 0

    def _length_scales(self, equations, env, Z, Cp):
        m, k = self.m, self.k
        absolute = {**{u: ca.sqrt(Z[j] ** 2 + Z[m + j] ** 2) for j, u in enumerate(self.unknowns)},
                    **{p: ca.sqrt(Cp[j] ** 2 + Cp[k + j] ** 2) for j, p in enumerate(self.parameters)}}

        def cabs(node):
            v = to_casadi_complex(node, env)
            return ca.sqrt(v.re ** 2 + v.im ** 2)

        mags = [to_casadi_magnitude(e, absolute, cabs) for e in equations]
        out = []
        for u in self.unknowns:
            L = ca.SX(np.inf)
            for e, mag in zip(equations, mags):
                d = sp.diff(e, u)
                if d != 0:
                    L = ca.fmin(L, mag / to_casadi_magnitude(d, absolute, cabs))
            out.append(L)
        return ca.densify(ca.vertcat(*out))

    # --- on batches --------------------------------------------------------------------
    def scale(self, z: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Length scales (P, m) of the unknowns at points z (P, m) and parameters c (P, k), complex."""
        z, c = np.atleast_2d(z), np.broadcast_to(np.atleast_2d(c), (len(np.atleast_2d(z)), self.k))
        with np.errstate(divide="ignore", invalid="ignore"):
            return self._scale(_split(z), _split(c))[0]

    def values(self, z: np.ndarray, c: np.ndarray) -> np.ndarray:
        """P(z; c), complex (P, m), at points z (P, m) and parameters c (P, k) or (k,)."""
        z = np.atleast_2d(z)
        C = np.concatenate([_split(np.broadcast_to(c, (len(z), self.k))), np.zeros((len(z), 2 * self.k))], axis=1)
        P = self.eval(_split(z), C, np.zeros(len(z)))[0]
        return P[:, :self.m] + 1j * P[:, self.m:]

    def residual(self, z: np.ndarray, c: np.ndarray) -> np.ndarray:
        """max |P(z; c)| per row, (P,)."""
        return np.abs(self.values(z, c)).max(axis=1)

    def track(self, z0: np.ndarray, c0: np.ndarray, c1: np.ndarray, options: TrackerOptions,
              scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Track P paths of P(z; (1 - t) c0 + t c1) = 0 from z0 at t = 0 to t = 1.

        Parameters
        ----------
        z0 : (P, m) complex start points.
        c0, c1 : (P, k) complex parameters at the ends of each path's segment (broadcast).
        options : step control.
        scale : (m,) the length scale S of the unknowns.

        Returns
        -------
        z : (P, m) complex endpoints (the last point reached for failed paths).
        status : (P,) int8, as in `Fan`.
        """
        z0 = np.atleast_2d(z0)
        P = len(z0)
        c0 = np.broadcast_to(c0, (P, self.k))
        C = np.ascontiguousarray(np.concatenate([_split(c0), _split(np.broadcast_to(c1, (P, self.k)) - c0)], axis=1))
        Z0 = np.ascontiguousarray(_split(z0))
        S = np.ascontiguousarray(scale, dtype=float)
        if self._lib is None:
            Z, status, self.last_steps = track_paths_vm(self, Z0, C, options, S)
        else:
            Z, status, steps = np.empty_like(Z0), np.empty(P, dtype=np.int8), ctypes.c_longlong(0)
            opt = options.array()  # kept alive through the call
            self._lib.track_paths(*_ptrs(Z0, C), P, *_ptrs(opt, S, Z, status),
                                  ctypes.addressof(steps), threads() if P >= 64 else 1)
            self.last_steps = steps.value
        return _join(Z), status

    def fan(self, start: np.ndarray, c_start: np.ndarray, targets: np.ndarray, options: TrackerOptions,
            retry: TrackerOptions, scale: np.ndarray, same_tol: float, real_tol: float,
            cell: np.ndarray | None = None) -> Fan:
        """Start solutions tracked to each target (N, k_par): `Fan` of k paths per target.

        ``start`` holds k solutions (k, m) at the parameters ``c_start`` (k_par,), or C such sets
        (C, k, m) at (C, k_par), target i then starting from set ``cell[i]``. Targets whose paths
        collide (two endpoints agree to ``same_tol`` times their length scales; an endpoint is
        real when its imaginary parts are within ``real_tol`` times them), or fail early, are
        tracked again with ``retry``.
        """
        start = np.asarray(start)
        sets = start[None] if start.ndim == 2 else start
        cs_all = np.atleast_2d(np.asarray(c_start, dtype=complex))
        k = sets.shape[1]
        N = len(targets)
        cell = np.zeros(N, dtype=np.int64) if cell is None else np.ascontiguousarray(cell, dtype=np.int64)
        S0 = np.ascontiguousarray(_split(sets))
        cs = np.ascontiguousarray(_split(cs_all))
        T = np.ascontiguousarray(_split(np.asarray(targets, dtype=complex)))
        S = np.ascontiguousarray(scale, dtype=float)
        if self._lib is None:
            z, status, L, retried, failed, steps = fan_vm(self, S0, cs, cell, T, options, retry, S, same_tol, real_tol)
            self.last_steps = steps
            with np.errstate(divide="ignore", invalid="ignore"):
                imag = np.max(np.abs(z.imag) / L, axis=2, initial=0.0)
            return Fan(z, status, L, retried, (failed & 1) > 0, (failed & 2) > 0, steps,
                       np.where(np.isnan(imag), np.inf, imag))
        Z = np.empty((N, k, self.m), dtype=complex)
        status = np.empty((N, k), dtype=np.int8)
        L, imag = np.empty((N, k, self.m)), np.empty((N, k))
        retried, failed = np.empty(N, dtype=np.int8), np.empty(N, dtype=np.int8)
        steps = ctypes.c_longlong(0)
        o1, o2 = options.array(), retry.array()  # kept alive through the call
        self._lib.fan(S0.ctypes.data, k, cs.ctypes.data, cell.ctypes.data, T.ctypes.data, N,
                      *_ptrs(o1, o2, S), same_tol, real_tol,
                      *_ptrs(Z, status, L, imag, retried, failed), ctypes.addressof(steps),
                      threads() if N >= 16 else 1)
        self.last_steps = steps.value
        return Fan(z=Z, status=status, scale=L, retried=retried.astype(bool), failed=(failed & 1) > 0,
                   double=(failed & 2) > 0, steps=steps.value, imag=imag)


def _split(z: np.ndarray) -> np.ndarray:
    """Complex (..., m) -> real (..., 2m): real parts, then imaginary parts."""
    z = np.asarray(z)
    return np.concatenate([z.real, z.imag], axis=-1).astype(float)


def _join(Z: np.ndarray) -> np.ndarray:
    m = Z.shape[-1] // 2
    return Z[..., :m] + 1j * Z[..., m:]


def _ptrs(*arrays):
    return [a.ctypes.data for a in arrays]
