"""Marking the joint cells met by zonotopes, in C: the inner loop of `analyser.sets.singular_image`.

A piece's enclosure is the zonotope {z + G v : |v_j| <= 1} grown by a box of half-widths r.
A cell (centre p, half-widths e) meets it unless some axis a separates them:

    |a . (z - p)|  >  sum_j |a . g_j|  +  sum_k |a_k| (r_k + e_k)

(the separating-axis theorem for two zonotopes: a separating hyperplane, if there is one,
is spanned by n - 1 of their generators, so these axes suffice; any subset of them is
still sound, it only marks more). Each piece descends from the cells of its bounding box
at ``start`` level to the fine level, keeping the cells no axis separates, and sets their
bit in a bitmap of the fine grid. Radii are inflated by a relative 1e-9 so that rounding
never drops a cell. Without a C compiler, `mark_numpy` applies the same test level by
level with numpy arrays: slower, same cells.
"""

from __future__ import annotations

import ctypes
import itertools

import numpy as np

from ..numerics.ccompile import compile_c, threads
from .tree import blocks_of_cells, morton

__all__ = ["mark_zonotopes", "zonotope_domains", "separating_axes", "label_pyramid"]

SLACK = 1e-9

SOURCE = r"""
#include <stdint.h>
#include <string.h>
#include <math.h>
#define MAXN 6
#define SLACK 1e-9

static int meets(int n, int A, const double* z, const double* ax, const double* zr,
                 const double* p, const double* e) {
  for (int a = 0; a < A; ++a) {
    const double* v = ax + a * n;
    double d = 0, rad = zr[a];
    for (int k = 0; k < n; ++k) { d += v[k] * (z[k] - p[k]); rad += fabs(v[k]) * e[k]; }
    if (fabs(d) > rad * (1 + SLACK) + 1e-300) return 0;
  }
  return 1;
}

/* `children` for n = 3 and n = 2, unrolled: the generic code's arithmetic in the same order
   (the same bits; a third of the time). KEEP: the bit of child c, kept unless the projection
   d - o of its centre is farther than rad (a NaN keeps it, as in the generic code) */
#define KEEP(o, c) ((uint64_t)!(fabs(d - (o)) > rad) << (c))
static uint64_t children3(int A, const double* z, const double* ax, const double* zr,
                          const double* p, const double* h) {
  uint64_t alive = 0xff;
  const double dz0 = z[0] - p[0], dz1 = z[1] - p[1], dz2 = z[2] - p[2];
  for (int a = 0; a < A && alive; ++a) {
    const double* v = ax + a * 3;
    double d = v[0] * dz0;
    d += v[1] * dz1;
    d += v[2] * dz2;
    const double s0 = v[0] * h[0], s1 = v[1] * h[1], s2 = v[2] * h[2];
    double rad = zr[a] + fabs(s0);
    rad += fabs(s1);
    rad += fabs(s2);
    rad = rad * (1 + SLACK) + 1e-300;
    const double o0 = ((0 - s0) - s1) - s2, t0 = 2 * s0, t1 = 2 * s1, t2 = 2 * s2;
    const double o2 = o0 + t1, o4 = o0 + t2, o6 = o4 + t1;
    alive &= KEEP(o0, 0) | KEEP(o0 + t0, 1) | KEEP(o2, 2) | KEEP(o2 + t0, 3) | KEEP(o4, 4) | KEEP(o4 + t0, 5)
             | KEEP(o6, 6) | KEEP(o6 + t0, 7);
  }
  return alive;
}
static uint64_t children2(int A, const double* z, const double* ax, const double* zr,
                          const double* p, const double* h) {
  uint64_t alive = 0xf;
  const double dz0 = z[0] - p[0], dz1 = z[1] - p[1];
  for (int a = 0; a < A && alive; ++a) {
    const double* v = ax + a * 2;
    double d = v[0] * dz0;
    d += v[1] * dz1;
    const double s0 = v[0] * h[0], s1 = v[1] * h[1];
    double rad = zr[a] + fabs(s0);
    rad += fabs(s1);
    rad = rad * (1 + SLACK) + 1e-300;
    const double o0 = (0 - s0) - s1, t0 = 2 * s0, o2 = o0 + 2 * s1;
    alive &= KEEP(o0, 0) | KEEP(o0 + t0, 1) | KEEP(o2, 2) | KEEP(o2 + t0, 3);
  }
  return alive;
}
#undef KEEP
/* which of the 2^n children (half-widths h, centres p +- h) of a cell of centre p meet the
   zonotope: the projections of the children on each axis differ from the parent's by
   +- a_k h_k, so each axis costs n multiplications for all children together */
static uint64_t children(int n, int A, const double* z, const double* ax, const double* zr,
                         const double* p, const double* h) {
  if (n == 3) return children3(A, z, ax, zr, p, h);
  if (n == 2) return children2(A, z, ax, zr, p, h);
  int nc = 1 << n;
  uint64_t alive = (nc == 64) ? ~(uint64_t)0 : (((uint64_t)1 << nc) - 1);
  double off[64];
  for (int a = 0; a < A && alive; ++a) {
    const double* v = ax + a * n;
    double d = 0, rad = zr[a];
    double s[MAXN];
    for (int k = 0; k < n; ++k) { d += v[k] * (z[k] - p[k]); s[k] = v[k] * h[k]; rad += fabs(s[k]); }
    rad = rad * (1 + SLACK) + 1e-300;
    off[0] = 0;
    for (int k = 0; k < n; ++k) off[0] -= s[k];
    for (int c = 1; c < nc; ++c)     /* from c without its lowest set bit k: add 2 s_k */
      off[c] = off[c & (c - 1)] + 2 * s[__builtin_ctz(c)];
    for (int c = 0; c < nc; ++c)
      if (((alive >> c) & 1) && fabs(d - off[c]) > rad) alive &= ~((uint64_t)1 << c);
  }
  return alive;
}

/* whether the 2^bits fine cells from Morton index `first` (aligned) are all set already; bits <= 9 */
static int all_set(const uint64_t* bm, uint64_t first, int bits) {
  if (bits < 6) {
    uint64_t m = (((uint64_t)1 << (1 << bits)) - 1) << (first & 63);
    return (__atomic_load_n(&bm[first >> 6], __ATOMIC_RELAXED) & m) == m;
  }
  for (uint64_t w = first >> 6, end = (first >> 6) + ((uint64_t)1 << (bits - 6)); w < end; ++w)
    if (__atomic_load_n(&bm[w], __ATOMIC_RELAXED) != ~(uint64_t)0) return 0;
  return 1;
}

/* one piece: descend from the cells [a, b] at level `start`; in Morton order the children of a
   cell at level fine - 1 are 2^n consecutive, aligned bits, set at once. Pieces overlap (the band
   is several pieces thick): a cell whose fine cells another piece has all set already is skipped,
   which changes no bit (bits are only ever set) */
static void piece(int n, int A, const double* z, const double* ax, const double* zr,
                  const double* lo, const double* span, int start, int fine,
                  const long long* a, const long long* b, uint64_t* bm) {
  long long stack_c[64 * 64 * MAXN];
  uint64_t stack_m[64 * 64];
  int stack_l[64 * 64];
  long long cur[MAXN];
  for (int k = 0; k < n; ++k) cur[k] = a[k];
  for (;;) {
    uint64_t m0 = 0;   /* the Morton index of the start cell */
    for (int bit = start - 1; bit >= 0; --bit)
      for (int k = n - 1; k >= 0; --k) m0 = (m0 << 1) | ((cur[k] >> bit) & 1);
    double p[MAXN], e[MAXN];
    double scale = ldexp(1.0, -start);
    for (int k = 0; k < n; ++k) {
      double w = span[k] * scale;
      p[k] = lo[k] + ((double)cur[k] + 0.5) * w;
      e[k] = 0.5 * w;
    }
    int top = 0;
    int sub = n * (fine - start);
    if (sub <= 9 && all_set(bm, m0 << sub, sub)) {
      /* all its fine cells are in the band already */
    } else if (meets(n, A, z, ax, zr, p, e)) {
      if (start == fine) {
        __atomic_fetch_or(&bm[m0 >> 6], (uint64_t)1 << (m0 & 63), __ATOMIC_RELAXED);
      } else {
        for (int k = 0; k < n; ++k) stack_c[k] = cur[k];
        stack_l[0] = start; stack_m[0] = m0;
        top = 1;
      }
    }
    while (top > 0) {   /* cells on the stack meet the zonotope; test their children */
      --top;
      int L = stack_l[top];
      uint64_t mc = stack_m[top];
      long long c[MAXN];
      double h[MAXN];
      double scale = ldexp(1.0, -L);
      for (int k = 0; k < n; ++k) {
        c[k] = stack_c[top * MAXN + k];
        double w = span[k] * scale;
        p[k] = lo[k] + ((double)c[k] + 0.5) * w;
        h[k] = 0.25 * w;
      }
      int below = n * (fine - L);
      if (below <= 9 && all_set(bm, mc << below, below)) continue;
      uint64_t alive = children(n, A, z, ax, zr, p, h);
      if (!alive) continue;
      if (L == fine - 1) {
        uint64_t first = mc << n;
        __atomic_fetch_or(&bm[first >> 6], alive << (first & 63), __ATOMIC_RELAXED);
        continue;
      }
      for (int child = 0; child < (1 << n); ++child) {
        if (!((alive >> child) & 1)) continue;
        for (int k = 0; k < n; ++k) stack_c[top * MAXN + k] = 2 * c[k] + ((child >> k) & 1);
        stack_l[top] = L + 1;
        stack_m[top] = (mc << n) | (uint64_t)child;
        ++top;
      }
    }
    int k = n - 1;
    while (k >= 0 && cur[k] == b[k]) { cur[k] = a[k]; --k; }
    if (k < 0) break;
    ++cur[k];
  }
}

/* the fine cells of one block met by a zonotope: descend from the block's cell (level L, coords c)
   to the fine level; returns the domain they all hold, -1 if one is in the band or two differ,
   -3 if none is met; `seen` carries the domain found so far (-3: none yet) */
static long long block_cells(int n, int A, const double* z, const double* ax, const double* zr,
                             const double* lo, const double* span, int L, const long long* c, int fine,
                             const int* bd, int s_lev, long long seen) {
  long long stack_c[128 * MAXN];
  int stack_l[128];
  int top = 0;
  for (int k = 0; k < n; ++k) stack_c[k] = c[k];
  stack_l[0] = L; top = 1;
  long long base[MAXN];
  for (int k = 0; k < n; ++k) base[k] = c[k] << s_lev;
  int sub = 1 << s_lev;
  while (top > 0) {
    --top;
    int lev = stack_l[top];
    long long cc[MAXN];
    double p[MAXN], h[MAXN];
    double scale = ldexp(1.0, -lev);
    for (int k = 0; k < n; ++k) {
      cc[k] = stack_c[top * MAXN + k];
      double w = span[k] * scale;
      p[k] = lo[k] + ((double)cc[k] + 0.5) * w;
      h[k] = 0.25 * w;
    }
    uint64_t alive = children(n, A, z, ax, zr, p, h);
    for (int child = 0; child < (1 << n); ++child) {
      if (!((alive >> child) & 1)) continue;
      long long d[MAXN];
      for (int k = 0; k < n; ++k) d[k] = 2 * cc[k] + ((child >> k) & 1);
      if (lev + 1 == fine) {
        long long local = 0;
        for (int k = 0; k < n; ++k) local = local * sub + (d[k] - base[k]);
        long long v = bd[local];
        if (v < 0) return -1;
        if (seen == -3) seen = v;
        else if (seen != v) return -1;
      } else {
        for (int k = 0; k < n; ++k) stack_c[top * MAXN + k] = d[k];
        stack_l[top] = lev + 1;
        ++top;
      }
    }
  }
  return seen;
}

/* the separating axes of a box and the zonotope with generators G (n x n, column j generator j):
   normals of the hyperplanes spanned by n - 1 of the 2n vectors (unit axes, generators), by
   cofactors; for n > 4 only the unit axes and the zonotope's facet normals. Returns their number. */
static double det_small(double* m, int k) {   /* determinant of a k x k row-major matrix, destroys m */
  double d = 1;
  for (int c = 0; c < k; ++c) {
    int piv = c;
    for (int r = c + 1; r < k; ++r) if (fabs(m[r * k + c]) > fabs(m[piv * k + c])) piv = r;
    if (m[piv * k + c] == 0) return 0;
    if (piv != c) { for (int j = 0; j < k; ++j) { double t = m[c * k + j]; m[c * k + j] = m[piv * k + j]; m[piv * k + j] = t; } d = -d; }
    d *= m[c * k + c];
    for (int r = c + 1; r < k; ++r) {
      double f = m[r * k + c] / m[c * k + c];
      for (int j = c; j < k; ++j) m[r * k + j] -= f * m[c * k + j];
    }
  }
  return d;
}

static int make_axes(int n, const double* G, const double* r, double* ax, double* zr) {
  double vec[2 * MAXN][MAXN];
  for (int j = 0; j < n; ++j) for (int k = 0; k < n; ++k) vec[j][k] = (j == k);
  for (int j = 0; j < n; ++j) for (int k = 0; k < n; ++k) vec[n + j][k] = G[k * n + j];
  int A = 0, m = n - 1;
  int idx[MAXN];
  for (int t = 0; t < m; ++t) idx[t] = t;
  for (;;) {
    int boxes = 0;
    for (int t = 0; t < m; ++t) boxes += idx[t] < n;
    if (n <= 4 || boxes == 0 || boxes == m) {
      double* v = ax + A * n;
      double norm = 0;
      for (int i = 0; i < n; ++i) {
        double minor[MAXN * MAXN];
        for (int rr = 0, row = 0; rr < n; ++rr) {
          if (rr == i) continue;
          for (int t = 0; t < m; ++t) minor[row * m + t] = vec[idx[t]][rr];
          ++row;
        }
        v[i] = ((i & 1) ? -1 : 1) * (m > 0 ? det_small(minor, m) : 1.0);
        norm += v[i] * v[i];
      }
      if (norm > 0) {
        norm = sqrt(norm);
        double rad = 0;
        for (int i = 0; i < n; ++i) v[i] /= norm;
        for (int j = 0; j < n; ++j) {
          double pj = 0;
          for (int k = 0; k < n; ++k) pj += v[k] * G[k * n + j];
          rad += fabs(pj);
        }
        for (int k = 0; k < n; ++k) rad += fabs(v[k]) * r[k];
        zr[A] = rad;
        ++A;
      }
    }
    int t = m - 1;   /* next (n - 1)-subset of 0..2n-1 */
    while (t >= 0 && idx[t] == 2 * n - m + t) --t;
    if (t < 0) break;
    ++idx[t];
    for (int u = t + 1; u < m; ++u) idx[u] = idx[u - 1] + 1;
  }
  return A;
}

/* for each zonotope {z + G v} (+) [-r, r]: the one domain that every cell it meets belongs to,
   descending a pyramid of labels (level L: the domain of a cell whose coarse cells are all clean
   and of one domain, else -1) from the level where its box hull spans a few cells, down to the
   fine cells of mixed blocks; -1 if it meets the band or two domains, -2 if no cell */
int domains(int n, long long P, const double* z, const double* G, const double* r,
            const double* lo, const double* span, int coarse, int fine,
            const int* pyramid, const long long* offsets, const long long* blocks, long long M,
            const int* bd, long long* out, int nthreads) {
  long long p;
  int s_lev = fine - coarse;
  long long bsize = 1LL << (n * s_lev);
  #pragma omp parallel for num_threads(nthreads) schedule(dynamic, 256)
  for (p = 0; p < P; ++p) {
    double ax[800 * MAXN], zr[800];
    const double* zp = z + p * n;
    int A = make_axes(n, G + p * n * n, r + p * n, ax, zr);
    double half[MAXN];
    double hmax = 0;
    for (int k = 0; k < n; ++k) {
      half[k] = r[p * n + k];
      for (int j = 0; j < n; ++j) half[k] += fabs(G[p * n * n + k * n + j]);
      double rel = half[k] / span[k];
      if (rel > hmax) hmax = rel;
    }
    int L0 = 0;   /* the finest level whose cells are at least as wide as the box hull */
    while (L0 < coarse && ldexp(1.0, -(L0 + 1)) >= 2 * hmax) ++L0;
    long long res = 1LL << L0, a[MAXN], b[MAXN], cur[MAXN];
    int outside = 0;
    for (int k = 0; k < n; ++k) {
      double w = span[k] / res;
      double lo_k = floor((zp[k] - half[k] - lo[k]) / w), hi_k = floor((zp[k] + half[k] - lo[k]) / w);
      if (hi_k < 0 || lo_k > res - 1) outside = 1;
      a[k] = lo_k < 0 ? 0 : (long long)lo_k;
      b[k] = hi_k > res - 1 ? res - 1 : (long long)hi_k;
      cur[k] = a[k];
    }
    long long seen = -3;
    if (!outside) for (;;) {
      long long stack_c[256 * MAXN];
      int stack_l[256];
      int top = 1;
      stack_l[0] = L0;
      for (int k = 0; k < n; ++k) stack_c[k] = cur[k];
      while (top > 0 && seen != -1) {
        --top;
        int L = stack_l[top];
        long long c[MAXN];
        double pc[MAXN], e[MAXN];
        double scale = ldexp(1.0, -L);
        for (int k = 0; k < n; ++k) {
          c[k] = stack_c[top * MAXN + k];
          double w = span[k] * scale;
          pc[k] = lo[k] + ((double)c[k] + 0.5) * w;
          e[k] = 0.5 * w;
        }
        if (!meets(n, A, zp, ax, zr, pc, e)) continue;
        long long flat = 0, resL = 1LL << L;
        for (int k = 0; k < n; ++k) flat = flat * resL + c[k];
        long long d = pyramid[offsets[L] + flat];
        if (d >= 0) {
          if (seen == -3) seen = d; else if (seen != d) seen = -1;
        } else if (L < coarse) {
          for (int child = 0; child < (1 << n); ++child) {
            for (int k = 0; k < n; ++k) stack_c[top * MAXN + k] = 2 * c[k] + ((child >> k) & 1);
            stack_l[top] = L + 1;
            ++top;
          }
        } else {
          long long lo_i = 0, hi_i = M - 1, found = -1;
          while (lo_i <= hi_i) {
            long long mid = (lo_i + hi_i) / 2;
            if (blocks[mid] == flat) { found = mid; break; }
            if (blocks[mid] < flat) lo_i = mid + 1; else hi_i = mid - 1;
          }
          seen = (found < 0) ? -1 : block_cells(n, A, zp, ax, zr, lo, span, coarse, c, fine,
                                                bd + found * bsize, s_lev, seen);
        }
      }
      if (seen == -1) break;
      int k = n - 1;
      while (k >= 0 && cur[k] == b[k]) { cur[k] = a[k]; --k; }
      if (k < 0) break;
      ++cur[k];
    }
    out[p] = (seen == -3) ? -2 : seen;
  }
  return 0;
}

/* the fine cells met by each zonotope {z + G v} (+) [-r, r], set in the bitmap: the axes computed
   here, the thinnest against a fine cell first (they separate most cells), then `piece` */
int mark_pieces(int n, long long P, const double* z, const double* G, const double* r, const double* lo,
                const double* span, int start, int fine, uint64_t* bm, int nthreads) {
  long long p;
  #pragma omp parallel for num_threads(nthreads) schedule(dynamic, 64)
  for (p = 0; p < P; ++p) {
    double ax[800 * MAXN], zr[800], key[800];
    int A = make_axes(n, G + p * n * n, r + p * n, ax, zr);
    double cell[MAXN];
    for (int k = 0; k < n; ++k) cell[k] = 0.5 * ldexp(span[k], -fine);
    for (int a = 0; a < A; ++a) {
      double e = 0;
      for (int k = 0; k < n; ++k) e += fabs(ax[a * n + k]) * cell[k];
      key[a] = zr[a] / (e + 1e-300);
    }
    for (int a = 1; a < A; ++a) {     /* insertion sort of the axes by key */
      double kk = key[a], zz = zr[a], v[MAXN];
      for (int k = 0; k < n; ++k) v[k] = ax[a * n + k];
      int b = a - 1;
      while (b >= 0 && key[b] > kk) {
        key[b + 1] = key[b]; zr[b + 1] = zr[b];
        for (int k = 0; k < n; ++k) ax[(b + 1) * n + k] = ax[b * n + k];
        --b;
      }
      key[b + 1] = kk; zr[b + 1] = zz;
      for (int k = 0; k < n; ++k) ax[(b + 1) * n + k] = v[k];
    }
    const double* zp = z + p * n;
    long long res = 1LL << start, a0[MAXN], b0[MAXN];
    int outside = 0;
    for (int k = 0; k < n; ++k) {
      double half = r[p * n + k];
      for (int j = 0; j < n; ++j) half += fabs(G[p * n * n + k * n + j]);
      double w = span[k] / res;
      double lo_k = floor((zp[k] - half - lo[k]) / w), hi_k = floor((zp[k] + half - lo[k]) / w);
      if (hi_k < 0 || lo_k > res - 1) outside = 1;
      a0[k] = lo_k < 0 ? 0 : (long long)lo_k;
      b0[k] = hi_k > res - 1 ? res - 1 : (long long)hi_k;
    }
    if (!outside) piece(n, A, zp, ax, zr, lo, span, start, fine, a0, b0, bm);
  }
  return 0;
}

/* the set bits of a bitmap, in increasing order (Morton indices of the fine cells) */
long long extract(const uint64_t* bm, long long words, long long* out) {
  long long m = 0;
  for (long long w = 0; w < words; ++w) {
    uint64_t v = bm[w];
    while (v) {
      int t = __builtin_ctzll(v);
      if (out) out[m] = ((long long)w << 6) + t;
      ++m;
      v &= v - 1;
    }
  }
  return m;
}
"""


