"""Condition numbers of many small square matrices at once, compiled.

`condition_numbers(A)` returns sigma_max / sigma_min of each matrix of an (N, n, n) array (the
2-norm condition number, inf for a singular or non-finite matrix), as numpy's
``np.linalg.cond`` does, but with a one-sided Jacobi SVD (Hestenes 1958) in C over the batch:
numpy calls LAPACK once per matrix, which costs about a microsecond each for 3 x 3 matrices.
Without a compiler numpy's is used. The two agree to rounding (a test compares them).
"""

from __future__ import annotations

import ctypes

import numpy as np

from .ccompile import compile_c, threads

__all__ = ["condition_numbers"]

_SOURCE = r"""
#include <math.h>
/* one-sided Jacobi: rotate pairs of columns of U (n x n, row-major) until they are orthogonal;
   the singular values are then the column norms */
static double cond_one(const double* A, int n) {
  double U[%(n)d * %(n)d];
  int i, j, k, sweep;
  for (i = 0; i < n * n; ++i) { U[i] = A[i]; if (!isfinite(U[i])) return INFINITY; }
  for (sweep = 0; sweep < 60; ++sweep) {
    double off = 0;
    for (j = 0; j < n - 1; ++j) for (k = j + 1; k < n; ++k) {
      double a = 0, b = 0, c = 0;
      for (i = 0; i < n; ++i) { double x = U[i * n + j], y = U[i * n + k]; a += x * x; b += y * y; c += x * y; }
      if (c == 0 || fabs(c) <= 1e-15 * sqrt(a * b)) continue;
      off = fmax(off, fabs(c) / sqrt(a * b));
      double zeta = (b - a) / (2 * c);
      double t = (zeta >= 0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1 + zeta * zeta));
      double cs = 1 / sqrt(1 + t * t), sn = cs * t;
      for (i = 0; i < n; ++i) {
        double x = U[i * n + j], y = U[i * n + k];
        U[i * n + j] = cs * x - sn * y; U[i * n + k] = sn * x + cs * y;
      }
    }
    if (off <= 1e-15) break;
  }
  double smax = 0, smin = INFINITY;
  for (j = 0; j < n; ++j) {
    double s = 0;
    for (i = 0; i < n; ++i) s += U[i * n + j] * U[i * n + j];
    s = sqrt(s);
    smax = fmax(smax, s); smin = fmin(smin, s);
  }
  return smin > 0 ? smax / smin : INFINITY;
}

int conditions(const double* A, long long N, double* out, int nthreads) {
  long long r;
  #pragma omp parallel for num_threads(nthreads) schedule(static)
  for (r = 0; r < N; ++r) out[r] = cond_one(A + r * %(n)d * %(n)d, %(n)d);
  return 0;
}
"""

_LIBRARIES: dict[int, object] = {}


def _library(n: int):
    if n not in _LIBRARIES:
        lib = compile_c(_SOURCE % dict(n=n), f"conditions{n}")
        if lib is not None:
            lib.conditions.restype = ctypes.c_int
            lib.conditions.argtypes = [ctypes.c_void_p, ctypes.c_longlong, ctypes.c_void_p, ctypes.c_int]
        _LIBRARIES[n] = lib
    return _LIBRARIES[n]


def condition_numbers(A: np.ndarray) -> np.ndarray:
    """(N,) the 2-norm condition number of each matrix of A (N, n, n); inf where singular."""
    A = np.ascontiguousarray(A, dtype=float)
    N, n = len(A), A.shape[-1] if A.ndim == 3 else 0
    if N == 0:
        return np.empty(0)
    lib = _library(n)
    if lib is None:
        good = np.isfinite(A).all(axis=(1, 2))
        out = np.full(N, np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[good] = np.linalg.cond(A[good])
        return np.where(np.isfinite(out), out, np.inf)
    out = np.empty(N)
    lib.conditions(A.ctypes.data, N, out.ctypes.data, threads() if N >= 4096 else 1)
    return out
