"""The one definition of "the DKM count of a joint vector", and the one sampler of joint cells.

The joint space, the domains and the checks all count direct-kinematic solutions of sampled
joint vectors; they do it here, the same way:

- `dkm_solutions(kin, q)`: the real DKM solutions of each joint vector that lie in the pose
  box (the box of the workspace tree: solutions outside it are not part of W) and in the
  robot's working mode (g(X) = q), with their owner and the count per joint vector;
- `sample_domains(js, domains, per_domain, rng)`: joint vectors uniform in each joint-space
  domain, and `measure_domains`, the DKM count of every domain measured at them (in total;
  per aspect by `place_in_aspects`, once the aspects are known).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..numerics.dkm import DKMBatch, solve_dkm
from ..numerics.kinematics import Kinematics
from .graph import lookup

__all__ = ["CountedSolutions", "dkm_solutions", "sample_domains", "DomainCounts", "DomainDraws", "measure_domains",
           "place_in_aspects"]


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
    """The DKM count of each joint vector (N, n): its real solutions in the pose box that its
    working mode's IKM maps back onto it (g(X) = q: the solutions of the robot's mode)."""
    batch: DKMBatch = solve_dkm(kinematics, q) if seed is None else solve_dkm(kinematics, q, seed=seed)
    ok = in_pose_box(kinematics.robot, batch.poses)
    ok[ok] = kinematics.in_mode(batch.q[batch.owner[ok]], batch.poses[ok])
    owner = batch.owner[ok]
    return CountedSolutions(q=batch.q, poses=batch.poses[ok], owner=owner, det_A=batch.det_A[ok],
                            counts=np.bincount(owner, minlength=len(q)),
                            near_singular=np.array(["near-singular" in f for f in batch.flags], dtype=bool))


def sample_domains(js, domains: np.ndarray, per_domain: int, rng: np.random.Generator,
                   batch: int = 200_000, batches: int = 20) -> np.ndarray:
    """(len(domains), per_domain, n) joint vectors uniform in each domain: uniform points of the
    joint box kept where they fall in the domain (the first ones per domain), batch after batch;
    a domain too small to be hit that way gets points uniform in its fine clean cells."""
    n = js.n
    want = {int(d): k for k, d in enumerate(domains)}
    table = _row_table(want, js.n_domains)
    out = np.full((len(domains), per_domain, n), np.nan)
    have = np.zeros(len(domains), dtype=np.int64)
    for _ in range(batches):
        if (have >= per_domain).all():
            break
        q = js.lo + rng.random((batch, n)) * js.span
        d = js.locate(q)
        rows = lookup(table, d)
        ok = rows >= 0
        rows, q = rows[ok], q[ok]
        order = np.argsort(rows, kind="stable")
        rows, q = rows[order], q[order]
        first = np.searchsorted(rows, rows)
        slot = have[rows] + np.arange(len(rows)) - first
        keep = slot < per_domain
        out[rows[keep], slot[keep]] = q[keep]
        have = np.minimum(have + np.bincount(rows, minlength=len(domains)), per_domain)
    for k in np.flatnonzero(have < per_domain):
        blk, loc = np.nonzero(js.block_domain == domains[k])
        coarse = np.flatnonzero(js.coarse_domain == domains[k])
        w_f, w_c = js.span / (1 << js.fine), js.span / (1 << js.coarse)
        lo = [js.lo + np.stack(np.unravel_index(coarse, (1 << js.coarse,) * n), axis=1) * w_c]
        wid = [np.broadcast_to(w_c, (len(coarse), n))]
        b_c = np.stack(np.unravel_index(js.blocks[blk], (1 << js.coarse,) * n), axis=1)
        lo.append(js.lo + (b_c * js.sub + np.stack(np.unravel_index(loc, (js.sub,) * n), axis=1)) * w_f)
        wid.append(np.broadcast_to(w_f, (len(blk), n)))
        lo, wid = np.concatenate(lo), np.concatenate(wid)
        vol = np.prod(wid, axis=1)
        pick = rng.choice(len(lo), size=per_domain, p=vol / vol.sum())
        out[k] = lo[pick] + rng.random((per_domain, n)) * wid[pick]
    return out


def _row_table(want: dict, D: int) -> np.ndarray:
    table = np.full(D, -1, dtype=np.int64)
    for d, k in want.items():
        table[d] = k
    return table


@dataclass(frozen=True, eq=False)
class DomainDraws:
    """The joint vectors drawn in the domains to count their solutions, kept so that the solutions
    can be placed in the aspects once those are known (`place_in_aspects`).

    domain : (Q,) the domain of each draw (relabelled when domains are joined).
    rank : (Q,) its rank among the draws of the domain it was drawn in.
    solutions : their DKM solutions (`dkm_solutions`).
    per_domain : the draws of rank below it give a domain's counts.
    """
    domain: np.ndarray
    rank: np.ndarray
    solutions: CountedSolutions
    per_domain: int

    def relabelled(self, lut: np.ndarray) -> "DomainDraws":
        return DomainDraws(domain=lut[self.domain], rank=self.rank, solutions=self.solutions, per_domain=self.per_domain)


@dataclass(frozen=True, eq=False)
class DomainCounts:
    """The DKM counts measured in the joint-space domains.

    counts : (D,) the majority count over the samples of each domain.
    per_aspect : (D, A) the majority count of solutions lying in each aspect; (D, 0) until the
        solutions are placed in the aspects (`place_in_aspects`).
    unplaced : (D,) samples of the domain with a solution in no aspect (in W's singular band).
    disagreements : (D,) samples of the domain whose count differs from the majority.
    draws : the sampled joint vectors and their solutions.
    """
    counts: np.ndarray
    per_aspect: np.ndarray
    unplaced: np.ndarray
    disagreements: np.ndarray
    draws: DomainDraws | None = None


def measure_domains(kinematics: Kinematics, js, domains: np.ndarray, per_domain: int, rng: np.random.Generator,
                    dkm_seed: int | None = None) -> DomainCounts:
    """The DKM count of the ``domains`` of ``js``, measured at ``per_domain`` random joint vectors in
    each; four times as many are drawn and kept, so that `place_in_aspects` can count per aspect
    at ``per_domain`` of them whose solutions all lie in aspect leaves (a solution in W's boundary
    or singular band has no aspect at the tree's resolution). ``disagreements`` counts the draws
    whose total differs from the majority. The other domains (specks) get -1: not measured."""
    D = len(domains)
    draws = 4 * per_domain
    q = sample_domains(js, np.asarray(domains), draws, rng).reshape(-1, js.n)
    sols = dkm_solutions(kinematics, q, dkm_seed)
    c = sols.counts.reshape(D, draws)
    counts = np.full(js.n_domains, -1, dtype=np.int64)
    disagree = np.zeros(js.n_domains, dtype=np.int64)
    for k, d in enumerate(domains):
        counts[d] = np.bincount(c[k, :per_domain]).argmax()
        disagree[d] = (c[k] != counts[d]).sum()
    kept = DomainDraws(domain=np.repeat(np.asarray(domains, dtype=np.int64), draws),
                       rank=np.tile(np.arange(draws), D), solutions=sols, per_domain=per_domain)
    return DomainCounts(counts=counts, per_aspect=np.zeros((js.n_domains, 0), dtype=np.int64),
                        unplaced=np.zeros(js.n_domains, dtype=np.int64), disagreements=disagree, draws=kept)


def place_in_aspects(counts: DomainCounts, aspect_of_pose, n_aspects: int) -> DomainCounts:
    """``counts`` with the count per aspect (``aspect_of_pose`` (M, n) -> (M,) aspect, -1 for
    none): in each domain, the majority over the first ``per_domain`` draws whose solutions all
    lie in aspect leaves (a joined domain: its first part's draws first); -1 where no draw has
    them all placed. ``unplaced`` counts the counting draws with a solution in no aspect."""
    dr = counts.draws
    sols = dr.solutions
    asp = aspect_of_pose(sols.poses) if len(sols.poses) else np.empty(0, dtype=np.int64)
    table = np.zeros((len(sols.q), n_aspects), dtype=np.int64)
    ok = asp >= 0
    np.add.at(table, (sols.owner[ok], asp[ok]), 1)
    unplaced = np.bincount(sols.owner[~ok], minlength=len(sols.q)) > 0
    D = len(counts.counts)
    per = np.full((D, n_aspects), -1, dtype=np.int64)
    unplaced_d = np.bincount(dr.domain[dr.rank < dr.per_domain], weights=unplaced[dr.rank < dr.per_domain],
                             minlength=D).astype(np.int64)
    order = np.argsort(dr.domain, kind="stable")   # each domain's draws in the order they were drawn
    for d, rows in zip(*_groups(dr.domain[order], order)):
        placed = rows[~unplaced[rows]][:dr.per_domain]
        if len(placed):   # else not measured (-1): every draw has a solution in W's singular band
            per[d] = [np.bincount(table[placed, a]).argmax() for a in range(n_aspects)]
    return replace(counts, per_aspect=per, unplaced=unplaced_d)


def _groups(sorted_keys: np.ndarray, values: np.ndarray):
    """The distinct keys of a sorted array and, for each, its values."""
    starts = np.flatnonzero(np.r_[True, sorted_keys[1:] != sorted_keys[:-1]]) if len(sorted_keys) else np.empty(0, int)
    return sorted_keys[starts].tolist(), np.split(values, starts[1:])