def separating_axes(G: np.ndarray) -> np.ndarray:
    """(P, A, n) candidate separating axes of a box and each zonotope with generators G (P, n, n):
    the normals of the hyperplanes spanned by n - 1 of the 2n generators (box axes and the
    zonotope's), i.e. generalised cross products. For n > 4, only the box normals and the
    zonotope's facet normals (fewer axes: still sound, a little more is marked)."""
    P, n, _ = G.shape
    if n == 3:  # the 15 axes of the separating-axis test of two parallelepipeds, by cross products
        E = np.broadcast_to(np.eye(3), (P, 3, 3))
        g = np.transpose(G, (0, 2, 1))                            # g[:, j] is generator j
        axes = [E[:, k] for k in range(3)] + [np.cross(g[:, i], g[:, j]) for i, j in ((0, 1), (1, 2), (0, 2))]
        axes += [np.cross(E[:, k], g[:, j]) for k in range(3) for j in range(3)]
        A = np.stack(axes, axis=1)
        norm = np.linalg.norm(A, axis=2, keepdims=True)
        return np.where(norm > 0, A / np.where(norm > 0, norm, 1.0), 0.0)
    vectors = np.concatenate([np.broadcast_to(np.eye(n), (P, n, n)), G], axis=2)   # columns
    combos = list(itertools.combinations(range(2 * n), n - 1))
    if n > 4:
        combos = [c for c in combos if all(k >= n for k in c) or all(k < n for k in c)]
    axes = []
    for combo in combos:
        V = vectors[:, :, list(combo)]                                 # (P, n, n - 1)
        normal = np.empty((P, n))
        for i in range(n):
            minor = np.delete(V, i, axis=1)
            normal[:, i] = (-1) ** i * (np.linalg.det(minor) if n > 1 else 1.0)
        axes.append(normal)
    A = np.stack(axes, axis=1)
    norm = np.linalg.norm(A, axis=2, keepdims=True)
    return np.where(norm > 0, A / np.where(norm > 0, norm, 1.0), 0.0)


