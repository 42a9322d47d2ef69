"""The path tracker without a C compiler: the algorithm of `analyser.numerics.tracker_c` on
casadi's virtual machine, one vectorised numpy pass per step over all running paths.

The predictor-corrector step is one casadi graph (its linear solves by Gaussian elimination
with the same pivoting as the C code) evaluated over the batch; step control and collision
detection are numpy. Slower than the compiled loop, the same numbers up to rounding.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .codegen import BatchFunction
from .translate import Complex

__all__ = ["track_paths_vm", "fan_vm", "csolve_graph"]


def csolve_graph(Jr, Ji, br, bi):
    """Solve the complex system (Jr + i Ji) x = br + i bi in a casadi graph: Gaussian elimination
    with partial pivoting, the first row of largest modulus chosen by 0/1 indicator weights
    (casadi graphs have no branches)."""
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


def _step_functions(eval_fun: ca.Function, m: int, k: int) -> tuple[ca.Function, ca.Function]:
    """The C code's `velocity`, `step` and `correct` as casadi graphs: (Z, t, C) -> dz/dt; (Z, k1,
    (t, h), C, S) -> (the point at t + h after an RK4 predictor and two Newton corrections, the
    velocity from the last correction's Jacobian, the corrections' sizes relative to S + |z|);
    (Z, t, C) -> Z after two Newton corrections at t."""
    Z, K1, th, C, S = (ca.SX.sym(nm, size) for nm, size in (("Z", 2 * m), ("K1", 2 * m), ("th", 2),
                                                              ("C", 4 * k), ("S", m)))
    t, h = th[0], th[1]

    def parts(ar, ai, tau):
        P, J, Pt = eval_fun(ca.vertcat(ar, ai), C, tau)
        return P, ca.reshape(J[:m * m], m, m).T, ca.reshape(J[m * m:], m, m).T, Pt

    def velocity(ar, ai, tau):
        _, Jr, Ji, Pt = parts(ar, ai, tau)
        return csolve_graph(Jr, Ji, -Pt[:m], -Pt[m:])

    def rel(dr, di, pr, pi):
        return ca.mmax(ca.fmax(ca.fabs(dr), ca.fabs(di)) / (S + ca.fmax(ca.fabs(pr), ca.fabs(pi))))

    zr, zi = Z[:m], Z[m:]
    k1 = (K1[:m], K1[m:])
    k2 = velocity(zr + h / 2 * k1[0], zi + h / 2 * k1[1], t + h / 2)
    k3 = velocity(zr + h / 2 * k2[0], zi + h / 2 * k2[1], t + h / 2)
    k4 = velocity(zr + h * k3[0], zi + h * k3[1], t + h)
    pr = zr + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
    pi = zi + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    P, Jr, Ji, _ = parts(pr, pi, t + h)
    dr, di = csolve_graph(Jr, Ji, -P[:m], -P[m:])
    pr, pi = pr + dr, pi + di
    r1 = rel(dr, di, pr, pi)
    P, Jr, Ji, Pt = parts(pr, pi, t + h)
    dr, di = csolve_graph(Jr, Ji, -P[:m], -P[m:])
    vr, vi = csolve_graph(Jr, Ji, -Pt[:m], -Pt[m:])
    pr, pi = pr + dr, pi + di
    r2 = rel(dr, di, pr, pi)
    tau = ca.SX.sym("tau")
    v = velocity(zr, zi, tau)
    cr, cim = zr, zi
    for _ in range(2):
        P, Jr, Ji, _ = parts(cr, cim, tau)
        dr, di = csolve_graph(Jr, Ji, -P[:m], -P[m:])
        cr, cim = cr + dr, cim + di
    return (ca.Function("track_velocity", [Z, tau, C], [ca.densify(ca.vertcat(*v))]),
            ca.Function("track_step", [Z, K1, th, C, S], [ca.densify(ca.vertcat(pr, pi)),
                                                          ca.densify(ca.vertcat(vr, vi)),
                                                          ca.densify(ca.vertcat(r1, r2))]),
            ca.Function("track_correct", [Z, tau, C], [ca.densify(ca.vertcat(cr, cim))]))


def _steppers(system) -> tuple[BatchFunction, BatchFunction, BatchFunction]:
    if getattr(system, "_vm_step", None) is None:
        system._vm_step = tuple(BatchFunction(f, None)
                                for f in _step_functions(system._functions[0], system.m, system.k))
    return system._vm_step


def track_paths_vm(system, Z0: np.ndarray, C: np.ndarray, options, S: np.ndarray):
    """Paths from Z0 (P, 2m) along the segments C (P, 4k): (endpoints (P, 2m), statuses (P,), steps)."""
    velocity, step, correct = _steppers(system)
    P, m = len(Z0), system.m
    Z = Z0.copy()
    K1 = velocity(Z, np.zeros(P), C)[0]
    t, h = np.zeros(P), np.full(P, options.initial_step)
    streak = np.zeros(P, dtype=np.int8)
    status = np.full(P, -1, dtype=np.int8)
    active = np.arange(P)
    steps = 0
    for _ in range(options.max_iterations):
        if active.size == 0:
            break
        a = active
        hh = np.minimum(h[a], 1.0 - t[a])
        Zn, K1n, r = step(Z[a], K1[a], np.stack([t[a], hh], axis=1), C[a], S[None])
        steps += a.size
        ok = (r[:, 0] < options.predictor_tol) & ((r[:, 1] < 0.1 * r[:, 0]) | (r[:, 1] < options.noise))
        acc, rej = a[ok], a[~ok]
        Z[acc], K1[acc] = Zn[ok], K1n[ok]
        t[acc] += hh[ok]
        streak[acc] += 1
        grow = acc[streak[acc] >= 3]
        h[grow] = np.minimum(2 * h[grow], options.max_step)
        streak[grow] = 0
        h[rej] /= 2
        streak[rej] = 0
        status[rej[h[rej] < options.min_step]] = 2
        big = (np.maximum(np.abs(Zn[ok, :m]), np.abs(Zn[ok, m:])) / S).max(axis=1) > options.divergence
        status[acc[big]] = 1
        status[acc[(t[acc] >= 1.0) & (status[acc] < 0)]] = 0
        active = a[status[a] < 0]
    status[status < 0] = 2
    status[(status == 2) & (t > 0.9)] = 3
    done = np.flatnonzero(status == 0)
    if done.size:  # the endpoint's polish: two Newton corrections at t = 1
        Z[done] = correct(Z[done], np.ones(done.size), C[done])[0]
    return Z, status, steps


def collisions(Z: np.ndarray, status: np.ndarray, L: np.ndarray, same_tol: float, real_tol: float) -> np.ndarray:
    """(N,) int8, the bits of the C code's `collided`: endpoints Z (N, k, 2m), statuses (N, k), scales L (N, k, m)."""
    m = L.shape[2]
    re, im = Z[..., :m], Z[..., m:]
    d = np.maximum(np.abs(re[:, :, None] - re[:, None]), np.abs(im[:, :, None] - im[:, None]))
    same = (d <= same_tol * L[:, :, None]).all(axis=3)
    done = status == 0
    real = (np.abs(im) <= real_tol * L).all(axis=2)
    k = Z.shape[1]
    pair = same & done[:, :, None] & done[:, None, :] & np.triu(np.ones((k, k), dtype=bool), 1)[None]
    bad = (pair & ~real[:, :, None]).any(axis=(1, 2)) | (status == 2).any(axis=1)
    double = (pair & real[:, :, None]).any(axis=(1, 2))
    return (bad.astype(np.int8) | (double.astype(np.int8) << 1)).astype(np.int8)


