"""The reachable joint space Q and its joint-space domains, on a two-level grid of the joint box.

Inside the joint box, the number of direct-kinematic solutions changes only across g(S),
the image of the type-2 singular surface (the joint-limit surfaces map onto the faces of
the box). `analyser.sets.singular_image` covers g(S) with a thin band of fine cells; the
joint-space domains are the connected components of the rest, and Q is the band plus the
domains that have solutions.

The grid has two levels, so that resolution is spent where g(S) is:

- coarse cells, 2^c per axis; a coarse cell that no band cell falls in is *clean*;
- fine cells, 2^f per axis, stored only inside the *mixed* coarse cells (blocks of
  2^(f-c) fine cells per axis), each either in the band or clean.

Clean cells that share a face (coarse-coarse, coarse-fine across a block's face, fine-fine
inside a block or across two blocks' faces) are joined; the components are the domains.
Volumes are counted in cells: a domain's clean cells (a lower bound of its volume), and its
territory (its clean cells plus the band cells nearest to it), an estimate of the volume.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .raster_c import label_pyramid
from .tree import tree_from_grid, unmorton
from .volumes_c import band_blocks, band_shares, count_labels, label_blocks, relabel

__all__ = ["JointSpace", "build_domains", "block_shape"]

_FACE = ndimage.generate_binary_structure  # face connectivity: structure of rank n, connectivity 1


def block_levels(n: int) -> int:
    """Levels between the coarse and the fine grid: blocks of at most 64 fine cells."""
    return max(1, 6 // n)


def block_shape(n: int) -> tuple[int, ...]:
    return (1 << block_levels(n),) * n


@dataclass(frozen=True, eq=False)
class JointSpace:
    """The joint box on a two-level grid, with the joint-space domain of every clean cell.

    Attributes
    ----------
    lo, hi : (n,) the joint box.
    coarse, fine : the levels of the two grids (2^coarse, 2^fine cells per axis).
    coarse_domain : (2^(n coarse),) int32, flat C order: the domain of each clean coarse cell,
        -1 for mixed ones.
    blocks : (M,) int64, sorted flat indices of the mixed coarse cells.
    block_domain : (M, 2^(n (fine - coarse))) int32: the domain of each fine cell of each mixed
        block (C order inside the block), -1 in the band around g(S).
    counts : (D,) the DKM count of each domain (solutions in the pose box), measured.
    count_disagreements : (D,) sampled joint vectors of the domain that gave another count.
    periodic : (n,) bool, the axes that wrap around (periodic joints), or None (none wraps).
    """
    lo: np.ndarray
    hi: np.ndarray
    coarse: int
    fine: int
    coarse_domain: np.ndarray
    blocks: np.ndarray
    block_domain: np.ndarray
    counts: np.ndarray
    count_disagreements: np.ndarray
    periodic: tuple[bool, ...] | None = None

    @property
    def wraps(self) -> tuple[bool, ...]:
        """(n,) which joint axes wrap around (periodic joints, whose window is one period)."""
        return tuple(self.periodic) if self.periodic is not None else (False,) * self.n

    @property
    def n(self) -> int:
        return len(self.lo)

    @property
    def span(self) -> np.ndarray:
        return self.hi - self.lo

    @property
    def n_domains(self) -> int:
        return len(self.counts)

    @property
    def sub(self) -> int:
        """Fine cells per axis of a block."""
        return 1 << (self.fine - self.coarse)

    def cell_volume(self, level: int) -> float:
        return float(np.prod(self.span)) / 2.0 ** (self.n * level)

    def box_volume(self) -> float:
        return float(np.prod(self.span))

    # --- point queries -----------------------------------------------------------------
    def locate(self, q: np.ndarray) -> np.ndarray:
        """(M,) the domain of each joint vector (M, n): >= 0 a domain, -1 the band, -2 outside the box."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        n, res_f, s = self.n, 1 << self.fine, self.sub
        u = (q - self.lo) / self.span
        inside = np.all((u >= 0) & (u <= 1), axis=1)
        f = np.clip(np.floor(u * res_f), 0, res_f - 1).astype(np.int64)
        c = f // s
        ci = np.ravel_multi_index(c.T, (1 << self.coarse,) * n)
        out = self.coarse_domain[ci].astype(np.int64)
        mixed = np.flatnonzero(out < 0)
        if mixed.size:
            b = np.searchsorted(self.blocks, ci[mixed])
            local = np.ravel_multi_index((f[mixed] % s).T, (s,) * n)
            out[mixed] = self.block_domain[b, local]
        return np.where(inside, out, -2)

    def in_band(self, q: np.ndarray) -> np.ndarray:
        return self.locate(q) == -1

    @cached_property
    def coarse_tree(self):
        """The coarse grid compressed into the 2^n-tree of its uniform blocks, and each leaf's domain
        (-1: a mixed coarse cell, where the band lies and the fine cells hold the domains)."""
        grid = self.coarse_domain.reshape((1 << self.coarse,) * self.n)
        tree, label = tree_from_grid(self.lo, self.hi, list(self.wraps), grid)
        return tree, label.astype(np.int64)

    @cached_property
    def label_pyramid(self) -> tuple[np.ndarray, np.ndarray]:
        """The coarse grid's labels at every level, for hierarchical tests (`raster_c.label_pyramid`)."""
        return label_pyramid(self)

    # --- volumes ----------------------------------------------------------------------
    @cached_property
    def clean_volumes(self) -> np.ndarray:
        """(D,) the volume of each domain's clean cells: a certified lower bound of its volume."""
        D = self.n_domains
        coarse, fine = _cells_per_label(self.coarse_domain, D), _cells_per_label(self.block_domain, D)
        return coarse * self.cell_volume(self.coarse) + fine * self.cell_volume(self.fine)

    @cached_property
    def band_cells(self) -> int:
        return int((self.block_domain < 0).sum())

    def band_volume(self) -> float:
        return self.band_cells * self.cell_volume(self.fine)

    @cached_property
    def territory_volumes(self) -> np.ndarray:
        """(D,) each domain's clean cells plus its share of the band: a band cell is shared equally
        among the domains of its clean face neighbours in its block (band cells with none go to
        none). An estimate of the domain's volume whose error shrinks with the band."""
        D, n, s = self.n_domains, self.n, self.sub
        shares = band_shares(self.block_domain, s, n, D)
        if shares is not None:
            return self.clean_volumes + shares * self.cell_volume(self.fine)
        bd = self.block_domain.reshape((-1,) + (s,) * n)
        band = bd < 0
        clean = ~band

        def pairs():   # per face direction inside the blocks: views of (cells, their neighbours)
            for axis in range(1, n + 1):
                lo, hi = [slice(None)] * (n + 1), [slice(None)] * (n + 1)
                lo[axis], hi[axis] = slice(None, -1), slice(1, None)
                yield tuple(lo), tuple(hi)
                yield tuple(hi), tuple(lo)

        share = np.zeros(bd.shape, dtype=np.int8)
        for me, nb in pairs():
            share[me] += band[me] & clean[nb]
        weight = 1.0 / np.arange(1, 2 * n + 1)               # by the number of clean neighbours
        total = np.zeros(D)
        for me, nb in pairs():
            take = band[me] & clean[nb]
            total += np.bincount(bd[nb][take], weights=weight[share[me][take] - 1], minlength=D)
        return self.clean_volumes + total * self.cell_volume(self.fine)

    def reachable_volume(self) -> float:
        """vol Q: the band (g(S) lies in Q) and the domains with solutions."""
        return float(self.clean_volumes[self.counts > 0].sum()) + self.band_volume()

    def with_counts(self, measured) -> "JointSpace":
        """This joint space with the DKM counts measured in its domains (`measure_domains`); what is
        derived from the cells alone is kept, not derived again."""
        new = replace(self, counts=np.asarray(measured.counts), count_disagreements=np.asarray(measured.disagreements))
        for name in ("clean_volumes", "band_cells", "territory_volumes", "coarse_tree", "label_pyramid"):
            if name in self.__dict__:
                new.__dict__[name] = self.__dict__[name]
        return new

    # --- storage ----------------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        return {"q_lo": self.lo, "q_hi": self.hi, "q_levels": np.array([self.coarse, self.fine]),
                "q_coarse_domain": self.coarse_domain, "q_blocks": self.blocks,
                "q_block_domain": self.block_domain, "q_counts": self.counts,
                "q_count_disagreements": self.count_disagreements, "q_periodic": np.array(self.wraps)}

    @classmethod
    def from_arrays(cls, data) -> "JointSpace":
        coarse, fine = (int(v) for v in data["q_levels"])
        return cls(lo=np.asarray(data["q_lo"]), hi=np.asarray(data["q_hi"]), coarse=coarse, fine=fine,
                   coarse_domain=np.asarray(data["q_coarse_domain"]), blocks=np.asarray(data["q_blocks"]),
                   block_domain=np.asarray(data["q_block_domain"]), counts=np.asarray(data["q_counts"]),
                   count_disagreements=np.asarray(data["q_count_disagreements"]),
                   periodic=tuple(bool(v) for v in data["q_periodic"]) if "q_periodic" in data else None)


