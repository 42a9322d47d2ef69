"""The one definition of "the DKM count of a joint vector", and the one sampler of joint cells.

The joint space, the domains and the checks all count direct-kinematic solutions of sampled
joint vectors; they do it here, the same way:

- `dkm_solutions(kin, q)`: the real DKM solutions of each joint vector that lie in the pose
  box (the box of the workspace tree: solutions outside it are not part of W), with their
  owner and the count per joint vector;
- `pick_cells(label, wanted, per_label, rng)`: random cells of each labelled set of cells
  (components of a grid), ``per_label`` of each, in one vectorised draw;
- `sample_away_from_singular_image(js, count, margin, rng)`: joint vectors uniform over the
  domains, clear of the band around g(S), for the checks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..numerics.dkm import DKMBatch, solve_dkm
from ..numerics.kinematics import Kinematics
from .graph import lookup

__all__ = ["CountedSolutions", "dkm_solutions", "pick_cells", "sample_away_from_singular_image"]


@dataclass(frozen=True, eq=False)
class CountedSolutions:
    """The DKM solutions of N joint vectors that lie in the pose box.

    Attributes
    ----------
    q : (N, n) joint vectors.
    poses : (M, n) solutions in the pose box; ``owner`` (M,) the joint vector of each.
    det_A : (M,) det A at each.
    counts : (N,) the DKM count of each joint vector.
    near_singular : (N,) bool, solve_dkm flagged the joint vector near-singular.
    """
    q: np.ndarray
    poses: np.ndarray
    owner: np.ndarray
    det_A: np.ndarray
    counts: np.ndarray
    near_singular: np.ndarray


def in_pose_box(robot, poses: np.ndarray) -> np.ndarray:
    """(M,) bool: each pose lies in the box of the non-periodic pose axes."""
    ok = np.ones(len(poses), dtype=bool)
    for i, (lo, hi) in enumerate(robot.pose_bounds):
        if robot.periods[i] is None:
            ok &= (poses[:, i] >= lo) & (poses[:, i] <= hi)
    return ok


def dkm_solutions(kinematics: Kinematics, q: np.ndarray, seed: int | None = None) -> CountedSolutions:
    """The DKM count of each joint vector (N, n): its real solutions in the pose box."""
    batch: DKMBatch = solve_dkm(kinematics, q) if seed is None else solve_dkm(kinematics, q, seed=seed)
    ok = in_pose_box(kinematics.robot, batch.poses)
    owner = batch.owner[ok]
    return CountedSolutions(q=batch.q, poses=batch.poses[ok], owner=owner, det_A=batch.det_A[ok],
                            counts=np.bincount(owner, minlength=len(q)),
                            near_singular=np.array(["near-singular" in f for f in batch.flags], dtype=bool))


def pick_cells(label: np.ndarray, wanted: np.ndarray, per_label: int, rng: np.random.Generator) -> np.ndarray:
    """(len(wanted), per_label) random cell indices of each label in ``wanted``, with replacement.

    ``label`` (cells,) holds a label per cell (negative: none); each wanted label must occur.
    """
    order = np.argsort(label, kind="stable")
    sorted_labels = label[order]
    starts = np.searchsorted(sorted_labels, wanted)
    sizes = np.searchsorted(sorted_labels, wanted, side="right") - starts
    if (sizes == 0).any():
        raise ValueError("pick_cells: a wanted label has no cell")
    return order[starts[:, None] + (rng.random((len(wanted), per_label)) * sizes[:, None]).astype(np.int64)]


def sample_away_from_singular_image(js: JointSpace, count: int, margin: int, rng: np.random.Generator):
    """``count`` random joint vectors, uniform over the domains with solutions less ``margin`` joint
    cells around the band of g(S). Returns the joint vectors (count, n) and their domain.
    """
    shape = js.grid.shape
    comp = js.cell_domain.reshape(shape)
    band = comp < 0
    if margin > 0:
        band = ndimage.binary_dilation(band, structure=np.ones((3,) * len(shape), dtype=bool), iterations=margin)
    ok = ~band & (comp >= 0)
    ok &= lookup(js.counts, comp, 0) > 0
    cells = np.flatnonzero(ok.ravel())
    if cells.size == 0:
        return np.empty((0, len(shape))), np.empty(0, dtype=np.int64)
    pick = rng.choice(cells, size=count, replace=True)
    idx = np.stack(np.unravel_index(pick, shape), axis=1)
    q = js.grid.lo + (idx + rng.random(idx.shape)) * js.grid.width
    return q, js.cell_domain[pick].astype(np.int64)
