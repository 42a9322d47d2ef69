"""The joint-space grid's blocks and the volumes of its domains, in C: one pass over the cells.

`band_blocks` and `label_blocks` turn the band's fine cells (sorted Morton indices) into the
mixed blocks, as 64-bit masks, and the components of their clean cells (numpy's way: eight
temporaries of the band's size and `ndimage.label` over the stacked blocks, 10 s at the fine
preset). `count_labels` counts each domain's cells in a label array (the clean coarse cells, the clean
fine cells of the blocks); `band_shares` gives each domain its share of the band, a band cell
split equally among the domains of its clean face neighbours inside its block, as
`JointSpace.territory_volumes` defines it. At the fine preset the arrays hold 134 million
coarse and 150 million fine cells, where numpy's masks and bincounts took 20 s; numpy does the
same where no C compiler is found (`analyser.sets.jointspace`).
"""

from __future__ import annotations

import ctypes
from functools import lru_cache

import numpy as np

from ..numerics.ccompile import compile_c

__all__ = ["count_labels", "band_shares", "band_blocks", "label_blocks", "MAX_N"]

MAX_N = 8   # face neighbours of a cell: at most 2 n, held on the stack

SOURCE = r"""
#include <stdint.h>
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
                       int32_t* out) {
  int cells = 1;
  for (int k = 0; k < n; ++k) cells *= s;
  long long next = 0;
  for (long long b = 0; b < M; ++b) {
    uint64_t w = words[b];
    int parent[64], label[64];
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
      if (!label[r]) label[r] = (int)(++next);
      o[c] = label[r];
    }
  }
  return next;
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
                                 ctypes.c_void_p]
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
    nf = lib.label_blocks(words.ctypes.data, len(words), s, n, morton_of.ctypes.data, out.ctypes.data)
    return out, int(nf)
