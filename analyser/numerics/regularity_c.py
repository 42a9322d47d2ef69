"""The determinant tests of `analyser.numerics.regularity` compiled to C: the regularity test
(`regular_sign`), the mean-value test (`mean_value_sign`), and both as `SignEnclosure` runs them
on an interval function's outputs as they are (`matrix_signs_c`: no gathering of the entries,
centres and gradients, which took as long as the tests in numpy).

The same operations in the same order as the numpy versions (the interval runtime of
`analyser.numerics.interval_c`: outward rounding by one ulp, signs kept; the regularity test's
determinant, cofactors and inverse by the Laplace expansion in double arithmetic), so that
the two give the same signs bit for bit; the numpy versions are the fallback where no
compiler is found.
"""

from __future__ import annotations

import ctypes
from functools import lru_cache

import numpy as np

from .ccompile import compile_c, threads
from .interval_c import RUNTIME

__all__ = ["mean_value_sign_c", "regular_sign_c", "matrix_signs_c", "MAXN"]

MAXN = 4   # the largest n compiled (the Laplace expansion: (n - 1)! products a cofactor; fixed-size arrays)

SOURCE = RUNTIME + r"""
#define MAXN MAXN_VALUE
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

/* the same on point matrices, in double arithmetic: as regularity._float_det and _float_cofactors */
static double fminor_det(const double* M, int n, const int* r, const int* c, int m) {
  if (m == 0) return 1.0;
  if (m == 1) return M[r[0] * n + c[0]];
  double out = 0.0;
  int cc[MAXN];
  for (int j = 0; j < m; ++j) {
    int t = 0;
    for (int b = 0; b < m; ++b) if (b != j) cc[t++] = c[b];
    double cof = fminor_det(M, n, r + 1, cc, m - 1);
    if (j % 2) cof = -cof;
    double p = M[r[0] * n + c[j]] * cof;
    out = j == 0 ? p : out + p;
  }
  return out;
}

static double fcofactor(const double* M, int n, int i, int j) {
  int r[MAXN], c[MAXN], t = 0, u = 0;
  for (int a = 0; a < n; ++a) if (a != i) r[t++] = a;
  for (int b = 0; b < n; ++b) if (b != j) c[u++] = b;
  double d = n > 1 ? fminor_det(M, n, r, c, n - 1) : 1.0;
  return (i + j) % 2 ? -d : d;
}

/* regularity.regular_sign of one interval matrix [l, h] (n x n, row-major), operation for operation:
   the norm || |I - C Mc| + |C| D ||_inf bounded above with outward rounding, [Mc - D, Mc + D]
   holding [l, h], and the sign of det Mc from its interval Laplace expansion */
static signed char regular_one(int n, const double* l, const double* h) {
  double Mc[MAXN * MAXN], D[MAXN * MAXN], C[MAXN * MAXN];
  I P[MAXN * MAXN];
  int all[MAXN];
  int finite = 1;
  for (int a = 0; a < n * n; ++a) {
    Mc[a] = (l[a] + h[a]) / 2;
    D[a] = NMAX(UP(h[a] - Mc[a]), UP(Mc[a] - l[a]));
    finite &= isfinite(Mc[a]) && isfinite(D[a]);
  }
  if (!finite) return 0;
  for (int a = 0; a < n; ++a) all[a] = a;
  double det = fminor_det(Mc, n, all, all, n), scale = 1.0;
  for (int i = 0; i < n; ++i) {
    double row = Mc[i * n] * Mc[i * n];
    for (int j = 1; j < n; ++j) row = row + Mc[i * n + j] * Mc[i * n + j];
    scale = i == 0 ? sqrt(row) : scale * sqrt(row);
  }
  if (!(fabs(det) > 1e-13 * scale)) return 0;   /* too near singular to precondition */
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) C[i * n + j] = fcofactor(Mc, n, j, i) / det;
  double norm = 0.0;
  for (int i = 0; i < n; ++i) {
    double total = 0.0;
    for (int j = 0; j < n; ++j) {
      /* sum_m C_im Mc_mj enclosed in [plo, phi] and sum_m |C_im| D_mj bounded above by sup: each
         product and sum rounded to nearest, then moved one ulp outward */
      double p = C[i * n] * Mc[j], plo = DN(p), phi = UP(p), sup = UP(fabs(C[i * n]) * D[j]);
      for (int m = 1; m < n; ++m) {
        p = C[i * n + m] * Mc[m * n + j];
        plo = DN(plo + DN(p));
        phi = UP(phi + UP(p));
        sup = UP(sup + UP(fabs(C[i * n + m]) * D[m * n + j]));
      }
      double delta = i == j ? 1.0 : 0.0;
      double e = UP(NMAX(fabs(DN(delta - phi)), fabs(UP(delta - plo))) + sup);
      total = j == 0 ? e : UP(total + e);
    }
    norm = i == 0 ? total : NMAX(norm, total);
  }
  if (!(norm < 1)) return 0;   /* NaN (an overflow) is not below 1 */
  for (int a = 0; a < n * n; ++a) P[a] = iv(Mc[a], Mc[a]);
  I d = minor_det(P, n, all, all, n);
  return d.l > 0 ? 1 : d.h < 0 ? -1 : 0;
}

int regular_sign(int n, long long N, const double* L, const double* H, signed char* out, int nthreads) {
  long long p;
  #pragma omp parallel for num_threads(nthreads) schedule(static)
  for (p = 0; p < N; ++p) out[p] = regular_one(n, L + p * n * n, H + p * n * n);
  return 0;
}

/* the mean-value test of one box: the entries at the centre (cl, ch) and over the box (el, eh),
   n * n each, and their gradients (gl, gh: entry a, axis l at a * k + l) over [lo, hi] (k axes) */
static signed char mean_value_one(int n, int k, const double* cl, const double* ch, const double* el,
                                  const double* eh, const double* gl, const double* gh, const double* lo,
                                  const double* hi) {
  I C[MAXN * MAXN], E[MAXN * MAXN], cof[MAXN * MAXN];
  int all[MAXN];
  for (int a = 0; a < n * n; ++a) {
    C[a] = iv(cl[a], ch[a]);
    E[a] = iv(el[a], eh[a]);
  }
  for (int a = 0; a < n; ++a) all[a] = a;
  I det = minor_det(C, n, all, all, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) cof[i * n + j] = cofactor(E, n, i, j);
  for (int l = 0; l < k; ++l) {
    double c = (lo[l] + hi[l]) / 2;
    I off = iv(DN(lo[l] - c), UP(hi[l] - c));
    I slope = iv(0.0, 0.0);
    for (int a = 0; a < n * n; ++a) {
      I t = I_mul(cof[a], iv(gl[a * k + l], gh[a * k + l]));
      slope = a == 0 ? t : I_add(slope, t);
    }
    det = I_add(det, I_mul(slope, off));
  }
  return det.l > 0 ? 1 : det.h < 0 ? -1 : 0;
}

int mean_value_sign(int n, int k, long long N, const double* cl, const double* ch, const double* el,
                    const double* eh, const double* gl, const double* gh, const double* lo, const double* hi,
                    signed char* out, int nthreads) {
  long long p;
  #pragma omp parallel for num_threads(nthreads) schedule(static)
  for (p = 0; p < N; ++p)
    out[p] = mean_value_one(n, k, cl + p * n * n, ch + p * n * n, el + p * n * n, eh + p * n * n,
                            gl + p * n * n * k, gh + p * n * n * k, lo + p * k, hi + p * k);
  return 0;
}

/* SignEnclosure's tests of one matrix on an interval function's outputs, without gathering them:
   its entries at columns o.. o + n*n - 1 of the enclosures (L, H: m per box), the regularity test, and
   where it leaves the sign undecided on a box where g is real (the columns c0.. m - 1 all > 0) and
   mean >= 0 (the entries' first row among the centred outputs, mc of them, with centres cl, ch and
   gradients gl, gh over k axes), the mean-value test */
int matrix_signs(int n, int k, long long N, const double* L, const double* H, int m, int o, int c0, int mean,
                 int mc, const double* cl, const double* ch, const double* gl, const double* gh,
                 const double* lo, const double* hi, signed char* out, int nthreads) {
  long long p;
  #pragma omp parallel for num_threads(nthreads) schedule(static)
  for (p = 0; p < N; ++p) {
    const double* l = L + p * m;
    const double* h = H + p * m;
    int ok = 1;
    for (int c = c0; c < m; ++c) ok &= l[c] > 0;
    signed char s = regular_one(n, l + o, h + o);
    if (s == 0 && ok && mean >= 0)
      s = mean_value_one(n, k, cl + p * mc + mean, ch + p * mc + mean, l + o, h + o,
                         gl + (p * mc + mean) * k, gh + (p * mc + mean) * k, lo + p * k, hi + p * k);
    out[p] = s;
  }
  return 0;
}
"""