def library():
    """The compiled marking and labelling code (cached on disk), None without a compiler."""
    lib = compile_c(SOURCE, "raster")
    if lib is None:
        return None
    lib.domains.restype = ctypes.c_int
    lib.domains.argtypes = [ctypes.c_int, ctypes.c_longlong] + [ctypes.c_void_p] * 5 \
        + [ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_longlong,
           ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int]
    lib.mark_pieces.restype = ctypes.c_int
    lib.mark_pieces.argtypes = [ctypes.c_int, ctypes.c_longlong] + [ctypes.c_void_p] * 5 \
        + [ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_int]
    lib.extract.restype = ctypes.c_longlong
    lib.extract.argtypes = [ctypes.c_void_p, ctypes.c_longlong, ctypes.c_void_p]
    return lib


def _c(a, dtype=np.float64):
    return np.ascontiguousarray(a, dtype=dtype)


def start_cells(z, half, lo, span, level):
    """The integer bounding range [a, b] (P, n) of each zonotope's box hull at ``level``, clipped."""
    res = 1 << level
    w = span / res
    a = np.clip(np.floor((z - half - lo) / w), 0, res - 1).astype(np.int64)
    b = np.clip(np.floor((z + half - lo) / w), 0, res - 1).astype(np.int64)
    inside = np.all((z + half >= lo) & (z - half <= lo + span), axis=1)
    return a, b, inside


