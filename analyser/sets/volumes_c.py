"""The joint-space grid's blocks and the volumes of its domains, in C: one pass over the cells.

`band_blocks` and `label_blocks` turn the band's fine cells (sorted Morton indices) into the
mixed blocks, as 64-bit masks, and the components of their clean cells (numpy's way: eight
temporaries of the band's size and `ndimage.label` over the stacked blocks, 10 s at the fine
preset). `count_labels` counts each domain's cells in a label array (the clean coarse cells, the clean
fine cells of the blocks); `band_shares` gives each domain its share of the band, a band cell
split equally among the domains of its clean face neighbours inside its block, as
`JointSpace.territory_volumes` defines it; `compress_grid` compresses the coarse grid into the
2^n-tree of its uniform blocks (`analyser.sets.tree.tree_from_grid`), `relabel` maps labels in
place. At the fine preset the arrays hold 134 million coarse and 150 million fine cells, where
numpy's masks and bincounts took 20 s; numpy does the same where no C compiler is found
(`analyser.sets.jointspace`, `analyser.sets.tree`).
"""

from __future__ import annotations

import ctypes
from functools import lru_cache

import numpy as np

from ..numerics.ccompile import compile_c, threads

__all__ = ["count_labels", "band_shares", "band_blocks", "label_blocks", "compress_grid", "relabel", "MAX_N"]

MAX_N = 8   # face neighbours of a cell: at most 2 n, held on the stack

