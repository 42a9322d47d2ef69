"""The Krawczyk operator in C, over complex interval boxes of unknowns and boxes of parameters.

The polynomial system G(z; q) and its Jacobian dG/dz are walked (after common-subexpression
elimination) with an operation set that writes rectangular complex interval arithmetic:
pairs of real intervals rounded outward by the runtime of `analyser.numerics.interval_c`,
so every value computed encloses every value the expression takes on the boxes. The
kernel `krawczyk` evaluates, per box,

    K = c - Y G(c, Q) + (I - Y J(Z, Q)) (Z - c),     Y = mid J(Z, Q)^-1 (floating point),

and reports whether K lies in the interior of Z (`analyser.numerics.certify`). The linear
algebra runs in midpoint-radius form in floating point, the radii enlarged by bounds on the
rounding errors of the sums (Higham 2002, section 3.1), in the real 2m x 2m form of the complex
matrices: about 2 microseconds a box for the 3-RPR, against 10 with interval operations. A function of
a parameter (sin q for a revolute actuator) is enclosed when its argument is real; on a
complex argument it counts as unbounded (the test then fails, it does not lie).
"""

from __future__ import annotations

import sympy as sp

from ..model.errors import RobotError
from .interval_c import RUNTIME, COps
from .interval import walk

__all__ = ["krawczyk_source"]

_COMPLEX = r"""
typedef struct { I re, im; } CI;
static inline CI ci(I re, I im) { CI r; r.re = re; r.im = im; return r; }
static inline I I_neg(I a) { return iv(-a.h, -a.l); }
static const double WHOLE_L = -INFINITY, WHOLE_H = INFINITY;
static inline CI CI_whole(void) { return ci(iv(WHOLE_L, WHOLE_H), iv(WHOLE_L, WHOLE_H)); }
static inline int CI_isreal(CI a) { return a.im.l == 0.0 && a.im.h == 0.0; }
static inline CI CI_real(I a) { return ci(a, iv(0.0, 0.0)); }
/* real values stay exactly real: an imaginary part [0, 0] is never rounded outward */
static inline CI CI_add(CI a, CI b) {
  return ci(I_add(a.re, b.re), (CI_isreal(a) && CI_isreal(b)) ? iv(0.0, 0.0) : I_add(a.im, b.im));
}
static inline CI CI_mul(CI a, CI b) {
  int ra = CI_isreal(a), rb = CI_isreal(b);
  if (ra && rb) return CI_real(I_mul(a.re, b.re));
  if (ra) return ci(I_mul(a.re, b.re), I_mul(a.re, b.im));
  if (rb) return ci(I_mul(a.re, b.re), I_mul(a.im, b.re));
  return ci(I_add(I_mul(a.re, b.re), I_neg(I_mul(a.im, b.im))), I_add(I_mul(a.re, b.im), I_mul(a.im, b.re)));
}
static inline CI CI_scale(double c, CI a) { return ci(I_scale(c, a.re), CI_isreal(a) ? iv(0.0, 0.0) : I_scale(c, a.im)); }
static inline CI CI_pow(CI a, int k) {
  if (CI_isreal(a)) return CI_real(I_pow(a.re, k));
  if (k < 0) return CI_whole();
  CI r = CI_real(iv(1.0, 1.0));
  while (k-- > 0) r = CI_mul(r, a);
  return r;
}
static inline CI CI_sqrt(CI a) { return (CI_isreal(a) && a.re.l >= 0) ? CI_real(I_sqrt(a.re)) : CI_whole(); }
static inline CI CI_recip(CI a) { return CI_isreal(a) ? CI_real(I_recip(a.re)) : CI_whole(); }
#define CI_FUNC(name) static inline CI CI_##name(CI a) { return CI_isreal(a) ? CI_real(I_##name(a.re)) : CI_whole(); }
CI_FUNC(sin) CI_FUNC(cos) CI_FUNC(exp) CI_FUNC(atan)
static inline CI CI_log(CI a) { return (CI_isreal(a) && a.re.l > 0) ? CI_real(I_log(a.re)) : CI_whole(); }

"""