def mark_zonotopes(z: np.ndarray, G: np.ndarray, r: np.ndarray, lo: np.ndarray, span: np.ndarray, fine: int,
                   start: int) -> np.ndarray:
    """Sorted Morton indices (bit b of axis k at position b n + k) of the fine cells (2^fine per
    axis) met by the zonotopes {z + G v : |v| <= 1} ⊕ [-r, r] (z, r (P, n); G (P, n, n)), each
    descending from the cells of its box hull at level ``start``."""
    P, n = z.shape
    lib = library()
    if lib is None or n > 6 or n * fine > 36:
        axes = separating_axes(G)
        zrad = np.abs(np.einsum("pak,pkj->paj", axes, G)).sum(axis=2) + np.einsum("pak,pk->pa", np.abs(axes), r)
        half = np.abs(G).sum(axis=2) + r
        a, b, inside = start_cells(z, half, lo, span, start)
        return mark_numpy(z[inside], axes[inside], zrad[inside], a[inside], b[inside], lo, span, fine, start)
    words = ((1 << (n * fine)) + 63) // 64
    bm = np.zeros(words, dtype=np.uint64)
    z, G, r, lo, span = _c(z), _c(G), _c(r), _c(lo), _c(span)
    lib.mark_pieces(n, len(z), z.ctypes.data, G.ctypes.data, r.ctypes.data, lo.ctypes.data, span.ctypes.data,
                    start, fine, bm.ctypes.data, threads())
    m = lib.extract(bm.ctypes.data, len(bm), None)
    out = np.empty(m, dtype=np.int64)
    lib.extract(bm.ctypes.data, len(bm), out.ctypes.data)
    return out