def fan_vm(system, S0, cs, cell, T, options, retry, S, same_tol, real_tol):
    """`ParametricSystem.fan` on the virtual machine (the same arguments, split complex: start
    sets S0 (C, k, 2m) at cs (C, 2 k_par), target i from set cell[i]): the fields of a `Fan`
    (endpoints, statuses, scales, retried, failed, steps)."""
    k, N, m = S0.shape[1], len(T), system.m

    def run(rows, opts):
        n = len(rows)
        Z0 = S0[cell[rows]].reshape(n * k, 2 * m)
        c0 = np.repeat(cs[cell[rows]], k, axis=0)
        C = np.concatenate([c0, np.repeat(T[rows], k, axis=0) - c0], axis=1)
        Z, st, steps = track_paths_vm(system, Z0, np.ascontiguousarray(C), opts, S)
        with np.errstate(divide="ignore", invalid="ignore"):
            L = system._scale(Z, np.repeat(T[rows], k, axis=0))[0]
        return Z.reshape(n, k, 2 * m), st.reshape(n, k), L.reshape(n, k, m), steps

    Z, status, L, steps = run(np.arange(N), options)
    retried = collisions(Z, status, L, same_tol, real_tol) != 0
    failed = np.zeros(N, dtype=np.int8)
    again = np.flatnonzero(retried)
    if again.size:
        Z[again], status[again], L[again], more = run(again, retry)
        steps += more
        failed[again] = collisions(Z[again], status[again], L[again], same_tol, real_tol)
    return Z[..., :m] + 1j * Z[..., m:], status, L, retried, failed, steps