def _cells_per_label(labels: np.ndarray, D: int) -> np.ndarray:
    """(D,) how many entries of ``labels`` (values -1..D-1) equal each of 0..D-1: in C, else numpy
    (which first copies the labels to int64, shifted past the -1)."""
    c = count_labels(labels, D)
    return np.bincount(labels.reshape(-1) + 1, minlength=D + 1)[1:] if c is None else c


def _blocks_of(band: np.ndarray, n: int, coarse: int, fine: int):
    """The mixed coarse cells (sorted C-order flat indices) and their fine band masks (M, s^n, C
    order inside the block) from the sorted Morton indices of the fine band cells."""
    s = fine - coarse
    code = band >> (n * s)                              # the Morton index of the coarse cell
    starts = np.flatnonzero(np.concatenate([[True], code[1:] != code[:-1]])) if len(band) else np.empty(0, int)
    inv = np.cumsum(np.concatenate([[False], code[1:] != code[:-1]])) if len(band) else np.empty(0, int)
    local_c = np.ravel_multi_index(unmorton(np.arange(1 << (n * s)), n, s).T, (1 << s,) * n)
    local = local_c[band & ((1 << (n * s)) - 1)]
    flat = np.ravel_multi_index(unmorton(code[starts], n, coarse).T, (1 << coarse,) * n)
    mask = np.zeros((len(starts), 1 << (s * n)), dtype=bool)
    mask[inv, local] = True
    order = np.argsort(flat)                           # blocks in C order, for searchsorted lookups
    return flat[order], mask[order]