def mark_numpy(z, axes, zrad, a, b, lo, span, fine, start, chunk: int = 1_000_000) -> np.ndarray:
    """The same marking as the C code, level by level over (piece, cell) pairs with numpy."""
    P, n = z.shape
    pid, cells = _box_pairs(a, b)
    bits = (np.arange(1 << n)[:, None] >> np.arange(n)[None]) & 1
    absax = np.abs(axes)
    found = []
    for level in range(start, fine + 1):
        w = span / (1 << level)
        keep = np.zeros(len(pid), dtype=bool)
        for s in range(0, len(pid), chunk):
            pp, cc = pid[s:s + chunk], cells[s:s + chunk]
            p = lo + (cc + 0.5) * w
            d = np.einsum("rak,rk->ra", axes[pp], z[pp] - p)
            rad = zrad[pp] + absax[pp] @ (w / 2)
            keep[s:s + chunk] = np.all(np.abs(d) <= rad * (1 + SLACK) + 1e-300, axis=1)
        pid, cells = pid[keep], cells[keep]
        if level == fine:
            found.append(morton(cells, fine))
        else:
            cells = (2 * cells[:, None, :] + bits[None]).reshape(-1, n)
            pid = np.repeat(pid, 1 << n)
    return np.unique(np.concatenate(found)) if found else np.empty(0, dtype=np.int64)


