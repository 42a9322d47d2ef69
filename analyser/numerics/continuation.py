"""Batched continuation of direct-kinematic solutions along straight joint-space segments.

`continue_along(kin, q0, q1, X0)` follows each solution X0[i] of F(q0[i], .) = 0 along the
segment from q0[i] to q1[i] in equal steps, each a tangent predictor (dX/dq = -A^-1 B) and
three Newton steps, two steps per compiled call (`Kinematics.corrector`), all rows at once. A
step converges when its last Newton step is below LAST_STEP_TOL and a tenth of its first;
rows that fail at some step are retried with twice as many steps, up to ``max_refinements``
times; what still fails is
reported, never silently accepted. A segment whose end has det A of the other sign than its
start crossed the singular surface (the solution merged with another): CROSSED, which is
what a caller tracking across a sheet of g(S) wants to know.

The caller guarantees the segment meets no singular value (both ends in clean joint cells
of one domain, the segment inside them) where it needs the continuation to be safe.
"""

from __future__ import annotations

import numpy as np

from .kinematics import Kinematics
from .tolerances import CONTRACTION, LAST_STEP_TOL  # noqa: F401  (documented there)

__all__ = ["continue_along", "CONVERGED", "FAILED", "CROSSED"]

CONVERGED, FAILED, CROSSED = 0, 1, 2


def _run(kin: Kinematics, q0, q1, X0, pieces: int):
    """``pieces`` equal parts from q0 to q1, each continued by one compiled call (two steps)."""
    X = X0.copy()
    status = np.full(len(X), CONVERGED, dtype=np.int8)
    sign0 = None
    dq = (q1 - q0) / pieces
    alive = np.arange(len(X))
    for k in range(pieces):
        if alive.size == 0:
            break
        qa = q0[alive] + k * dq[alive] if k else q0[alive]
        qb = q1[alive] if k == pieces - 1 else qa + dq[alive]
        Xn, bad, d0, d1 = kin.corrector(qa, qb, X[alive])
        if sign0 is None:
            sign0 = np.sign(d0)   # det A at (q0, X0)
        ok = bad <= 1.0           # False for NaN
        X[alive[ok]] = Xn[ok]
        status[alive[~ok]] = FAILED
        if k == pieces - 1:
            crossed = ok & (np.sign(d1) != sign0)
            status[alive[crossed]] = CROSSED
        sign0 = sign0[ok]
        alive = alive[ok]
    return X, status


def continue_along(kin: Kinematics, q0: np.ndarray, q1: np.ndarray, X0: np.ndarray, steps: int = 1,
                   max_refinements: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Follow the solutions X0 (M, n) of F(q0, .) = 0 along the segments q0 -> q1 (M, n).

    Returns the poses at q1 (M, n) and a status per row: CONVERGED, FAILED (the corrector did
    not converge even with 2^max_refinements times more steps) or CROSSED (det A changed sign:
    the solution met the singular surface; its pose is the last one before).
    """
    q0, q1, X0 = (np.asarray(a, dtype=float) for a in (q0, q1, X0))
    X = X0.copy()
    status = np.full(len(X0), FAILED, dtype=np.int8)
    fine = np.flatnonzero(np.isfinite(X0).all(axis=1) & np.isfinite(q0).all(axis=1) & np.isfinite(q1).all(axis=1))
    X[fine], status[fine] = _run(kin, q0[fine], q1[fine], X0[fine], steps)
    X[status == FAILED] = X0[status == FAILED]
    for r in range(max_refinements):
        redo = fine[status[fine] == FAILED]
        if redo.size == 0:
            break
        X[redo], status[redo] = _run(kin, q0[redo], q1[redo], X0[redo], steps << (r + 1))
    return X, status
