"""A 2^n-tree over a box, stored as arrays of leaves, with periodic axes.

A leaf is a dyadic cell: its level L and its integer coordinates c (0 <= c_i < 2^L), so
that it spans lo + (c + [0, 1]) * (hi - lo) / 2^L. There is no Python object per cell:
a tree is the arrays ``level`` (N,) and ``coords`` (N, n), stored in the Morton order of
their first finest cell, so that finding the leaf that holds a cell is one binary search. Children of c are 2c + b for the 2^n bit vectors b; for n = 2:

        axis 1
          ^
          |  +-----+-----+
          |  |  2  |  3  |      child k has b_i = bit i of k:
          |  +-----+-----+      0 = (0, 0), 1 = (1, 0), 2 = (0, 1), 3 = (1, 1)
          |  |  0  |  1  |
          |  +-----+-----+
          +-----------------> axis 0

`build_tree` subdivides from the root with any vectorised classifier, `refine_tree` some
leaves of an existing tree; `adjacency` gives the
face-adjacent pairs of leaves of any levels, across the seams of periodic axes; `locate`
gives the leaf holding each of an array of points.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .volumes_c import compress_grid

__all__ = ["Tree", "build_tree", "refine_tree", "corners", "tree_from_grid", "tree_to_grid", "blocks_of_cells", "morton",
           "unmorton"]


@dataclass(frozen=True, eq=False)
class Tree:
    """The leaves of a 2^n-tree over the box [lo, hi] (periodic axes wrap around).

    Attributes
    ----------
    lo, hi : (n,) the box.
    periodic : (n,) bool, which axes wrap.
    depth : the deepest level allowed.
    level : (N,) int8, the level of each leaf.
    coords : (N, n) int64, integer coordinates of each leaf at its level.
    """
    lo: np.ndarray
    hi: np.ndarray
    periodic: tuple[bool, ...]
    depth: int
    level: np.ndarray
    coords: np.ndarray

    def __post_init__(self):
        n = len(self.lo)
        if n * self.depth > 60:
            raise ValueError(f"a 2^{n}-tree of depth {self.depth} does not fit 64-bit keys (n * depth <= 60)")
        starts = self._starts(self.level, self.coords)
        order = np.argsort(starts, kind="stable")
        if not np.all(order == np.arange(len(order))):  # store the leaves in Morton order
            object.__setattr__(self, "level", self.level[order])
            object.__setattr__(self, "coords", self.coords[order])
            starts = starts[order]
        object.__setattr__(self, "_starts_sorted", starts)
        object.__setattr__(self, "_order", order)

    @property
    def n(self) -> int:
        return len(self.lo)

    def __len__(self) -> int:
        return len(self.level)

    @property
    def build_order(self) -> np.ndarray:
        """For leaf i in storage order, its index in the arrays the tree was built from."""
        return self._order

    # --- geometry ---------------------------------------------------------------------
    def bounds(self, idx=None) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners (M, n) of the leaves (all, or those indexed by ``idx``); a leaf
        at the seam of a periodic axis reaches one ulp past it (`corners`)."""
        level = self.level if idx is None else self.level[idx]
        coords = self.coords if idx is None else self.coords[idx]
        return corners(self.lo, self.hi, self.periodic, level.astype(np.int64)[:, None], coords)

    def centres(self, idx=None) -> np.ndarray:
        lo, hi = self.bounds(idx)
        return (lo + hi) / 2

    def volumes(self, idx=None) -> np.ndarray:
        level = self.level if idx is None else self.level[idx]
        return float(np.prod(self.hi - self.lo)) / 2.0 ** (self.n * level.astype(float))

    # --- Morton codes and lookups -----------------------------------------------------------
    def _starts(self, level, coords) -> np.ndarray:
        """The Morton code, at the tree's depth, of the first finest cell of each cell (level, coords):
        a leaf covers the codes [start, start + 2^(n (depth - level)))."""
        level = np.asarray(level, dtype=np.int64)
        return morton(coords, self.depth, level) << (self.n * (self.depth - level))

    def find(self, level, coords) -> np.ndarray:
        """The index of the leaf with exactly this level and coordinates, or -1."""
        if len(level) == 0:
            return np.empty(0, dtype=np.int64)
        level = np.asarray(level, dtype=np.int64)
        code = self._starts(level, coords)
        pos = np.minimum(np.searchsorted(self._starts_sorted, code), len(self) - 1)
        return np.where((self._starts_sorted[pos] == code) & (self.level[pos] == level), pos, -1)

    def _containing(self, level, coords) -> np.ndarray:
        """The leaf at level <= ``level`` that contains the cell (level, coords), or -1."""
        if len(level) == 0 or len(self) == 0:
            return np.full(len(level), -1, dtype=np.int64)
        level = np.asarray(level, dtype=np.int64)
        return self._holding(self._starts(level, coords), level)

    def _holding(self, code: np.ndarray, level: np.ndarray) -> np.ndarray:
        """The leaf at level <= ``level`` whose codes hold ``code`` (a finest-cell Morton code), or -1."""
        pos = np.searchsorted(self._starts_sorted, code, side="right") - 1
        pc = np.maximum(pos, 0)
        lev = self.level[pc].astype(np.int64)
        size = np.int64(1) << (self.n * (self.depth - lev))
        ok = (pos >= 0) & (lev <= level) & (code < self._starts_sorted[pc] + size)
        return np.where(ok, pos, -1)

    def locate(self, points: np.ndarray) -> np.ndarray:
        """(M,) index of the leaf holding each point (M, n), -1 outside the box.

        Periodic coordinates are wrapped first; a point on a face between leaves goes to the
        leaf on its upper side.
        """
        p = np.asarray(points, dtype=float).reshape(-1, self.n)
        span = self.hi - self.lo
        u = (p - self.lo) / span
        per = np.array(self.periodic)
        u[:, per] = u[:, per] % 1.0
        inside = np.all((u >= 0) & (u <= 1), axis=1)
        res = 1 << self.depth
        c = np.clip(np.floor(u * res), 0, res - 1).astype(np.int64)
        out = np.full(len(p), -1, dtype=np.int64)
        idx = np.flatnonzero(inside)
        out[idx] = self._holding(morton(c[idx], self.depth), np.full(idx.size, self.depth))
        return out

    # --- adjacency ----------------------------------------------------------------------
    def adjacency(self) -> tuple[np.ndarray, np.ndarray]:
        """Face-adjacent pairs of leaves, each once: arrays (E,) i < j, and the axis of the face.

        For each leaf and each of its 2n faces, the neighbour is the leaf at the same or a
        coarser level that holds the same-level cell across the face; a finer neighbour
        finds this leaf from its own side. Periodic axes wrap. Computed once per tree.
        """
        cached = self.__dict__.get("_adjacency")
        if cached is None:
            cached = self._adjacency_pairs()
            object.__setattr__(self, "_adjacency", cached)
        return cached

    def adjacency_within(self, members: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The face-adjacent pairs of leaves that both lie in ``members`` (N,) bool; not cached.

        Only the members look for neighbours (the finer leaf of a pair always finds the
        coarser), so this costs in proportion to the members, not to the tree.
        """
        i, j, ax = self._adjacency_pairs(np.flatnonzero(members))
        keep = members[i] & members[j]
        return i[keep], j[keep], ax[keep]

    def _adjacency_pairs(self, sources: np.ndarray | None = None):
        """Face-adjacent pairs among the leaves ``sources`` look for: each leaf finds the leaf holding
        its same-level neighbour cell across each face (by dilated-integer arithmetic on its Morton
        code); a neighbour found at a finer level is left to find this leaf itself.

        Each pair is kept once without sorting them all: a pair of one level is found from both
        sides and kept from its lower index; a pair of two levels is found only by the finer leaf.
        (Two leaves touch across one face only; on a periodic axis of two cells at a leaf's level
        both steps reach the same cell, so the upward step is skipped there.)"""
        n, D = self.n, self.depth
        sources = np.arange(len(self)) if sources is None else sources
        level = self.level[sources].astype(np.int64)
        code = self._starts_sorted[sources] >> (n * (D - level))        # Morton codes at their own level
        coords = self.coords[sources]
        found_i, found_j, axes = [], [], []
        for axis in range(n):
            full = np.int64(sum(1 << (b * n + axis) for b in range(D)))
            mask = full & ((np.int64(1) << (n * level)) - 1)            # the axis's bits at each level
            rest = code & ~mask
            for step in (-1, 1):
                if step > 0:
                    moved = ((code | ~mask) + 1) & mask
                    edge = coords[:, axis] == (np.int64(1) << level) - 1
                else:
                    moved = ((code & mask) - 1) & mask
                    edge = coords[:, axis] == 0
                if self.periodic[axis]:
                    ok = (level > 1) if step > 0 else (level > 0)
                else:
                    ok = ~edge
                nb_code = (rest | moved)[ok] << (n * (D - level[ok]))
                nb = self._holding(nb_code, level[ok])
                src = sources[ok]
                nb_level = self.level[np.maximum(nb, 0)]
                hit = (nb >= 0) & ((nb_level < level[ok]) | ((nb_level == level[ok]) & (src < nb)))
                src, nb = src[hit], nb[hit]
                found_i.append(np.minimum(src, nb))
                found_j.append(np.maximum(src, nb))
                axes.append(np.full(len(src), axis, dtype=np.int8))
        i, j, ax = np.concatenate(found_i), np.concatenate(found_j), np.concatenate(axes)
        order = np.argsort(i * len(self) + j)
        return i[order], j[order], ax[order]

    # --- storage ------------------------------------------------------------------------
    def arrays(self, prefix: str) -> dict[str, np.ndarray]:
        return {f"{prefix}lo": self.lo, f"{prefix}hi": self.hi, f"{prefix}periodic": np.array(self.periodic),
                f"{prefix}depth": np.array(self.depth), f"{prefix}level": self.level,
                f"{prefix}coords": self.coords}

    @classmethod
    def from_arrays(cls, data, prefix: str) -> "Tree":
        return cls(lo=np.asarray(data[f"{prefix}lo"]), hi=np.asarray(data[f"{prefix}hi"]),
                   periodic=tuple(bool(v) for v in data[f"{prefix}periodic"]),
                   depth=int(data[f"{prefix}depth"]), level=np.asarray(data[f"{prefix}level"]),
                   coords=np.asarray(data[f"{prefix}coords"]))


def morton(coords: np.ndarray, depth: int, level=None) -> np.ndarray:
    """Morton codes (bit b of axis k at position b n + k) of integer cell coordinates (M, n) of
    cells at ``level`` (an int or (M,) ints; default ``depth``), ``depth`` bits per axis at most."""
    coords = np.asarray(coords, dtype=np.int64)
    n = coords.shape[1] if coords.ndim == 2 else 1
    out = np.zeros(len(coords), dtype=np.int64)
    for bit in range(depth):
        for k in range(n):
            out |= ((coords[:, k] >> bit) & 1) << (bit * n + k)
    return out


def unmorton(m: np.ndarray, n: int, depth: int) -> np.ndarray:
    """Integer cell coordinates (M, n) of Morton codes: the inverse of `morton`."""
    m = np.asarray(m, dtype=np.int64)
    coords = np.zeros((len(m), n), dtype=np.int64)
    for bit in range(depth):
        for k in range(n):
            coords[:, k] |= ((m >> (bit * n + k)) & 1) << bit
    return coords


def _children(coords: np.ndarray) -> np.ndarray:
    n = coords.shape[1]
    bits = (np.arange(1 << n)[:, None] >> np.arange(n)[None, :]) & 1     # (2^n, n)
    return (2 * coords[:, None, :] + bits[None, :, :]).reshape(-1, n)


Classifier = Callable[[np.ndarray, np.ndarray, int, bool], tuple[dict[str, np.ndarray], np.ndarray]]


def corners(lo: np.ndarray, hi: np.ndarray, periodic, level, coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lower and upper corners (M, n) of the cells ``coords`` (M, n) at ``level`` (an int, or
    (M, 1)) of the box [lo, hi]: lo + c w and lo + (c + 1) w, so that two neighbours' faces are
    the same float, at any levels (c w + w can round an ulp away from (c + 1) w, and a surface
    lying in that gap would be in no cell). On a periodic axis the cells at the seam reach one
    ulp past the box: its bounds span a little less than the period in floating point (the true
    pi lies above float(pi)), and a surface lying on the seam (a 3-RPR with similar base and
    platform: det A = 0 on the plane phi = pi) fell between the cells on its two sides, each
    certified of one sign."""
    width = (hi - lo) / 2.0**level
    c_lo = lo + coords * width
    c_hi = lo + (coords + 1) * width
    for i in np.flatnonzero(periodic):
        first = coords[:, i] == 0
        last = coords[:, i] == (np.ones_like(coords[:, i]) << np.ravel(level)) - 1
        c_lo[first, i] = np.nextafter(np.minimum(c_lo[first, i], lo[i]), -np.inf)
        c_hi[last, i] = np.nextafter(np.maximum(c_hi[last, i], hi[i]), np.inf)
    return c_lo, c_hi


def build_tree(lo, hi, periodic, classify: Classifier, depth: int, min_depth: int = 0,
               progress: Callable[[int, int, int], None] | None = None) -> tuple[Tree, dict[str, np.ndarray]]:
    """Subdivide the box from the root until the classifier decides each cell, or ``depth``.

    Parameters
    ----------
    classify : called as classify(cell_lo, cell_hi, level, final) on (M, n) arrays; returns a
        dict of (M,) label arrays and an (M,) bool array ``decided``. With final=True (cells
        at ``depth``) every cell becomes a leaf whatever ``decided`` says.
    min_depth : cells are subdivided regardless of the classifier above this level.
    progress : called as progress(level, cells at this level, leaves so far).

    Returns
    -------
    tree : the leaves (in key order).
    labels : the classifier's labels per leaf (in the tree's order), plus ``decided``.
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    n = len(lo)
    coords = np.zeros((1, n), dtype=np.int64)
    out_level, out_coords, out_labels = [], [], []
    for level in range(depth + 1):
        cell_lo, cell_hi = corners(lo, hi, periodic, level, coords)
        final = level == depth
        if level < min_depth:
            keep = np.zeros(len(coords), dtype=bool)
            labels = None
        else:
            labels, decided = classify(cell_lo, cell_hi, level, final)
            labels = {**labels, "decided": decided}
            keep = np.ones(len(coords), dtype=bool) if final else decided
        if keep.any():
            out_level.append(np.full(keep.sum(), level, dtype=np.int8))
            out_coords.append(coords[keep])
            out_labels.append({k: v[keep] for k, v in labels.items()})
        if progress is not None:
            progress(level, len(coords), sum(len(c) for c in out_coords))
        if final:
            break
        coords = _children(coords[~keep])
        if len(coords) == 0:
            break
    tree = Tree(lo=lo, hi=hi, periodic=tuple(bool(p) for p in periodic), depth=depth,
                level=np.concatenate(out_level), coords=np.concatenate(out_coords))
    names = out_labels[0].keys() if out_labels else []
    merged = {k: np.concatenate([lab[k] for lab in out_labels])[tree.build_order] for k in names}
    return tree, merged


def refine_tree(tree: Tree, labels: dict[str, np.ndarray], split: np.ndarray, classify: Classifier, depth: int,
                progress: Callable[[int, int, int], None] | None = None) -> tuple[Tree, dict[str, np.ndarray]]:
    """Subdivide the leaves ``split`` (N,) bool of ``tree`` until the classifier decides each piece, or ``depth``.

    The other leaves keep their ``labels`` (one array per name, as `build_tree` returns);
    ``classify`` must return the same names. Returns the refined tree and its labels.
    """
    keep = ~np.asarray(split, dtype=bool)
    out_level, out_coords = [tree.level[keep]], [tree.coords[keep]]
    out_labels = [{k: v[keep] for k, v in labels.items()}]
    pending_level = np.repeat(tree.level[~keep].astype(np.int64) + 1, 1 << tree.n)
    pending = _children(tree.coords[~keep])
    for level in range(int(pending_level.min(initial=depth + 1)), depth + 1):
        at = pending_level == level
        coords = pending[at]
        if len(coords):
            cell_lo, cell_hi = corners(tree.lo, tree.hi, tree.periodic, level, coords)
            final = level == depth
            lab, decided = classify(cell_lo, cell_hi, level, final)
            lab = {**lab, "decided": decided}
            done = np.ones(len(coords), dtype=bool) if final else decided
            out_level.append(np.full(done.sum(), level, dtype=np.int8))
            out_coords.append(coords[done])
            out_labels.append({k: v[done] for k, v in lab.items()})
            children = _children(coords[~done])
            pending = np.concatenate([pending[~at], children])
            pending_level = np.concatenate([pending_level[~at], np.full(len(children), level + 1)])
        if progress is not None:
            progress(level, len(coords), sum(len(c) for c in out_coords))
    new = Tree(lo=tree.lo, hi=tree.hi, periodic=tree.periodic, depth=max(depth, tree.depth),
               level=np.concatenate(out_level), coords=np.concatenate(out_coords))
    merged = {k: np.concatenate([lab[k] for lab in out_labels])[new.build_order] for k in labels}
    return new, merged


def blocks_of_cells(a: np.ndarray, op) -> np.ndarray:
    """``op`` over each block of 2^n cells of the grid ``a``: one halving per axis (a strided
    reduction over the n block axes at once took 6 of the 11 s of a 512^3 grid)."""
    for axis in range(a.ndim):
        even, odd = [slice(None)] * a.ndim, [slice(None)] * a.ndim
        even[axis], odd[axis] = slice(0, None, 2), slice(1, None, 2)
        a = op(a[tuple(even)], a[tuple(odd)])
    return a


def tree_from_grid(lo, hi, periodic, grid: np.ndarray) -> tuple[Tree, np.ndarray]:
    """Compress a dense grid of labels (2^D cells per axis) into the 2^n-tree of its uniform blocks.

    Returns the tree and the label of each leaf.
    """
    n = grid.ndim
    D = int(round(np.log2(grid.shape[0])))
    if grid.shape != (1 << D,) * n:
        raise ValueError(f"grid shape {grid.shape} is not (2^D,) * n")
    box = dict(lo=np.asarray(lo, dtype=float), hi=np.asarray(hi, dtype=float),
               periodic=tuple(bool(p) for p in periodic), depth=D)
    fast = compress_grid(grid) if np.can_cast(grid.dtype, np.int32) else None
    if fast is not None:   # the same leaves in C, already in Morton order
        level, coords, label = fast
        return Tree(**box, level=level, coords=coords), label.astype(grid.dtype)
    levels = [grid]
    uniform = [np.ones(grid.shape, dtype=bool)]
    for _ in range(D):
        g, u = levels[-1], uniform[-1]
        high = blocks_of_cells(g, np.maximum)
        levels.append(high)  # the label of a uniform block
        uniform.append((blocks_of_cells(g, np.minimum) == high) & blocks_of_cells(u, np.logical_and))
    out_level, out_coords, out_labels = [], [], []
    for L, (g, u) in enumerate(zip(reversed(levels), reversed(uniform))):
        leaf = u
        if L > 0:  # a uniform block is a leaf where its parent is not uniform
            up = uniform[D - L + 1]
            for axis in range(n):
                up = np.repeat(up, 2, axis=axis)
            leaf = u & ~up
        c = np.argwhere(leaf)
        out_level.append(np.full(len(c), L, dtype=np.int8))
        out_coords.append(c.astype(np.int64))
        out_labels.append(g[leaf])
    tree = Tree(**box, level=np.concatenate(out_level), coords=np.concatenate(out_coords))
    return tree, np.concatenate(out_labels)[tree.build_order]


def tree_to_grid(tree: Tree, values: np.ndarray) -> np.ndarray:
    """The dense grid (2^depth cells per axis) of a tree's per-leaf values: the inverse of tree_from_grid."""
    n, D = tree.n, tree.depth
    grid = np.empty((1 << D,) * n, dtype=np.asarray(values).dtype)
    for L in np.unique(tree.level):
        idx = np.flatnonzero(tree.level == L)
        s = 1 << (D - int(L))
        offs = np.stack(np.meshgrid(*[np.arange(s)] * n, indexing="ij"), axis=-1).reshape(-1, n)
        for chunk in np.array_split(idx, max(1, len(idx) * len(offs) // 4_000_000)):
            cells = (tree.coords[chunk] * s)[:, None, :] + offs[None, :, :]
            grid[tuple(cells.reshape(-1, n).T)] = np.repeat(values[chunk], len(offs))
    return grid