_KERNEL = r"""
#define KM %(m)d
#define KN %(n)d

/* Y = A^-1 for a complex KM x KM matrix (Gauss-Jordan, partial pivoting); 0 if singular */
static int cinv(double Ar[KM][KM], double Ai[KM][KM], double Yr[KM][KM], double Yi[KM][KM]) {
  int i, j, k;
  for (i = 0; i < KM; ++i) for (j = 0; j < KM; ++j) { Yr[i][j] = (i == j); Yi[i][j] = 0; }
  for (k = 0; k < KM; ++k) {
    int p = k; double best = Ar[k][k] * Ar[k][k] + Ai[k][k] * Ai[k][k];
    for (i = k + 1; i < KM; ++i) {
      double g = Ar[i][k] * Ar[i][k] + Ai[i][k] * Ai[i][k];
      if (g > best) { best = g; p = i; }
    }
    if (!(best > 0) || !isfinite(best)) return 0;
    if (p != k) for (j = 0; j < KM; ++j) {
      double t;
      t = Ar[k][j]; Ar[k][j] = Ar[p][j]; Ar[p][j] = t; t = Ai[k][j]; Ai[k][j] = Ai[p][j]; Ai[p][j] = t;
      t = Yr[k][j]; Yr[k][j] = Yr[p][j]; Yr[p][j] = t; t = Yi[k][j]; Yi[k][j] = Yi[p][j]; Yi[p][j] = t;
    }
    double ir = Ar[k][k] / best, ii = -Ai[k][k] / best;
    for (j = 0; j < KM; ++j) {  /* row k divided by the pivot */
      double a = Ar[k][j], b = Ai[k][j]; Ar[k][j] = a * ir - b * ii; Ai[k][j] = a * ii + b * ir;
      a = Yr[k][j]; b = Yi[k][j]; Yr[k][j] = a * ir - b * ii; Yi[k][j] = a * ii + b * ir;
    }
    for (i = 0; i < KM; ++i) {
      if (i == k) continue;
      double fr = Ar[i][k], fi = Ai[i][k];
      for (j = 0; j < KM; ++j) {
        Ar[i][j] -= fr * Ar[k][j] - fi * Ai[k][j]; Ai[i][j] -= fr * Ai[k][j] + fi * Ar[k][j];
        double yr = Yr[k][j], yi = Yi[k][j];
        Yr[i][j] -= fr * yr - fi * yi; Yi[i][j] -= fr * yi + fi * yr;
      }
    }
  }
  return 1;
}

#define R2 (2 * KM)
/* floating-point error allowances (Higham 2002, section 3.1): a sum of L products computed in
   double has a relative error below L u / (1 - L u), u = 2^-53; ERR covers every sum below,
   SAFE inflates the radii for the operations that combine them, TINY covers underflow */
#define UNIT 1.1102230246251565e-16
#define ERR (4.0 * (R2 + 4) * UNIT)
#define SAFE (1.0 + 16.0 * (R2 + 4) * UNIT)
#define TINY 1e-300

/* midpoint and a radius covering the interval a: [a.l, a.h] lies in mid +- rad (a difference
   of doubles that rounds to 0 is exactly 0: no widening then) */
static inline double mid_rad(I a, double* rad) {
  double m = 0.5 * (a.l + a.h), u = a.h - m, d = m - a.l;
  *rad = fmax(u > 0 ? UP(u) : 0.0, d > 0 ? UP(d) : 0.0);
  return m;
}

static int krawczyk_one(const double* zc, const double* zr, const double* plo, const double* phi,
                        double* klo, double* khi, double* ratio) {
  CI Z[KM], C[KM], Q[KN], G[KM], J[KM * KM];
  double Ar[KM][KM], Ai[KM][KM], Yr[KM][KM], Yi[KM][KM], Rr[KM][KM], Ri[KM][KM];
  double gm[R2], gr[R2], c[R2], r[R2];
  int i, j, k, inside = 1;
  for (j = 0; j < KM; ++j) {
    double cr = zc[j], cim = zc[KM + j], rr = zr[j], ri = zr[KM + j];
    Z[j] = ci(iv(DN(cr - rr), UP(cr + rr)), iv(DN(cim - ri), UP(cim + ri)));
    C[j] = ci(iv(cr, cr), iv(cim, cim));
    c[j] = cr; c[KM + j] = cim; r[j] = rr; r[KM + j] = ri;
  }
  for (j = 0; j < KN; ++j) Q[j] = ci(iv(plo[j], phi[j]), iv(plo[KN + j], phi[KN + j]));
  eval_G(C, Q, G);
  eval_J(Z, Q, J);
  int bad = 0;
  for (j = 0; j < KM; ++j) { gm[j] = mid_rad(G[j].re, &gr[j]); gm[KM + j] = mid_rad(G[j].im, &gr[KM + j]); }
  for (i = 0; i < KM; ++i) for (j = 0; j < KM; ++j) {
    Ar[i][j] = mid_rad(J[i * KM + j].re, &Rr[i][j]); Ai[i][j] = mid_rad(J[i * KM + j].im, &Ri[i][j]);
    bad |= !isfinite(Ar[i][j]) | !isfinite(Ai[i][j]) | !isfinite(Rr[i][j]) | !isfinite(Ri[i][j]);
  }
  for (i = 0; i < R2; ++i) bad |= !isfinite(gm[i]) | !isfinite(gr[i]);
  *ratio = INFINITY;
  if (bad) return 0;
  double A0[KM][KM], B0[KM][KM];  /* cinv overwrites its input */
  for (i = 0; i < KM; ++i) for (j = 0; j < KM; ++j) { A0[i][j] = Ar[i][j]; B0[i][j] = Ai[i][j]; }
  if (!cinv(A0, B0, Yr, Yi)) return 0;
  /* In the real 2m x 2m form, Y = [[P, -Q], [Q, P]] (P + iQ the complex inverse), J's midpoint
     [[A, -B], [B, A]] and J's radius [[Rr, Ri], [Ri, Rr]]: so I - Y Jmid, |Y| |Jmid| and |Y| Jrad have
     blocks [[X, Z], [Z, X]] (up to signs, which the magnitudes drop), computed once each:
     W = Y Jmid (complex), S = |Y| |Jmid| and T = |Y| Jrad (their two distinct blocks). */
  double Wr[KM][KM], Wi[KM][KM], S1[KM][KM], S2[KM][KM], T1[KM][KM], T2[KM][KM];
  for (i = 0; i < KM; ++i) {
    for (k = 0; k < KM; ++k) { Wr[i][k] = Wi[i][k] = S1[i][k] = S2[i][k] = T1[i][k] = T2[i][k] = 0; }
    for (j = 0; j < KM; ++j) {
      double p = Yr[i][j], qq = Yi[i][j], ap = fabs(p), aq = fabs(qq);
      for (k = 0; k < KM; ++k) {
        double a = Ar[j][k], b = Ai[j][k], aa = fabs(a), ab = fabs(b);
        Wr[i][k] += p * a - qq * b; Wi[i][k] += p * b + qq * a;
        S1[i][k] += ap * aa + aq * ab; S2[i][k] += ap * ab + aq * aa;
        T1[i][k] += ap * Rr[j][k] + aq * Ri[j][k]; T2[i][k] += ap * Ri[j][k] + aq * Rr[j][k];
      }
    }
  }
  /* K = c - Y gm +- (|Y| gr + err) + (I - Y Jmid +- (|Y| Jrad + err)) [-r, r], row by row */
  double worst = 0;
  for (i = 0; i < R2; ++i) {
    int top = i < KM, row = top ? i : i - KM;
    double yg = 0, yga = 0, ygr = 0, rho = 0;
    for (j = 0; j < KM; ++j) {
      double p = Yr[row][j], qq = Yi[row][j], ap = fabs(p), aq = fabs(qq);
      double g1 = gm[j], g2 = gm[KM + j];
      yg += top ? p * g1 - qq * g2 : qq * g1 + p * g2;
      yga += top ? ap * fabs(g1) + aq * fabs(g2) : aq * fabs(g1) + ap * fabs(g2);
      ygr += top ? ap * gr[j] + aq * gr[KM + j] : aq * gr[j] + ap * gr[KM + j];
    }
    for (k = 0; k < KM; ++k) {
      double d = (row == k);
      double same = fabs(d - Wr[row][k]) + T1[row][k] + ERR * (d + S1[row][k]);  /* the diagonal blocks */
      double cross = fabs(Wi[row][k]) + T2[row][k] + ERR * S2[row][k];         /* the off-diagonal ones */
      rho += top ? same * r[k] + cross * r[KM + k] : cross * r[k] + same * r[KM + k];
    }
    double km = c[i] - yg;
    double kr = (ygr + ERR * yga + rho + 2 * UNIT * (fabs(c[i]) + fabs(yg))) * SAFE + TINY;
    klo[i] = DN(km - kr); khi[i] = UP(km + kr);
    inside &= (fabs(km - c[i]) + kr) * SAFE < r[i];
    double w = kr / r[i];
    if (!(w <= worst)) worst = w;
  }
  *ratio = worst;
  return inside;
}

/* N boxes: centres zc and radii zr (N x 2KM, real parts then imaginary parts), parameter boxes
   plo, phi (N x 2KN, likewise); ok (N), the Krawczyk image klo, khi (N x 2KM), and the largest
   ratio of its widths to the box's (N) */
int krawczyk(const double* zc, const double* zr, const double* plo, const double* phi, long long N,
             signed char* ok, double* klo, double* khi, double* ratio, int nthreads) {
  long long r;
  #pragma omp parallel for num_threads(nthreads) schedule(static)
  for (r = 0; r < N; ++r)
    ok[r] = (signed char)krawczyk_one(zc + r * 2 * KM, zr + r * 2 * KM, plo + r * 2 * KN, phi + r * 2 * KN,
                                      klo + r * 2 * KM, khi + r * 2 * KM, ratio + r);
  return 0;
}
"""


