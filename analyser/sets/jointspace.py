"""The reachable joint space Q = g(W) as a 2^n-tree of the joint box (paper, equation 9).

Sampling poses and marking where g sends them leaves holes; imaging every pose cell
conservatively costs millions of boxes. Instead: inside the joint box, the number of
direct-kinematic solutions can only change across the image g(S) of the singular surface
(the joint-limit surfaces map onto the faces of the box). So

1. every singular leaf of W is cut into boxes small enough that the interval enclosure of
   g over each is at most ``band_cells`` joint cells wide, keeping only the boxes on which
   det A may vanish; every joint cell meeting one of them is marked: the marked band
   covers g(S), whatever the sampling, and is a few cells thick;
2. the unmarked cells split into connected components, on each of which the number of
   DKM solutions is constant; it is counted with `solve_dkm` at a few cells of each;
3. Q is the marked band (g(S) lies in Q) and the components with at least one solution.

The marked grid is then compressed into the tree of its uniform blocks. The components,
with their solution counts, are the raw material of the joint-space domains.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import ndimage

from ..numerics.enclosure import IntervalFunction
from ..numerics.kinematics import Kinematics
from .graph import lookup
from .sampling import dkm_solutions, pick_cells
from .tree import Tree, tree_from_grid, tree_to_grid

__all__ = ["JointSpace", "JointGrid", "mark_image", "build_joint_space"]


@dataclass(frozen=True)
class JointGrid:
    """The uniform grid of the joint box at ``depth`` (2^depth cells per axis), for marking images."""
    lo: np.ndarray
    hi: np.ndarray
    depth: int

    @property
    def shape(self) -> tuple[int, ...]:
        return (1 << self.depth,) * len(self.lo)

    @property
    def width(self) -> np.ndarray:
        return (self.hi - self.lo) / (1 << self.depth)

    def rasterize(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The cells met by each box (M, n): (flat cell index, box index) pairs, boxes clipped to the grid."""
        n = len(self.lo)
        res = 1 << self.depth
        a = np.floor((lo - self.lo) / self.width).astype(np.int64)
        b = np.floor((hi - self.lo) / self.width).astype(np.int64)
        meets = np.all((b >= 0) & (a < res), axis=1)
        a, b = np.clip(a, 0, res - 1), np.clip(b, 0, res - 1)
        box = np.flatnonzero(meets)
        a, b = a[box], b[box]
        extent = b - a + 1
        cells, owners = [], []
        # group boxes by extent so that each group enumerates a fixed offset block
        code = np.ravel_multi_index(extent.T - 1, (res,) * n) if len(extent) else extent[:, 0]
        order = np.argsort(code, kind="stable")
        bounds = np.flatnonzero(np.diff(code[order])) + 1
        for sel in np.split(order, bounds):
            if sel.size == 0:
                continue
            ext = extent[sel[0]]
            offs = np.stack(np.meshgrid(*[np.arange(e) for e in ext], indexing="ij"), axis=-1).reshape(-1, n)
            c = a[sel][:, None, :] + offs[None, :, :]
            cells.append(np.ravel_multi_index(c.reshape(-1, n).T, self.shape))
            owners.append(np.repeat(box[sel], len(offs)))
        if not cells:
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
        return np.concatenate(cells), np.concatenate(owners)


def mark_image(g_bounds: IntervalFunction, kinematics: Kinematics, lo: np.ndarray, hi: np.ndarray,
               grid: JointGrid, marked: np.ndarray, band_cells: float = 2.0, max_splits: int = 30,
               surface: bool = False, max_pieces: int = 4_000_000) -> int:
    """Mark in ``marked`` (flat bool, one per joint cell) every cell met by the image g(box) of
    each pose box (M, n), conservatively.

    ``g_bounds`` encloses g_1..g_n (its first n outputs) and det A (output n) over pose boxes.
    Each box is halved, along the axis that moves g the most (from dg/dX at its centre),
    until the enclosure of g over each piece is at most ``band_cells`` cells wide. With
    ``surface=True``, pieces on which det A is certified nonzero are dropped: only the image
    of the surface det A = 0 is marked, a band ``band_cells`` cells thick, not the image of
    whole leaves.
    When more than ``max_pieces`` pieces would remain (the singular set is (n-1)-dimensional,
    so their number grows fast with n), the remaining pieces are marked as they are: still
    conservative, with a thicker band. Returns how many pieces were marked that way.
    """
    target = band_cells * grid.width
    n = len(grid.lo)
    lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
    coarse = 0
    for it in range(max_splits + 1):
        if len(lo) == 0:
            break
        L, H = g_bounds(lo, hi)
        if surface:
            on = (L[:, n] <= 0) & (H[:, n] >= 0)
            lo, hi, L, H = lo[on], hi[on], L[on], H[on]
        L, H = L[:, :n], H[:, :n]
        done = np.all(H - L <= target, axis=1) | (it == max_splits)
        if 2 * (~done).sum() > max_pieces:
            coarse = int((~done).sum())
            done[:] = True
        for start in range(0, int(done.sum()), 200_000):  # in chunks: boxes may span many cells
            sel = np.flatnonzero(done)[start:start + 200_000]
            cells, _ = grid.rasterize(L[sel], H[sel])
            marked[cells] = True
        lo, hi = lo[~done], hi[~done]
        if len(lo) == 0:
            break
        J = np.abs(kinematics.g_jacobian((lo + hi) / 2))         # (M, n, n): dg_i / dX_j
        axis = np.argmax(J.max(axis=1) * (hi - lo), axis=1)
        rows = np.arange(len(lo))
        mid = (lo[rows, axis] + hi[rows, axis]) / 2
        lo2, hi2 = lo.copy(), hi.copy()
        hi[rows, axis] = mid
        lo2[rows, axis] = mid
        lo, hi = np.concatenate([lo, lo2]), np.concatenate([hi, hi2])
    return coarse


