"""The volumes of the joint-space domains on the two-level grid, in C: one pass over the cells.

`count_labels` counts each domain's cells in a label array (the clean coarse cells, the clean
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

__all__ = ["count_labels", "band_shares", "MAX_N"]

MAX_N = 8   # face neighbours of a cell: at most 2 n, held on the stack

SOURCE = r"""
#include <stdint.h>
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