def _box_pairs(a, b):
    """(zonotope, cell) pairs for the integer boxes [a, b] (P, n) of cells."""
    n = a.shape[1]
    pid, cells = [], []
    ext = b - a + 1
    for e in np.unique(ext, axis=0):
        sel = np.flatnonzero((ext == e).all(axis=1))
        offs = np.stack(np.meshgrid(*[np.arange(k) for k in e], indexing="ij"), -1).reshape(-1, n)
        pid.append(np.repeat(sel, len(offs)))
        cells.append((a[sel][:, None, :] + offs[None]).reshape(-1, n))
    if not pid:
        return np.empty(0, dtype=np.int64), np.empty((0, n), dtype=np.int64)
    return np.concatenate(pid), np.concatenate(cells)


def label_pyramid(js) -> tuple[np.ndarray, np.ndarray]:
    """Levels 0..coarse of the joint grid as label arrays (C order each, concatenated): a cell's
    label is the domain of all its coarse cells when they are all clean and of one domain, else -1.
    Returns the labels and the offset of each level."""
    n, C = js.n, js.coarse
    sizes = [1 << (n * L) for L in range(C + 1)]
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    out = np.empty(sum(sizes), dtype=np.int32)        # written in place: a 512^3 grid's copies cost seconds
    level = out[offsets[C]:].reshape((1 << C,) * n)
    level[...] = js.coarse_domain.reshape(level.shape)
    for L in range(C - 1, -1, -1):
        lo, hi = blocks_of_cells(level, np.minimum), blocks_of_cells(level, np.maximum)
        level = out[offsets[L]:offsets[L] + sizes[L]].reshape(lo.shape)
        np.copyto(level, np.where(lo == hi, lo, -1))
    return out, offsets