@dataclass(frozen=True, eq=False)
class JointSpace:
    """The joint-space tree: leaves over the joint box with the joint-space domain of each.

    A joint-space domain here is a connected component of the joint box minus the band
    around g(S) (the paper's coincident basic components lie in one of them).

    Attributes
    ----------
    tree : the leaves (uniform blocks of the marking grid).
    domain : (N,) int32, the domain holding the leaf, -1 for leaves of the band around g(S).
    counts : (C,) the DKM count (solutions in the pose box) of each domain.
    count_disagreements : (C,) how many sampled cells of the domain gave another count.
    grid : the marking grid at the tree's depth.
    """
    tree: Tree
    domain: np.ndarray
    counts: np.ndarray
    count_disagreements: np.ndarray
    grid: JointGrid

    @cached_property
    def cell_domain(self) -> np.ndarray:
        """(cells,) the domain of each cell of the marking grid, flat; -1 in the band."""
        return tree_to_grid(self.tree, self.domain).ravel()

    @property
    def singular_image(self) -> np.ndarray:
        """(N,) bool: leaves of the marked band around g(S)."""
        return self.domain < 0

    @property
    def reachable(self) -> np.ndarray:
        """(N,) bool: leaves in Q (the band around g(S), or a domain with solutions)."""
        c = self.domain
        return (c < 0) | (lookup(self.counts, c, 0) > 0)

    def volume(self) -> float:
        return float(self.tree.volumes()[self.reachable].sum())

    def box_volume(self) -> float:
        return float(np.prod(self.grid.hi - self.grid.lo))

    def contains(self, q: np.ndarray) -> np.ndarray:
        """(M,) bool: each joint vector lies in a reachable leaf."""
        leaf = self.tree.locate(q)
        return lookup(self.reachable, leaf, False)

    def arrays(self) -> dict[str, np.ndarray]:
        return {**self.tree.arrays("q_"), "q_domain": self.domain, "q_counts": self.counts,
                "q_count_disagreements": self.count_disagreements}

    @classmethod
    def from_arrays(cls, data) -> "JointSpace":
        tree = Tree.from_arrays(data, "q_")
        return cls(tree=tree, domain=np.asarray(data["q_domain"]), counts=np.asarray(data["q_counts"]),
                   count_disagreements=np.asarray(data["q_count_disagreements"]),
                   grid=JointGrid(lo=tree.lo, hi=tree.hi, depth=tree.depth))


def build_joint_space(kinematics: Kinematics, lo: np.ndarray, hi: np.ndarray, depth: int,
                      band_cells: float = 2.0, count_samples: int = 3, rng: np.random.Generator | None = None,
                      mean_value: bool = True, dkm_seed: int | None = None) -> JointSpace:
    """Q at ``depth`` from the pose boxes [lo, hi] that may meet S (see the module docstring).

    ``count_samples`` cells of each domain (chosen with ``rng``) are solved to count its
    solutions; the count is their majority, and disagreements are recorded.
    """
    robot = kinematics.robot
    rng = np.random.default_rng(0) if rng is None else rng
    jlo, jhi = np.array(robot.joint_limits, dtype=float).T
    grid = JointGrid(lo=jlo, hi=jhi, depth=depth)
    marked = np.zeros(int(np.prod(grid.shape)), dtype=bool)
    mark_image(kinematics.enclosure(centred=mean_value), kinematics, lo, hi, grid, marked, band_cells,
               surface=True)
    label, count = ndimage.label(~marked.reshape(grid.shape))   # face connectivity
    label = label.ravel().astype(np.int32) - 1                     # -1: marked
    cells = pick_cells(label, np.arange(count), count_samples, rng)
    centre = grid.lo + (np.stack(np.unravel_index(cells.ravel(), grid.shape), axis=1) + 0.5) * grid.width
    found = dkm_solutions(kinematics, centre, dkm_seed).counts.reshape(count, count_samples)
    counts = np.array([np.bincount(row).argmax() for row in found], dtype=np.int64)
    disagreements = (found != counts[:, None]).sum(axis=1)
    tree, leaf_label = tree_from_grid(jlo, jhi, [False] * robot.n, label.reshape(grid.shape))
    return JointSpace(tree=tree, domain=leaf_label.astype(np.int32), counts=counts,
                      count_disagreements=disagreements, grid=grid)
