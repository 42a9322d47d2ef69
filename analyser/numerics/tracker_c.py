"""The path tracker's loop in C: predictor, corrector, step control and collision detection.

casadi generates, for one parametric system P(z; c), the C function ``EVAL`` of P,
J = dP/dz and dP/dt along the segment c(t) = c0 + t dc (split complex: real parts, then
imaginary parts; J row-major) and ``SCALE``, the equations' length scale of each unknown
(`analyser.numerics.tracker`). The code below, written once for every system, tracks
paths with them: an RK4 predictor, two Newton corrections whose contraction is tested,
step doubling after three accepted steps and halving after a rejected one, over a batch
of paths with OpenMP, with no Python between steps. A second correction below ``noise``
(relative) is rounding, and passes without the contraction test. `fan` tracks the start solutions to
many targets and detects, per target, two paths ending at one point (path jumping): such
targets are tracked again with the second (conservative) options.

The numpy fallback (`analyser.numerics.tracker_vm`) runs the same algorithm on casadi's
virtual machine.
"""

from __future__ import annotations

__all__ = ["runtime"]

_RUNTIME = r"""
#include <math.h>
#include <string.h>
#define NM %(m)d
#define NP %(k)d
#define NZ (2 * NM)
#define NCP (4 * NP)
#define SZ_ARG %(sz_arg)d
#define SZ_RES %(sz_res)d
#define SZ_IW %(sz_iw)d
#define SZ_W %(sz_w)d

typedef struct { casadi_int iw[SZ_IW]; casadi_real w[SZ_W]; const casadi_real* arg[SZ_ARG]; casadi_real* res[SZ_RES]; } work_t;
typedef struct { double h0, hmax, hmin, tol, diverge; long long maxit; double noise; } opts_t;

static void read_opts(const double* o, opts_t* t) {
  t->h0 = o[0]; t->hmax = o[1]; t->hmin = o[2]; t->tol = o[3]; t->diverge = o[4]; t->maxit = (long long)o[5];
  t->noise = o[6];
}

static void init_work(work_t* wk) {
  int j;
  for (j = 0; j < SZ_ARG; ++j) wk->arg[j] = 0;
  for (j = 0; j < SZ_RES; ++j) wk->res[j] = 0;
}

/* P (NZ), J (2 NM NM) and dP/dt (NZ) at z = Z, c = c0 + t dc; J or Pt may be 0 (not wanted) */
static void eval_p(const double* Z, const double* C, double t, double* P, double* J, double* Pt, work_t* wk) {
  double tt = t;
  wk->arg[0] = Z; wk->arg[1] = C; wk->arg[2] = &tt;
  wk->res[0] = P; wk->res[1] = J; wk->res[2] = Pt;
  EVAL(wk->arg, wk->res, wk->iw, wk->w, 0);
}

/* the equations' length scale of each unknown at z = Z, c = Cp (2 NP: real, imaginary parts) */
static void eval_scale(const double* Z, const double* Cp, double* L, work_t* wk) {
  wk->arg[0] = Z; wk->arg[1] = Cp; wk->res[0] = L;
  SCALE(wk->arg, wk->res, wk->iw, wk->w, 0);
}

/* x = J^-1 b for nrhs right-hand sides b (nrhs x NZ, split complex), J complex NM x NM (real
   part, then imaginary part, row-major): Gaussian elimination with partial pivoting, the first
   row of largest modulus */
static void csolve(const double* J, const double* b, double* x, int nrhs) {
  double ar[NM][NM], ai[NM][NM], br[2][NM], bi[2][NM], pr[NM], pi[NM];
  int i, j, k, c, q;
  for (i = 0; i < NM; ++i) {
    for (j = 0; j < NM; ++j) { ar[i][j] = J[i * NM + j]; ai[i][j] = J[NM * NM + i * NM + j]; }
    for (q = 0; q < nrhs; ++q) { br[q][i] = b[q * NZ + i]; bi[q][i] = b[q * NZ + NM + i]; }
  }
  for (k = 0; k < NM; ++k) {
    int p = k; double best = ar[k][k] * ar[k][k] + ai[k][k] * ai[k][k];
    for (i = k + 1; i < NM; ++i) {
      double g = ar[i][k] * ar[i][k] + ai[i][k] * ai[i][k];
      if (g > best) { best = g; p = i; }
    }
    if (p != k) {
      for (c = 0; c < NM; ++c) {
        double tr = ar[k][c], ti = ai[k][c]; ar[k][c] = ar[p][c]; ai[k][c] = ai[p][c]; ar[p][c] = tr; ai[p][c] = ti;
      }
      for (q = 0; q < nrhs; ++q) {
        double tr = br[q][k], ti = bi[q][k]; br[q][k] = br[q][p]; bi[q][k] = bi[q][p]; br[q][p] = tr; bi[q][p] = ti;
      }
    }
    double inv = 1.0 / best;  /* one division per pivot: its reciprocal serves the back substitution too */
    double ir = ar[k][k] * inv, ii = -ai[k][k] * inv;
    pr[k] = ir; pi[k] = ii;
    for (i = k + 1; i < NM; ++i) {
      double fr = ar[i][k] * ir - ai[i][k] * ii, fi = ar[i][k] * ii + ai[i][k] * ir;
      for (c = k + 1; c < NM; ++c) {
        ar[i][c] -= fr * ar[k][c] - fi * ai[k][c];
        ai[i][c] -= fr * ai[k][c] + fi * ar[k][c];
      }
      for (q = 0; q < nrhs; ++q) {
        double nr = br[q][i] - (fr * br[q][k] - fi * bi[q][k]), ni = bi[q][i] - (fr * bi[q][k] + fi * br[q][k]);
        br[q][i] = nr; bi[q][i] = ni;
      }
    }
  }
  for (q = 0; q < nrhs; ++q) {
    double* xq = x + q * NZ;
    for (k = NM - 1; k >= 0; --k) {
      double sr = br[q][k], si = bi[q][k];
      for (c = k + 1; c < NM; ++c) {
        sr -= ar[k][c] * xq[c] - ai[k][c] * xq[NM + c];
        si -= ar[k][c] * xq[NM + c] + ai[k][c] * xq[c];
      }
      xq[k] = sr * pr[k] - si * pi[k]; xq[NM + k] = sr * pi[k] + si * pr[k];
    }
  }
}

/* the size of a correction d at the point p, unknown by unknown relative to S + |p| */
static double rel_size(const double* d, const double* p, const double* S) {
  double r = 0; int j;
  for (j = 0; j < NM; ++j) {
    double a = fmax(fabs(d[j]), fabs(d[NM + j])), s = S[j] + fmax(fabs(p[j]), fabs(p[NM + j]));
    double v = a / s;
    if (!(v <= r)) r = v;   /* NaN propagates */
  }
  return r;
}

static void velocity(const double* Z, const double* C, double t, double* v, work_t* wk) {
  double P[NZ], J[2 * NM * NM], Pt[NZ], b[NZ]; int j;
  eval_p(Z, C, t, P, J, Pt, wk);
  for (j = 0; j < NZ; ++j) b[j] = -Pt[j];
  csolve(J, b, v, 1);
}

/* One step from (Z, t) to t + h, k1 the velocity at (Z, t): RK4 predictor, two Newton
   corrections of relative sizes r[0], r[1]. The second correction's Jacobian also gives k1n,
   the velocity at the new point (before that last correction, a difference of the order of
   the correction), so that a step costs five evaluations and factorisations, not six. */
static void step(const double* Z, const double* k1, const double* C, double t, double h, const double* S,
                 double* Zn, double* k1n, double* r, work_t* wk) {
  double k2[NZ], k3[NZ], k4[NZ], y[NZ], P[NZ], J[2 * NM * NM], Pt[NZ], b[2 * NZ], d[2 * NZ];
  int j;
  for (j = 0; j < NZ; ++j) y[j] = Z[j] + h / 2 * k1[j];
  velocity(y, C, t + h / 2, k2, wk);
  for (j = 0; j < NZ; ++j) y[j] = Z[j] + h / 2 * k2[j];
  velocity(y, C, t + h / 2, k3, wk);
  for (j = 0; j < NZ; ++j) y[j] = Z[j] + h * k3[j];
  velocity(y, C, t + h, k4, wk);
  for (j = 0; j < NZ; ++j) Zn[j] = Z[j] + h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
  eval_p(Zn, C, t + h, P, J, 0, wk);
  for (j = 0; j < NZ; ++j) b[j] = -P[j];
  csolve(J, b, d, 1);
  for (j = 0; j < NZ; ++j) Zn[j] += d[j];
  r[0] = rel_size(d, Zn, S);
  eval_p(Zn, C, t + h, P, J, Pt, wk);
  for (j = 0; j < NZ; ++j) { b[j] = -P[j]; b[NZ + j] = -Pt[j]; }
  csolve(J, b, d, 2);
  for (j = 0; j < NZ; ++j) { Zn[j] += d[j]; k1n[j] = d[NZ + j]; }
  r[1] = rel_size(d, Zn, S);
}

/* two Newton corrections at t, in place: the endpoint's polish */
static void correct(double* Z, const double* C, double t, work_t* wk) {
  double P[NZ], J[2 * NM * NM], b[NZ], d[NZ];
  int j, it;
  for (it = 0; it < 2; ++it) {
    eval_p(Z, C, t, P, J, 0, wk);
    for (j = 0; j < NZ; ++j) b[j] = -P[j];
    csolve(J, b, d, 1);
    for (j = 0; j < NZ; ++j) Z[j] += d[j];
  }
}

static double max_rel(const double* Z, const double* S) {
  double r = 0; int j;
  for (j = 0; j < NM; ++j) {
    double v = fmax(fabs(Z[j]), fabs(Z[NM + j])) / S[j];
    if (!(v <= r)) r = v;
  }
  return r;
}

/* track one path from Z at t = 0 to t = 1; status 0 reached, 1 diverged, 2 step too small,
   3 step too small after t = 0.9 (a singular endpoint) */
static int track_one(double* Z, const double* C, const opts_t* o, const double* S, long long* steps, work_t* wk) {
  double t = 0, h = o->h0, Zn[NZ], k1[NZ], k1n[NZ], r[2];
  int streak = 0, status = -1;
  long long it;
  velocity(Z, C, 0.0, k1, wk);
  for (it = 0; it < o->maxit && status < 0; ++it) {
    double hh = fmin(h, 1.0 - t);
    step(Z, k1, C, t, hh, S, Zn, k1n, r, wk);
    ++*steps;
    if (r[0] < o->tol && (r[1] < 0.1 * r[0] || r[1] < o->noise)) {
      memcpy(Z, Zn, sizeof(Zn)); memcpy(k1, k1n, sizeof(k1n));
      t += hh;
      if (++streak >= 3) { h = fmin(2 * h, o->hmax); streak = 0; }
      if (max_rel(Z, S) > o->diverge) status = 1;
      else if (t >= 1.0) status = 0;
    } else {
      h /= 2; streak = 0;
      if (h < o->hmin) status = 2;
    }
  }
  if (status < 0) status = 2;
  if (status == 2 && t > 0.9) status = 3;
  if (status == 0) correct(Z, C, 1.0, wk);
  return status;
}

/* P independent paths: start points Z0 (P x NZ), segments C (P x NCP) */
int track_paths(const double* Z0, const double* C, long long P, const double* opt, const double* S,
                double* Zout, signed char* status, long long* steps, int nthreads) {
  opts_t o; read_opts(opt, &o);
  long long i, total = 0;
  #pragma omp parallel for num_threads(nthreads) schedule(dynamic, 64) reduction(+:total)
  for (i = 0; i < P; ++i) {
    work_t wk; init_work(&wk);
    long long s = 0;
    memcpy(Zout + i * NZ, Z0 + i * NZ, NZ * sizeof(double));
    status[i] = (signed char)track_one(Zout + i * NZ, C + i * NCP, &o, S, &s, &wk);
    total += s;
  }
  *steps = total;
  return 0;
}

/* Two endpoints of one target collide when both reached t = 1 and they agree to same_tol in
   every unknown relative to its length scale L at the first. Returns bit 1 for a colliding
   pair with an endpoint that is not real (real_tol: imaginary parts relative to L) or a path
   that failed early (status 2), bit 2 for a colliding pair of real endpoints (a path jumped
   to another, or the target is a real double point). */
static int collided(const double* Z, const signed char* st, const double* L, long long k,
                    double same_tol, double real_tol) {
  long long a, b; int j, out = 0;
  for (a = 0; a < k; ++a) if (st[a] == 2) out |= 1;
  for (a = 0; a < k; ++a) {
    if (st[a] != 0) continue;
    const double* za = Z + a * NZ; const double* la = L + a * NM;
    int real = 1;
    for (j = 0; j < NM; ++j) if (!(fabs(za[NM + j]) <= real_tol * la[j])) { real = 0; break; }
    for (b = a + 1; b < k; ++b) {
      if (st[b] != 0) continue;
      const double* zb = Z + b * NZ;
      int same = 1;
      for (j = 0; j < NM && same; ++j)
        if (!(fmax(fabs(za[j] - zb[j]), fabs(za[NM + j] - zb[NM + j])) <= same_tol * la[j])) same = 0;
      if (same) out |= real ? 2 : 1;
    }
  }
  return out;
}

static void track_target(const double* S0, long long k, const double* cs, const double* target, const opts_t* o,
                         const double* S, double* Z, signed char* st, double* L, long long* steps, work_t* wk) {
  double C[NCP]; long long j; int p;
  for (p = 0; p < NP; ++p) {
    C[p] = cs[p]; C[NP + p] = cs[NP + p];
    C[2 * NP + p] = target[p] - cs[p]; C[3 * NP + p] = target[NP + p] - cs[NP + p];
  }
  for (j = 0; j < k; ++j) {
    memcpy(Z + j * NZ, S0 + j * NZ, NZ * sizeof(double));
    st[j] = (signed char)track_one(Z + j * NZ, C, o, S, steps, wk);
    eval_scale(Z + j * NZ, target, L + j * NM, wk);
  }
}

/* Start sets S0 (C x k x NZ: k solutions at each of C start parameters cs, C x 2 NP) tracked to
   each of N targets (N x 2 NP), target i from start set cell[i]: endpoints Zout (N x k x NM
   complex, real and imaginary parts interleaved as numpy's complex128), statuses (N x k),
   length scales L (N x k x NM) at the endpoints, imag (N x k) the largest |Im z_j| / L_j of each
   endpoint; retried[i]: target i's paths collided and were tracked again with opt2; failed[i]:
   bits of `collided` after that (0 when not retried). */
int fan(const double* S0, long long k, const double* cs, const long long* cell, const double* targets, long long N,
        const double* opt1, const double* opt2, const double* S, double same_tol, double real_tol,
        double* Zout, signed char* status, double* L, double* imag, signed char* retried, signed char* failed,
        long long* steps, int nthreads) {
  opts_t o1, o2; read_opts(opt1, &o1); read_opts(opt2, &o2);
  long long i, total = 0;
  #pragma omp parallel for num_threads(nthreads) schedule(dynamic, 16) reduction(+:total)
  for (i = 0; i < N; ++i) {
    work_t wk; init_work(&wk);
    long long s = 0, j; int c;
    double Z[k * NZ];
    signed char* st = status + i * k; double* Li = L + i * k * NM;
    const double* tg = targets + i * 2 * NP;
    const double* start = S0 + cell[i] * k * NZ; const double* c0 = cs + cell[i] * 2 * NP;
    track_target(start, k, c0, tg, &o1, S, Z, st, Li, &s, &wk);
    retried[i] = collided(Z, st, Li, k, same_tol, real_tol) != 0;
    failed[i] = 0;
    if (retried[i]) {
      track_target(start, k, c0, tg, &o2, S, Z, st, Li, &s, &wk);
      failed[i] = (signed char)collided(Z, st, Li, k, same_tol, real_tol);
    }
    double* out = Zout + i * k * NZ;
    for (j = 0; j < k; ++j) {
      double worst = 0;
      for (c = 0; c < NM; ++c) {
        out[j * NZ + 2 * c] = Z[j * NZ + c]; out[j * NZ + 2 * c + 1] = Z[j * NZ + NM + c];
        double v = fabs(Z[j * NZ + NM + c]) / Li[j * NM + c];
        if (!(v <= worst)) worst = v;
      }
      imag[i * k + j] = isnan(worst) ? INFINITY : worst;
    }
    total += s;
  }
  *steps = total;
  return 0;
}
"""


def runtime(m: int, k: int, eval_name: str, scale_name: str, sizes: dict) -> str:
    """The C source of the tracker for a system of m unknowns and k complex parameters, calling
    the casadi-generated functions ``eval_name`` and ``scale_name``; ``sizes`` holds the largest
    work sizes of the two (sz_arg, sz_res, sz_iw, sz_w)."""
    head = f"#define EVAL {eval_name}\n#define SCALE {scale_name}\n"
    return head + _RUNTIME % dict(m=m, k=k, **{key: max(1, int(v)) for key, v in sizes.items()})