class ComplexCOps(COps):
    """Complex interval operations that write C statements (values: C variable names of type CI).
    A product with an exact constant is a scaling (two real interval products, not four)."""

    TYPE, PREFIX = "CI", "CI_"

    def __init__(self):
        super().__init__()
        self.exact: dict[str, float] = {}

    def literal(self, interval: str) -> str:
        return f"CI_real({interval})"

    def number(self, v: float, exact: bool) -> str:
        name = super().number(v, exact)
        if exact:
            self.exact[name] = float(v)
        return name

    def mul(self, a, b):
        if a in self.exact or b in self.exact:
            c, other = (self.exact[a], b) if a in self.exact else (self.exact[b], a)
            return self.scale(c, other)
        return super().mul(a, b)


def _function(name: str, exprs, unknowns, parameters) -> str:
    if any(e.has(sp.I) for e in exprs):
        raise RobotError("the Krawczyk test needs equations with real coefficients")
    ops = ComplexCOps()
    env = {**{u: f"z[{j}]" for j, u in enumerate(unknowns)}, **{p: f"q[{j}]" for j, p in enumerate(parameters)}}
    replacements, reduced = sp.cse(list(exprs), optimizations="basic")
    memo: dict = {}
    for sym, sub in replacements:
        env[sym] = walk(sub, env, memo, ops)
    outs = [walk(e, env, memo, ops) for e in reduced]
    body = "\n".join(ops.lines + [f"    out[{i}] = {o};" for i, o in enumerate(outs)])
    return f"static void {name}(const CI* z, const CI* q, CI* out) {{\n{body}\n}}\n"