def _labelled_blocks(band: np.ndarray, n: int, coarse: int, fine: int):
    """The mixed coarse cells (sorted C-order flat indices), the components of the clean fine cells
    inside each ((M,) + (s,) * n int32, 1.. numbered over the blocks, 0 in the band) and their
    number: in C (`volumes_c.label_blocks`), else by `ndimage.label` over the stacked blocks."""
    s_lev = fine - coarse
    s = 1 << s_lev
    t = np.arange(1 << (n * s_lev))
    local_c = np.ravel_multi_index(unmorton(t, n, s_lev).T, (s,) * n)   # Morton-local -> C order
    found = band_blocks(band, n * s_lev)
    if found is not None:
        codes, words = found
        flat = np.ravel_multi_index(unmorton(codes, n, coarse).T, (1 << coarse,) * n)
        order = np.argsort(flat)
        morton_of = np.empty_like(local_c)
        morton_of[local_c] = t
        labelled = label_blocks(words[order], s, n, morton_of)
        if labelled is not None:
            fl, nf = labelled
            return flat[order], fl.reshape((len(order),) + (s,) * n), nf
    blocks, mask = _blocks_of(band, n, coarse, fine)
    structure = np.zeros((3,) * (n + 1), dtype=bool)   # the blocks stacked along a first axis that
    structure[1] = _FACE(n, 1)                         # the structure does not connect
    fl = np.empty((len(blocks),) + (s,) * n, dtype=np.int32)
    nf = ndimage.label(~mask.reshape((len(blocks),) + (s,) * n), structure=structure, output=fl)
    return blocks, fl, int(nf)


