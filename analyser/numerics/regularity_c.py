"""The mean-value determinant test (`analyser.numerics.regularity.mean_value_sign`) compiled to C.

The same interval operations in the same order as the numpy version (the interval runtime
of `analyser.numerics.interval_c`: outward rounding by one ulp, signs kept), so that the two
give the same signs bit for bit; the numpy version is the fallback where no compiler is found.
"""

from __future__ import annotations

import ctypes
from functools import lru_cache

import numpy as np

from .ccompile import compile_c, threads
from .interval_c import RUNTIME

__all__ = ["mean_value_sign_c"]

SOURCE = RUNTIME + r"""
#define MAXN 4
static inline I I_neg(I a) { return iv(-a.h, -a.l); }

/* det of the m x m minor of M (n x n, row-major) on rows r[0..m-1] and columns c[0..m-1]: Laplace
   expansion along its first row, as regularity._interval_det */
static I minor_det(const I* M, int n, const int* r, const int* c, int m) {
  if (m == 0) return iv(1.0, 1.0);
  if (m == 1) return M[r[0] * n + c[0]];
  I out = iv(0.0, 0.0);
  int cc[MAXN];
  for (int j = 0; j < m; ++j) {
    int t = 0;
    for (int b = 0; b < m; ++b) if (b != j) cc[t++] = c[b];
    I cof = minor_det(M, n, r + 1, cc, m - 1);
    if (j % 2) cof = I_neg(cof);
    I p = I_mul(M[r[0] * n + c[j]], cof);
    out = j == 0 ? p : I_add(out, p);
  }
  return out;
}

/* the cofactor (i, j) of M, as regularity.interval_cofactors */
static I cofactor(const I* M, int n, int i, int j) {
  int r[MAXN], c[MAXN], t = 0, u = 0;
  for (int a = 0; a < n; ++a) if (a != i) r[t++] = a;
  for (int b = 0; b < n; ++b) if (b != j) c[u++] = b;
  I d = minor_det(M, n, r, c, n - 1);
  return (i + j) % 2 ? I_neg(d) : d;
}

int mean_value_sign(int n, int k, long long N, const double* cl, const double* ch, const double* el,
                    const double* eh, const double* gl, const double* gh, const double* lo, const double* hi,
                    signed char* out, int nthreads) {
  long long p;
  #pragma omp parallel for num_threads(nthreads) schedule(static)
  for (p = 0; p < N; ++p) {
    I C[MAXN * MAXN], E[MAXN * MAXN], cof[MAXN * MAXN];
    int all[MAXN];
    for (int a = 0; a < n * n; ++a) {
      C[a] = iv(cl[p * n * n + a], ch[p * n * n + a]);
      E[a] = iv(el[p * n * n + a], eh[p * n * n + a]);
    }
    for (int a = 0; a < n; ++a) all[a] = a;
    I det = minor_det(C, n, all, all, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) cof[i * n + j] = cofactor(E, n, i, j);
    for (int l = 0; l < k; ++l) {
      double c = (lo[p * k + l] + hi[p * k + l]) / 2;
      I off = iv(DN(lo[p * k + l] - c), UP(hi[p * k + l] - c));
      I slope = iv(0.0, 0.0);
      for (int a = 0; a < n * n; ++a) {
        long long at = (p * n * n + a) * k + l;
        I t = I_mul(cof[a], iv(gl[at], gh[at]));
        slope = a == 0 ? t : I_add(slope, t);
      }
      det = I_add(det, I_mul(slope, off));
    }
    out[p] = det.l > 0 ? 1 : det.h < 0 ? -1 : 0;
  }
  return 0;
}
"""


@lru_cache(maxsize=1)
def _library():
    lib = compile_c(SOURCE, "regularity")
    if lib is None:
        return None
    lib.mean_value_sign.restype = ctypes.c_int
    lib.mean_value_sign.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_longlong] + [ctypes.c_void_p] * 9 \
        + [ctypes.c_int]
    return lib


def mean_value_sign_c(centre: tuple, entries: tuple, gradients: tuple, lo: np.ndarray, hi: np.ndarray):
    """`mean_value_sign` compiled (same arguments, same signs), or None without a compiler."""
    lib = _library()
    if lib is None:
        return None
    N, n, _ = centre[0].shape
    k = lo.shape[1]
    if n > 4 or any(a.shape != (N, n, n) for a in (*centre, *entries)) \
            or any(a.shape != (N, n, n, k) for a in gradients) or hi.shape != (N, k):
        return None   # the numpy version (which says what is wrong with the shapes)
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (*centre, *entries, *gradients, lo, hi)]
    out = np.zeros(N, dtype=np.int8)
    if N:
        lib.mean_value_sign(n, k, N, *(a.ctypes.data for a in arrays), out.ctypes.data,
                            threads() if N >= 4096 else 1)
    return out