# Rounding a zero outward to the smallest subnormal is sound but makes every later operation on
# it take the processor's slow path (measured: 10 against 2 microseconds a box); the smallest
# normal number is as sound.
_RUNTIME = (RUNTIME.replace("a == 0.0 ? -4.9406564584124654e-324 :", "a == 0.0 ? -2.2250738585072014e-308 :")
            .replace("a == 0.0 ? 4.9406564584124654e-324 :", "a == 0.0 ? 2.2250738585072014e-308 :"))
assert _RUNTIME.count("2.2250738585072014e-308") == 2


_TARGETS = r"""
/* The DKM solutions of N real joint vectors q (N x KN), k endpoints each: z (N x k x KM complex,
   interleaved), statuses (N x k, 0 or 3: finite), length scales L (N x k x KM). Each finite
   endpoint gets a box of radius radius0 L_j (real and imaginary parts), centred on Re z (a box
   symmetric under conjugation) where |Im z| <= radius / 4, else on z, widened tenfold up to
   `widenings` times while the test fails; the endpoint in the conjugate of a certified non-real
   box takes that box. Per endpoint: bits (1 certified, 2 real, 4 not real,
   8 its square roots (indices roots) are positive, 16 one is negative), the box's centre
   (complex, interleaved) and radius. Per joint vector, the first reason against the count:
   0 none, 1 the start system is not certified, 2 fewer than d finite endpoints, 3 a box failed,
   4 two boxes overlap, 5 a box leaves reality open, 6 a box leaves a square root's sign open. */
static int finite_endpoint(const double* ze, const double* le) {
  int j, good = 1;
  for (j = 0; j < KM && good; ++j) good = isfinite(ze[2 * j]) && isfinite(ze[2 * j + 1]) && isfinite(le[j]);
  return good;
}

int certify_targets(const double* z, const signed char* status, const double* L, const double* q, long long N,
                    long long k, const long long* roots, int nroots, double radius0, int widenings, long long d,
                    int start_certified, signed char* bits, double* centre, double* radius, signed char* reason,
                    int nthreads) {
  long long i;
  #pragma omp parallel for num_threads(nthreads) schedule(dynamic, 64)
  for (i = 0; i < N; ++i) {
    long long a, b; int j, w, finite = 0, failed = 0, overlap = 0, open_real = 0, open_sign = 0;
    double plo[2 * KN];
    for (j = 0; j < KN; ++j) { plo[j] = q[i * KN + j]; plo[KN + j] = 0.0; }
    signed char done[k];
    for (a = 0; a < k; ++a) done[a] = 0;
    for (a = 0; a < k; ++a) {
      long long e = i * k + a;
      const double* ze = z + e * 2 * KM; const double* le = L + e * KM;
      double zc[2 * KM], zr[2 * KM], klo[2 * KM], khi[2 * KM], ratio;
      int good = (status[e] == 0 || status[e] == 3);
      for (j = 0; j < KM && good; ++j) good = isfinite(ze[2 * j]) && isfinite(ze[2 * j + 1]) && isfinite(le[j]);
      if (good) ++finite;
      if (done[a]) continue;   /* the conjugate of a certified box */
      bits[e] = 0;
      for (j = 0; j < KM; ++j) radius[e * KM + j] = 0, centre[e * 2 * KM + 2 * j] = ze[2 * j], centre[e * 2 * KM + 2 * j + 1] = ze[2 * j + 1];
      if (!good) continue;
      double rad = radius0;
      for (w = 0; w <= widenings; ++w, rad *= 10) {
        int symmetric = 1;
        for (j = 0; j < KM; ++j) {
          double r = rad * (le[j] > 0 ? le[j] : 1.0);
          zr[j] = zr[KM + j] = r;
          if (!(fabs(ze[2 * j + 1]) <= 0.25 * r)) symmetric = 0;
        }
        for (j = 0; j < KM; ++j) { zc[j] = ze[2 * j]; zc[KM + j] = symmetric ? 0.0 : ze[2 * j + 1]; }
        if (krawczyk_one(zc, zr, plo, plo, klo, khi, &ratio)) {
          int nonreal = 0, pos = 1, neg = 0;
          for (j = 0; j < KM; ++j) if (klo[KM + j] > 0 || khi[KM + j] < 0) nonreal = 1;
          for (j = 0; j < nroots; ++j) { pos &= klo[roots[j]] > 0; neg |= khi[roots[j]] < 0; }
          bits[e] = 1 | (symmetric ? 2 : 0) | (nonreal ? 4 : 0) | (symmetric && pos ? 8 : 0) | (symmetric && neg ? 16 : 0);
          break;
        }
      }
      for (j = 0; j < KM; ++j) {
        radius[e * KM + j] = zr[j];
        centre[e * 2 * KM + 2 * j] = zc[j]; centre[e * 2 * KM + 2 * j + 1] = zc[KM + j];
      }
      /* G has real coefficients at a real q: the conjugate box of a certified non-real one holds
         exactly the conjugate solution; the endpoint found there needs no test of its own */
      if (bits[e] & 4) for (b = a + 1; b < k; ++b) {
        long long f = i * k + b;
        if (done[b] || !(status[f] == 0 || status[f] == 3)) continue;
        const double* zf = z + f * 2 * KM;
        int mirror = 1;
        for (j = 0; j < KM && mirror; ++j)
          mirror = fabs(zf[2 * j] - zc[j]) <= zr[j] && fabs(zf[2 * j + 1] + zc[KM + j]) <= zr[KM + j];
        if (!mirror) continue;
        bits[f] = bits[e]; done[b] = 1;
        for (j = 0; j < KM; ++j) {
          radius[f * KM + j] = zr[j];
          centre[f * 2 * KM + 2 * j] = zc[j]; centre[f * 2 * KM + 2 * j + 1] = -zc[KM + j];
        }
        break;
      }
    }
    for (a = 0; a < k; ++a) {
      long long e = i * k + a;
      if (!(status[e] == 0 || status[e] == 3)) continue;
      if (!(bits[e] & 1)) failed |= finite_endpoint(z + e * 2 * KM, L + e * KM);
      else if (!(bits[e] & 6)) open_real = 1;
      else if ((bits[e] & 2) && nroots && !(bits[e] & 24)) open_sign = 1;
    }
    for (a = 0; a < k && !overlap; ++a) for (b = a + 1; b < k && !overlap; ++b) {
      long long ea = i * k + a, eb = i * k + b;
      if (!(bits[ea] & 1) || !(bits[eb] & 1)) continue;
      int apart = 0;  /* boxes apart in one coordinate, real or imaginary part */
      for (j = 0; j < KM && !apart; ++j) {
        double rr = radius[ea * KM + j] + radius[eb * KM + j];
        apart = fabs(centre[ea * 2 * KM + 2 * j] - centre[eb * 2 * KM + 2 * j]) > rr * SAFE
                || fabs(centre[ea * 2 * KM + 2 * j + 1] - centre[eb * 2 * KM + 2 * j + 1]) > rr * SAFE;
      }
      overlap = !apart;
    }
    reason[i] = !start_certified ? 1 : finite < d ? 2 : failed ? 3 : overlap ? 4 : open_real ? 5 : open_sign ? 6 : 0;
  }
  return 0;
}
"""


def krawczyk_source(equations, unknowns, parameters) -> str:
    """The C source of `krawczyk` for the square system ``equations`` in ``unknowns``, with
    ``parameters`` (the joints) given as boxes."""
    m, n = len(unknowns), len(parameters)
    jac = [sp.diff(e, u) for e in equations for u in unknowns]
    return (_RUNTIME + _COMPLEX + _function("eval_G", equations, unknowns, parameters)
            + _function("eval_J", jac, unknowns, parameters) + _KERNEL % dict(m=m, n=n) + _TARGETS)