def zonotope_domains(z, G, r, js) -> np.ndarray:
    """For each zonotope {z + G v : |v| <= 1} ⊕ [-r, r] (z, r (P, n), G (P, n, n)), the one joint-space
    domain of ``js`` that every cell it meets belongs to; -1 where it meets the band or two
    domains, -2 where it meets no cell of the joint box."""
    P, n = z.shape
    lib = library()
    if lib is None or n > 6:
        return domains_numpy(z, G, r, js)
    out = np.empty(P, dtype=np.int64)
    pyramid, offsets = js.label_pyramid
    z_, G_, r_ = _c(z), _c(G), _c(r)
    lo, span = _c(js.lo), _c(js.span)
    blocks = _c(js.blocks, np.int64)
    bd = _c(js.block_domain, np.int32)
    lib.domains(n, P, z_.ctypes.data, G_.ctypes.data, r_.ctypes.data, lo.ctypes.data, span.ctypes.data,
                js.coarse, js.fine, pyramid.ctypes.data, offsets.ctypes.data, blocks.ctypes.data, len(blocks),
                bd.ctypes.data, out.ctypes.data, threads())
    return out


def domains_numpy(z, G, r, js, chunk: int = 1_000_000) -> np.ndarray:
    """The cells met as in the C code of `zonotope_domains` (coarse cells of the box hulls, then the
    fine cells of mixed blocks), over (zonotope, cell) pairs with numpy: the same domains."""
    from_axes = separating_axes(G)
    P, n = z.shape
    axes = from_axes
    zrad = np.abs(np.einsum("pak,pkj->paj", axes, G)).sum(axis=2) + np.einsum("pak,pk->pa", np.abs(axes), r)
    half = np.abs(G).sum(axis=2) + r
    out = np.full(P, -2, dtype=np.int64)
    a, b, inside = start_cells(z, half, js.lo, js.span, js.coarse)
    keep_rows = np.flatnonzero(inside)
    z, axes, zrad, a, b = z[keep_rows], axes[keep_rows], zrad[keep_rows], a[keep_rows], b[keep_rows]
    P = len(z)
    pid, cells = _box_pairs(a, b)
    absax = np.abs(axes)
    shape_c = (1 << js.coarse,) * n
    seen = np.full(P, -3, dtype=np.int64)
    conflict = np.zeros(P, dtype=bool)

    def note(p, labels):
        # the domains met: the band (-1) or two different ones make a conflict
        conflict[p[labels < 0]] = True
        ok = labels >= 0
        p, labels = p[ok], labels[ok]
        order = np.lexsort((labels, p))
        p, labels = p[order], labels[order]
        firsts = np.concatenate([[True], p[1:] != p[:-1]]) if len(p) else np.zeros(0, dtype=bool)
        two = np.concatenate([[False], (p[1:] == p[:-1]) & (labels[1:] != labels[:-1])]) if len(p) else firsts
        conflict[p[two]] = True
        pf, lf = p[firsts], labels[firsts]
        fresh = seen[pf] == -3
        conflict[pf[~fresh & (seen[pf] != lf)]] = True
        seen[pf[fresh]] = lf[fresh]

    def passing(pp, cc, level):
        w = js.span / (1 << level)
        keep = np.zeros(len(pp), dtype=bool)
        for s_ in range(0, len(pp), chunk):
            p_, c_ = pp[s_:s_ + chunk], cc[s_:s_ + chunk]
            d = np.einsum("rak,rk->ra", axes[p_], z[p_] - (js.lo + (c_ + 0.5) * w))
            keep[s_:s_ + chunk] = np.all(np.abs(d) <= (zrad[p_] + absax[p_] @ (w / 2)) * (1 + SLACK) + 1e-300,
                                         axis=1)
        return keep

    keep = passing(pid, cells, js.coarse)
    pid, cells = pid[keep], cells[keep]
    flat = np.ravel_multi_index(cells.T, shape_c) if len(cells) else np.empty(0, dtype=np.int64)
    d = js.coarse_domain[flat].astype(np.int64)
    note(pid[d >= 0], d[d >= 0])
    mixed = d < 0
    pid, cells, flat = pid[mixed], cells[mixed], flat[mixed]
    blk = np.searchsorted(js.blocks, flat)
    s_lev = js.fine - js.coarse
    offs = np.stack(np.meshgrid(*[np.arange(1 << s_lev)] * n, indexing="ij"), -1).reshape(-1, n)
    pid = np.repeat(pid, len(offs))
    blk = np.repeat(blk, len(offs))
    fine_cells = (np.repeat(cells, len(offs), axis=0) << s_lev) + np.tile(offs, (len(cells), 1))
    local = np.tile(np.arange(len(offs)), len(cells))
    keep = passing(pid, fine_cells, js.fine)
    note(pid[keep], js.block_domain[blk[keep], local[keep]].astype(np.int64))
    out[keep_rows] = np.where(conflict, -1, np.where(seen == -3, -2, seen))
    return out