SOURCE = SOURCE.replace("MAXN_VALUE", str(MAXN))


@lru_cache(maxsize=1)
def _library():
    lib = compile_c(SOURCE, "regularity")
    if lib is None:
        return None
    lib.mean_value_sign.restype = ctypes.c_int
    lib.mean_value_sign.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_longlong] + [ctypes.c_void_p] * 9 \
        + [ctypes.c_int]
    lib.regular_sign.restype = ctypes.c_int
    lib.regular_sign.argtypes = [ctypes.c_int, ctypes.c_longlong] + [ctypes.c_void_p] * 3 + [ctypes.c_int]
    lib.matrix_signs.restype = ctypes.c_int
    lib.matrix_signs.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_longlong, ctypes.c_void_p, ctypes.c_void_p] \
        + [ctypes.c_int] * 5 + [ctypes.c_void_p] * 7 + [ctypes.c_int]
    return lib


def _threads(N: int) -> int:
    return threads() if N >= 4096 else 1


def regular_sign_c(L: np.ndarray, H: np.ndarray):
    """`regular_sign` compiled (n <= 4; the same signs), or None without a compiler."""
    lib = _library()
    N, n, _ = L.shape
    if lib is None or n > MAXN or H.shape != (N, n, n) or L.shape != (N, n, n):
        return None
    L, H = np.ascontiguousarray(L, dtype=float), np.ascontiguousarray(H, dtype=float)
    out = np.zeros(N, dtype=np.int8)
    if N:
        lib.regular_sign(n, N, L.ctypes.data, H.ctypes.data, out.ctypes.data, _threads(N))
    return out