SOURCE = r"""
#include <stdint.h>
#include <stdlib.h>
/* the blocks of the sorted band indices (B): the distinct codes band >> shift, and the mask of
   each (bit t: the block's cell of Morton-local index t); returns their number (count only
   when codes is NULL) */
long long band_blocks(const int64_t* band, long long B, int shift, int64_t* codes, uint64_t* words) {
  long long m = -1;
  int64_t prev = -1;
  for (long long i = 0; i < B; ++i) {
    int64_t c = band[i] >> shift;
    if (c != prev) {
      ++m;
      prev = c;
      if (codes) { codes[m] = c; words[m] = 0; }
    }
    if (codes) words[m] |= (uint64_t)1 << (band[i] & ((1LL << shift) - 1));
  }
  return m + 1;
}

static int root(int* parent, int c) {
  while (parent[c] != c) { parent[c] = parent[parent[c]]; c = parent[c]; }
  return c;
}

/* the components of the clean cells inside each block (face connectivity; cells <= 64 in C
   order, morton_of[c] the Morton-local index of cell c): labels 1, 2, ... numbered over the
   blocks in order and inside a block by their first cell, 0 in the band (ndimage.label's
   numbering over the stacked blocks); returns the number of labels */
long long label_blocks(const uint64_t* words, long long M, int s, int n, const int32_t* morton_of,
                       int32_t* out, int nthreads) {
  int cells = 1;
  for (int k = 0; k < n; ++k) cells *= s;
  int64_t* first = (int64_t*)malloc((M + 1) * sizeof(int64_t));   /* each block's labels: 1 .. its count */
  if (!first) return -1;
  #pragma omp parallel for num_threads(nthreads) schedule(static, 1024)
  for (long long b = 0; b < M; ++b) {
    uint64_t w = words[b];
    int parent[64], label[64], next = 0;
    for (int c = 0; c < cells; ++c) { parent[c] = c; label[c] = 0; }
    for (int c = 0; c < cells; ++c) {
      if ((w >> morton_of[c]) & 1) continue;
      int stride = 1;
      for (int k = n - 1; k >= 0; --k) {    /* the last axis varies fastest */
        int x = (c / stride) % s;
        int d = c - stride;
        if (x > 0 && !((w >> morton_of[d]) & 1)) {
          int ra = root(parent, c), rb = root(parent, d);
          if (ra != rb) { if (ra < rb) parent[rb] = ra; else parent[ra] = rb; }
        }
        stride *= s;
      }
    }
    int32_t* o = out + b * cells;
    for (int c = 0; c < cells; ++c) {
      if ((w >> morton_of[c]) & 1) { o[c] = 0; continue; }
      int r = root(parent, c);
      if (!label[r]) label[r] = ++next;
      o[c] = label[r];
    }
    first[b + 1] = next;
  }
  first[0] = 0;
  for (long long b = 0; b < M; ++b) first[b + 1] += first[b];   /* then numbered over the blocks in order */
  #pragma omp parallel for num_threads(nthreads) schedule(static, 1024)
  for (long long b = 0; b < M; ++b) {
    int32_t* o = out + b * cells;
    const int32_t add = (int32_t)first[b];
    if (add) for (int c = 0; c < cells; ++c) if (o[c]) o[c] += add;
  }
  long long total = first[M];
  free(first);
  return total;
}
/* the 2^n-tree of the uniform blocks of a label grid (2^D cells per axis, C order): each leaf a
   block whose cells share one label and whose parent's do not, in Morton order (children k =
   0 .. 2^n - 1 of a block, bit i of k on axis i); writes the first cap of them, returns their number */
static int uniform_box(const int32_t* g, int n, int D, const int64_t* c, int L, int32_t* value) {
  int64_t size = (int64_t)1 << (D - L), idx[8], stride[8], st = 1, first = 0;
  for (int k = n - 1; k >= 0; --k) { stride[k] = st; first += c[k] * size * st; st <<= D; idx[k] = 0; }
  const int32_t v = g[first];
  for (;;) {   /* the box's rows along the last axis, each contiguous */
    int64_t off = first;
    for (int k = 0; k < n - 1; ++k) off += idx[k] * stride[k];
    const int32_t* row = g + off;
    for (int64_t t = 0; t < size; ++t)
      if (row[t] != v) return 0;
    int k = n - 2;
    while (k >= 0 && ++idx[k] == size) { idx[k] = 0; --k; }
    if (k < 0) break;
  }
  *value = v;
  return 1;
}
static void compress(const int32_t* g, int n, int D, int64_t* c, int L, long long* m, long long cap,
                     int8_t* levels, int64_t* coords, int32_t* labels) {
  int32_t v;
  if (L == D || uniform_box(g, n, D, c, L, &v)) {
    if (*m < cap) {
      if (L == D) {
        int64_t off = 0, st = 1;
        for (int k = n - 1; k >= 0; --k) { off += c[k] * st; st <<= D; }
        v = g[off];
      }
      levels[*m] = (int8_t)L;
      for (int k = 0; k < n; ++k) coords[*m * n + k] = c[k];
      labels[*m] = v;
    }
    ++*m;
    return;
  }
  int64_t child[8];
  for (int b = 0; b < (1 << n); ++b) {
    for (int k = 0; k < n; ++k) child[k] = 2 * c[k] + ((b >> k) & 1);
    compress(g, n, D, child, L + 1, m, cap, levels, coords, labels);
  }
}
long long compress_grid(const int32_t* grid, int n, int D, long long cap, int8_t* levels, int64_t* coords,
                        int32_t* labels) {
  int64_t c[8] = {0};
  long long m = 0;
  compress(grid, n, D, c, 0, &m, cap, levels, coords, labels);
  return m;
}
/* a[i] = lut[a[i]] in place, for values that index lut */
int relabel(int32_t* a, long long N, const int32_t* lut, int nthreads) {
  #pragma omp parallel for num_threads(nthreads) schedule(static)
  for (long long i = 0; i < N; ++i) a[i] = lut[a[i]];
  return 0;
}
/* counts[d] += 1 for each label 0 <= d < D of labels (N) */
int count_labels(const int32_t* labels, long long N, int D, long long* counts) {
  for (long long i = 0; i < N; ++i) {
    int32_t d = labels[i];
    if (d >= 0 && d < D) counts[d]++;
  }
  return 0;
}
/* each band cell (< 0) of the blocks bd (M, s^n, C order inside a block) adds 1 / m to each of
   its m clean face neighbours' domains inside the block */
int band_shares(const int32_t* bd, long long M, int s, int n, int D, double* out) {
  long long cells = 1;
  for (int k = 0; k < n; ++k) cells *= s;
  for (long long b = 0; b < M; ++b) {
    const int32_t* blk = bd + b * cells;
    for (long long c = 0; c < cells; ++c) {
      if (blk[c] >= 0) continue;
      int32_t lab[16];
      int m = 0;
      long long stride = 1;
      for (int k = n - 1; k >= 0; --k) {    /* the last axis varies fastest */
        long long x = (c / stride) % s;
        if (x > 0 && blk[c - stride] >= 0) lab[m++] = blk[c - stride];
        if (x < s - 1 && blk[c + stride] >= 0) lab[m++] = blk[c + stride];
        stride *= s;
      }
      for (int t = 0; t < m; ++t)
        if (lab[t] < D) out[lab[t]] += 1.0 / m;
    }
  }
  return 0;
}
"""


@lru_cache(maxsize=1)
def library():
    lib = compile_c(SOURCE, "volumes")
    if lib is None:
        return None
    lib.count_labels.restype = ctypes.c_int
    lib.count_labels.argtypes = [ctypes.c_void_p, ctypes.c_longlong, ctypes.c_int, ctypes.c_void_p]
    lib.band_blocks.restype = ctypes.c_longlong
    lib.band_blocks.argtypes = [ctypes.c_void_p, ctypes.c_longlong, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    lib.label_blocks.restype = ctypes.c_longlong
    lib.label_blocks.argtypes = [ctypes.c_void_p, ctypes.c_longlong, ctypes.c_int, ctypes.c_int, ctypes.c_void_p,
                                 ctypes.c_void_p, ctypes.c_int]
    lib.compress_grid.restype = ctypes.c_longlong
    lib.compress_grid.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_longlong, ctypes.c_void_p,
                                  ctypes.c_void_p, ctypes.c_void_p]
    lib.relabel.restype = ctypes.c_int
    lib.relabel.argtypes = [ctypes.c_void_p, ctypes.c_longlong, ctypes.c_void_p, ctypes.c_int]
    lib.band_shares.restype = ctypes.c_int
    lib.band_shares.argtypes = [ctypes.c_void_p, ctypes.c_longlong, ctypes.c_int, ctypes.c_int, ctypes.c_int,
                                ctypes.c_void_p]
    return lib