def _first_of_runs(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """(m, k) bool: the cells of each face where the pair (a, b) differs from the face's previous
    cell: the same edge many times over is given once per run."""
    out = np.ones(a.shape, dtype=bool)
    out[:, 1:] = a[:, 1:] != a[:, :-1]
    if b is not None:
        out[:, 1:] |= b[:, 1:] != b[:, :-1]
    return out


def build_domains(band: np.ndarray, lo: np.ndarray, hi: np.ndarray, fine: int,
                  periodic: tuple[bool, ...] | None = None) -> JointSpace:
    """The joint-space domains: components of the joint box minus the band cells (sorted Morton
    indices of fine cells), joined across the box's faces along ``periodic`` axes. Returns a
    `JointSpace` whose counts are still empty."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    n = len(lo)
    wraps = tuple(bool(p) for p in periodic) if periodic is not None else (False,) * n
    s_lev = min(block_levels(n), fine)
    coarse = fine - s_lev
    s = 1 << s_lev
    blocks, fl, nf = _labelled_blocks(band, n, coarse, fine)
    M = len(blocks)
    shape_c = (1 << coarse,) * n
    mixed = np.zeros(int(np.prod(shape_c)), dtype=bool)
    mixed[blocks] = True
    # clean coarse cells: components by face connectivity
    craw, nc = ndimage.label(~mixed.reshape(shape_c), structure=_FACE(n, 1))   # 0: mixed
    craw = craw.ravel()                                            # int32: the grid is large
    # nodes: coarse components 1..nc, fine components nc+1..nc+nf (0: none); edges across block faces
    ei, ej = [], []
    grid_c = np.stack(np.unravel_index(blocks, shape_c), axis=1)
    for axis in range(n):
        for step in (-1, 1):
            nb = grid_c.copy()
            nb[:, axis] += step
            if wraps[axis]:
                nb[:, axis] %= shape_c[axis]
            ok = (nb[:, axis] >= 0) & (nb[:, axis] < shape_c[axis])
            b = np.flatnonzero(ok)
            nbi = np.ravel_multi_index(nb[b].T, shape_c)
            face = [slice(None)] * n
            face[axis] = 0 if step < 0 else s - 1
            mine = fl[(b,) + tuple(face)].reshape(len(b), s ** (n - 1))   # this block's face cells
            clean_nb = ~mixed[nbi]
            bb = np.flatnonzero(clean_nb)                              # next to a clean coarse cell
            a_ = mine[bb]
            other = np.broadcast_to(craw[nbi[bb]][:, None], a_.shape)
            keep = (a_ > 0) & _first_of_runs(a_)
            ei.append(a_[keep].astype(np.int64) + nc)
            ej.append(other[keep])
            if step > 0:  # next to a block: once per pair
                mb = np.flatnonzero(~clean_nb)
                pos = np.searchsorted(blocks, nbi[mb])
                oface = [slice(None)] * n
                oface[axis] = 0
                theirs = fl[(pos,) + tuple(oface)].reshape(len(mb), s ** (n - 1))
                a_ = mine[mb]
                keep = (a_ > 0) & (theirs > 0) & _first_of_runs(a_, theirs)
                ei.append(a_[keep].astype(np.int64) + nc)
                ej.append(theirs[keep].astype(np.int64) + nc)
    grid = craw.reshape(shape_c)
    for axis in np.flatnonzero(wraps):   # clean coarse cells facing each other across the seam
        a_, b_ = np.take(grid, 0, axis=axis).ravel(), np.take(grid, -1, axis=axis).ravel()
        keep = (a_ > 0) & (b_ > 0)
        ei.append(a_[keep].astype(np.int64))
        ej.append(b_[keep].astype(np.int64))
    ei = np.concatenate(ei) if ei else np.empty(0, dtype=np.int64)
    ej = np.concatenate(ej) if ej else np.empty(0, dtype=np.int64)
    N = nc + nf + 1                                    # node 0: no cell (never joined)
    G = coo_matrix((np.ones(len(ei), dtype=bool), (ei, ej)), shape=(N, N))
    nd, comp = connected_components(G, directed=False)
    # domains numbered by decreasing clean volume, ties by first node: reproducible ids
    node_vol = np.concatenate([[0.0], _cells_per_label(craw, nc + 1)[1:] * float(1 << (n * s_lev)),
                               _cells_per_label(fl, nf + 1)[1:].astype(float)])
    comp = np.where(np.arange(N) == 0, -1, comp)
    real = comp >= 0
    _, comp_r = np.unique(comp[real], return_inverse=True)
    comp = np.where(real, -1, -1).astype(np.int64)
    comp[real] = comp_r
    nd = int(comp_r.max()) + 1 if comp_r.size else 0
    vol = np.bincount(comp[real], weights=node_vol[real], minlength=nd)
    first = np.full(nd, N, dtype=np.int64)
    np.minimum.at(first, comp[real], np.flatnonzero(real))
    order = np.lexsort((first, -vol))
    rank = np.empty(nd, dtype=np.int64)
    rank[order] = np.arange(nd)
    lut = np.full(N, -1, dtype=np.int32)
    lut[real] = rank[comp[real]]
    fine_lut = np.concatenate([lut[:1], lut[nc + 1:]])        # fine label k (0: band) is node nc + k
    # node k of the coarse cells is label k; both relabelled in place where C is there
    coarse_domain = craw if relabel(craw, lut[:nc + 1]) else lut[:nc + 1][craw]
    block_domain = (fl if relabel(fl, fine_lut) else fine_lut[fl]).reshape(M, s ** n)
    return JointSpace(lo=lo, hi=hi, coarse=coarse, fine=fine, coarse_domain=coarse_domain, blocks=blocks,
                      block_domain=block_domain, counts=np.zeros(nd, dtype=np.int64),
                      count_disagreements=np.zeros(nd, dtype=np.int64), periodic=wraps)