def matrix_signs_c(n: int, L: np.ndarray, H: np.ndarray, o: int, c0: int, derivatives, mean: int | None,
                   lo: np.ndarray, hi: np.ndarray):
    """`SignEnclosure`'s tests of the matrix whose n x n entries are the columns ``o`` onwards of the
    enclosures L, H (N, m) of an interval function's outputs: the regularity test, then where it
    leaves the sign undecided on a box where g is real (the columns ``c0`` onwards all > 0), the
    mean-value test on the entries' centres and gradients (``derivatives``: cL, cH (N, mc), gL, gH
    (N, mc, k)) from the centred output ``mean`` on (None: no mean-value test). Returns the signs,
    (N,) int8; None without a compiler."""
    lib = _library()
    if lib is None or n > MAXN:
        return None
    N, m = L.shape
    k = lo.shape[1]
    if H.shape != (N, m) or o + n * n > m or c0 > m or lo.shape != (N, k) or hi.shape != (N, k):
        raise ValueError(f"matrix_signs_c: {n} x {n} entries from column {o} and conditions from column {c0} "
                         f"of outputs {L.shape} / {H.shape}, boxes {lo.shape} / {hi.shape}")
    if derivatives is None or mean is None:
        e = np.zeros((N, 1))
        cl = ch = e
        gl = gh = np.zeros((N, 1, k))
        mean = -1
    else:
        cl, ch, gl, gh = derivatives
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (L, H, cl, ch, gl, gh, lo, hi)]
    mc = arrays[2].shape[1]
    if mean >= 0 and (mean + n * n > mc or ch.shape != cl.shape or gl.shape != (N, mc, k) or gh.shape != gl.shape):
        raise ValueError(f"matrix_signs_c: {n} x {n} centred entries from {mean} of centres {cl.shape} / {ch.shape}, "
                         f"gradients {gl.shape} / {gh.shape}")
    out = np.zeros(N, dtype=np.int8)
    if N:
        lib.matrix_signs(n, k, N, arrays[0].ctypes.data, arrays[1].ctypes.data, m, o, c0, mean, mc,
                         *(a.ctypes.data for a in arrays[2:]), out.ctypes.data, _threads(N))
    return out


def mean_value_sign_c(centre: tuple, entries: tuple, gradients: tuple, lo: np.ndarray, hi: np.ndarray):
    """`mean_value_sign` compiled (same arguments, same signs), or None without a compiler."""
    lib = _library()
    if lib is None:
        return None
    N, n, _ = centre[0].shape
    k = lo.shape[1]
    if n > MAXN or any(a.shape != (N, n, n) for a in (*centre, *entries)) \
            or any(a.shape != (N, n, n, k) for a in gradients) or hi.shape != (N, k):
        return None   # the numpy version (which says what is wrong with the shapes)
    arrays = [np.ascontiguousarray(a, dtype=float) for a in (*centre, *entries, *gradients, lo, hi)]
    out = np.zeros(N, dtype=np.int8)
    if N:
        lib.mean_value_sign(n, k, N, *(a.ctypes.data for a in arrays), out.ctypes.data, _threads(N))
    return out