def count_labels(labels: np.ndarray, D: int) -> np.ndarray | None:
    """(D,) int64: how many entries of ``labels`` equal each of 0..D-1; None without a compiler."""
    lib = library()
    if lib is None:
        return None
    labels = np.ascontiguousarray(labels, dtype=np.int32)
    out = np.zeros(D, dtype=np.int64)
    lib.count_labels(labels.ctypes.data, labels.size, D, out.ctypes.data)
    return out


def band_shares(block_domain: np.ndarray, s: int, n: int, D: int) -> np.ndarray | None:
    """(D,) the band cells' shares (in fine cells) of each domain, from the blocks' labels
    (M, s^n); None without a compiler or for n > MAX_N."""
    lib = library()
    if lib is None or n > MAX_N:
        return None
    bd = np.ascontiguousarray(block_domain, dtype=np.int32)
    out = np.zeros(D)
    lib.band_shares(bd.ctypes.data, len(bd), s, n, D, out.ctypes.data)
    return out


def band_blocks(band: np.ndarray, shift: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The distinct block codes ``band >> shift`` of the sorted band indices and each block's mask
    (uint64, bit t: its cell of Morton-local index t; shift <= 6); None without a compiler."""
    lib = library()
    if lib is None or shift > 6:
        return None
    band = np.ascontiguousarray(band, dtype=np.int64)
    M = lib.band_blocks(band.ctypes.data, len(band), shift, None, None)
    codes, words = np.empty(M, dtype=np.int64), np.empty(M, dtype=np.uint64)
    lib.band_blocks(band.ctypes.data, len(band), shift, codes.ctypes.data, words.ctypes.data)
    return codes, words


def compress_grid(grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The leaves of the 2^n-tree of the uniform blocks of a label grid (2^D cells per axis): their
    levels (int8), coordinates (M, n) and labels (int32), in Morton order; None without a
    compiler or for n > MAX_N."""
    lib = library()
    n = grid.ndim
    if lib is None or n > MAX_N:
        return None
    D = int(grid.shape[0]).bit_length() - 1
    g = np.ascontiguousarray(grid, dtype=np.int32)
    cap = min(g.size, max(1 << 16, g.size // 8))   # a guess; the exact number on a second pass if short
    while True:
        levels, coords, labels = np.empty(cap, dtype=np.int8), np.empty((cap, n), dtype=np.int64), \
            np.empty(cap, dtype=np.int32)
        M = lib.compress_grid(g.ctypes.data, n, D, cap, levels.ctypes.data, coords.ctypes.data, labels.ctypes.data)
        if M <= cap:
            return levels[:M].copy(), coords[:M].copy(), labels[:M].copy()
        cap = M


def relabel(a: np.ndarray, lut: np.ndarray) -> bool:
    """a[...] = lut[a] in place (int32 arrays; a's values must index lut: not checked, as the
    callers' labels do by construction); False (a unchanged) without a compiler."""
    lib = library()
    if lib is None or a.dtype != np.int32 or not a.flags.c_contiguous:
        return False
    lut = np.ascontiguousarray(lut, dtype=np.int32)
    lib.relabel(a.ctypes.data, a.size, lut.ctypes.data, threads())
    return True


def label_blocks(words: np.ndarray, s: int, n: int, morton_of: np.ndarray) -> tuple[np.ndarray, int] | None:
    """(M, s^n) int32 labels of the clean cells' components inside each block (masks ``words``,
    ``morton_of`` (s^n,) the Morton-local index of each C-order cell), numbered as
    ``ndimage.label`` numbers them over the stacked blocks, and their number; None without a
    compiler or for blocks of more than 64 cells."""
    lib = library()
    if lib is None or s ** n > 64:
        return None
    words = np.ascontiguousarray(words, dtype=np.uint64)
    morton_of = np.ascontiguousarray(morton_of, dtype=np.int32)
    out = np.empty((len(words), s ** n), dtype=np.int32)
    nf = lib.label_blocks(words.ctypes.data, len(words), s, n, morton_of.ctypes.data, out.ctypes.data, threads())
    if nf < 0:
        raise MemoryError("label_blocks: no memory for the blocks' label offsets")
    return out, int(nf)
