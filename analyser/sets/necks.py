"""Necks: where the band that covers g(S) may cut one joint-space domain in two.

The band is a sound cover of g(S): clean cells joined by faces certainly lie in one component
of Q - g(S). The converse fails where two sheets of g(S) pass closer than the band is thick:
the band closes the passage between them (a neck), and one component of Q - g(S) is found as
two domains. Such a split is decided here by a certified path, not by the resolution:

1. **Candidates.** Two kept domains with the same measured DKM count (and per aspect, where
   the solutions are placed in the aspects already: the analysis finds the necks before the
   aspects, and a certified path keeps every solution in its aspect anyway), both in the
   neighbourhood (3^n coarse cells) of a mixed block; from a band cell of such a block, along
   an axis, the nearest clean fine cells on either side (within ``reach`` fine cells) lie in
   the two domains. The axis segment between their centres crosses band cells only.
2. **Certification.** The segment holds no singular value if no piece of S (nor of an edge of
   g's domain, whose image bounds Q) has an enclosure that meets it (an exact separating-axis
   test, the segment as a degenerate box). The pieces whose enclosure meets it are cut again,
   each as a piece of its own surface, with a remainder four times smaller, round after
   round, until none does (certified: the two domains are one component of Q - g(S)) or
   ``rounds`` pass (not certified: the segment may cross g(S), and the domains stay apart).
   A pair's segments stop at the round where the first of them is certified.
3. **Join.** Certified pairs are joined and the joint space relabelled (`join_domains`).

What was tried and what was joined, with the certified segment, is reported (`NeckSearch`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..numerics.kinematics import Kinematics
from .jointspace import JointSpace
from .raster_c import separating_axes
from .sampling import DomainCounts, dkm_solutions
from .singular_image import SingularPieces, cut_again

__all__ = ["Neck", "NeckSearch", "find_necks", "certify_segments", "join_domains", "neck_candidates"]


@dataclass(frozen=True)
class Neck:
    """A certified path between two domains that the band had cut apart.

    domains : the two domains' ids before the join; start, end : the segment's end points (in
    the first and the second domain); band_cells : fine band cells it crosses; rounds : cuts of
    the pieces of S near it before none met it (more rounds: the path passes closer to g(S));
    dkm_counts : the DKM counts measured along the segment, a check independent of the
    certificate (one value, the domains' count, when all is well).
    """
    domains: tuple[int, int]
    start: tuple[float, ...]
    end: tuple[float, ...]
    band_cells: int
    rounds: int
    dkm_counts: tuple[int, ...] = ()

    def to_json(self) -> dict:
        return {"domains": list(self.domains), "start": [round(v, 6) for v in self.start],
                "end": [round(v, 6) for v in self.end], "band_cells": self.band_cells, "rounds": self.rounds,
                "dkm_counts_along": list(self.dkm_counts)}


@dataclass(frozen=True)
class NeckSearch:
    """The outcome of `find_necks`.

    necks : the certified paths (one per joined pair); pairs : pairs of domains tried (same
    DKM count, close across the band); segments : candidate segments tried;
    uncertified : pairs tried whose segments all met an enclosure of g(S) to the last round;
    lut : (D,) the new id of each old domain.
    """
    necks: tuple[Neck, ...]
    pairs: int
    segments: int
    uncertified: tuple[tuple[int, int], ...]
    lut: np.ndarray

    def relabel(self, domain_ids: np.ndarray) -> np.ndarray:
        """Old domain ids (any array; negative values, no domain, kept) in the joined numbering:
        for what was labelled before the join, such as the image domains of S_c."""
        ids = np.asarray(domain_ids)
        if len(self.lut) == 0:   # no domain at all (the band covers the joint box): nothing to relabel
            return ids.copy()
        return np.where(ids >= 0, self.lut[np.maximum(ids, 0)], ids)

    def summary(self) -> dict:
        return {"joined": [{**k.to_json(), "into": int(self.lut[k.domains[0]])} for k in self.necks],
                "pairs_tried": self.pairs,
                "segments_tried": self.segments, "pairs_not_certified": [list(p) for p in self.uncertified]}


def neck_candidates(js: JointSpace, pairs: np.ndarray, reach: int = 8, per_pair: int = 32,
                    rng: np.random.Generator | None = None):
    """Candidate segments between the domains of ``pairs`` (P, 2): (start (m, n), end (m, n),
    pair index (m,), band cells crossed (m,)), up to ``per_pair`` per pair, fewest band cells first."""
    rng = np.random.default_rng(0) if rng is None else rng
    n, s, D = js.n, js.sub, js.n_domains
    empty = (np.empty((0, n)), np.empty((0, n)), np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64))
    if len(pairs) == 0 or len(js.blocks) == 0:
        return empty
    shape_c = (1 << js.coarse,) * n
    doms = np.unique(pairs)
    if len(doms) > 64:   # one bit per domain: the pairs in groups of at most 64 domains
        parts = [neck_candidates(js, pairs[k:k + 32], reach, per_pair, rng) for k in range(0, len(pairs), 32)]
        return tuple(np.concatenate([p[i] if i < 2 else p[i] + (32 * k if i == 2 else 0)
                                     for k, p in enumerate(parts)]) for i in range(4))
    dtype = next(t for t in (np.uint8, np.uint16, np.uint32, np.uint64) if np.iinfo(t).bits >= len(doms))
    col = np.full(D + 1, -1, dtype=np.int64)
    col[doms] = np.arange(len(doms))
    bit = np.zeros(D + 2, dtype=dtype)               # index -1 (the band) reads the last entry: 0
    bit[doms] = (np.ones(1, dtype=dtype) << np.arange(len(doms)).astype(dtype))
    bd = js.block_domain
    # the pairs' domains held by each coarse cell (a bit each), then by its 3^n neighbourhood
    held = bit[js.coarse_domain].reshape(shape_c)
    held.reshape(-1)[js.blocks] = np.bitwise_or.reduce(bit[bd], axis=1)
    near = held.copy()
    for axis in range(n):
        grown = near.copy()
        lo_s, hi_s = [slice(None)] * n, [slice(None)] * n
        lo_s[axis], hi_s[axis] = slice(0, -1), slice(1, None)
        grown[tuple(lo_s)] |= near[tuple(hi_s)]
        grown[tuple(hi_s)] |= near[tuple(lo_s)]
        near = grown
    nb_bits = near.reshape(-1)[js.blocks]
    both = np.zeros(len(js.blocks), dtype=bool)
    for a, b in pairs:
        want = bit[a] | bit[b]
        both |= (nb_bits & want) == want
    cand = np.flatnonzero(both)
    if cand.size == 0:
        return empty
    grid = np.stack(np.unravel_index(js.blocks[cand], shape_c), axis=1)
    # the band cells of those blocks that follow a clean cell of one of the domains along an axis,
    # and the next clean cell along that axis, within reach
    rows, loc = np.nonzero(bd[cand] < 0)
    f = grid[rows] * s + np.stack(np.unravel_index(loc, (s,) * n), axis=1)
    w = js.span / (1 << js.fine)
    pair_id = np.full((D + 1) * (D + 1), -1, dtype=np.int64)
    pair_id[pairs[:, 0] * (D + 1) + pairs[:, 1]] = np.arange(len(pairs))
    pair_id[pairs[:, 1] * (D + 1) + pairs[:, 0]] = np.arange(len(pairs))
    starts, ends, which, gaps = [], [], [], []
    for axis in range(n):
        e = np.zeros(n, dtype=np.int64)
        e[axis] = 1
        before = js.locate(js.lo + (f - e + 0.5) * w)
        first = f[(before >= 0) & (col[np.maximum(before, 0)] >= 0)]
        l_lo = js.locate(js.lo + (first - e + 0.5) * w)
        k_hi = np.zeros(len(first), dtype=np.int64)
        l_hi = np.full(len(first), -1, dtype=np.int64)
        open_ = np.arange(len(first))
        for k in range(1, reach + 1):
            if open_.size == 0:
                break
            got = js.locate(js.lo + (first[open_] + k * e + 0.5) * w)
            stop = got != -1
            k_hi[open_[stop]] = k
            l_hi[open_[stop]] = got[stop]
            open_ = open_[~stop]
        ok = (l_hi >= 0) & (l_lo != l_hi)
        pid = np.where(ok, pair_id[np.where(ok, l_lo * (D + 1) + l_hi, 0)], -1)
        ok &= pid >= 0
        a_, b_ = (first[ok] - e).astype(float), (first[ok] + k_hi[ok, None] * e).astype(float)
        # orient every segment from the pair's first domain to its second
        flip = l_lo[ok] != pairs[pid[ok], 0]
        a_[flip], b_[flip] = b_[flip], a_[flip].copy()
        starts.append(js.lo + (a_ + 0.5) * w), ends.append(js.lo + (b_ + 0.5) * w)
        which.append(pid[ok]), gaps.append(k_hi[ok])
    starts, ends = np.concatenate(starts), np.concatenate(ends)
    which, gaps = np.concatenate(which), np.concatenate(gaps)
    order = np.lexsort((rng.random(len(which)), gaps, which))
    first = np.searchsorted(which[order], which[order])
    pick = np.sort(order[np.arange(len(order)) - first < per_pair])
    return starts[pick], ends[pick], which[pick], gaps[pick]


def _meets(z, G, r, p, half, chunk: int = 200_000) -> np.ndarray:
    """(P,) bool: the zonotope {z + G v : |v| <= 1} ⊕ [-r, r] meets the box of centre p and
    half-widths half (a segment: one nonzero half-width), all (P, n) paired; exact (SAT)."""
    out = np.zeros(len(z), dtype=bool)
    for s in range(0, len(z), chunk):
        sl = slice(s, s + chunk)
        hull = np.abs(G[sl]).sum(axis=2) + r[sl]
        near = np.all(np.abs(z[sl] - p[sl]) <= (hull + half[sl]) * (1 + 1e-9) + 1e-300, axis=1)
        idx = np.flatnonzero(near)
        if idx.size == 0:
            continue
        zz, GG, rr, pp, hh = z[sl][idx], G[sl][idx], r[sl][idx], p[sl][idx], half[sl][idx]
        axes = separating_axes(GG)
        absax = np.abs(axes)
        rad = np.abs(np.einsum("pak,pkj->paj", axes, GG)).sum(axis=2) + np.einsum("pak,pk->pa", absax, rr + hh)
        d = np.abs(np.einsum("pak,pk->pa", axes, zz - pp))
        out[s + idx] = np.all(d <= rad * (1 + 1e-9) + 1e-300, axis=1)
    return out


CROWDED = 10           # candidates by distance per segment, in units of the pieces a segment may meet
PAIR_BUDGET = 5_000_000  # (piece, segment) candidates over all segments: the most crowded beyond it wait


def _initial_pairs(pieces: SingularPieces, p: np.ndarray, half: np.ndarray, lo: np.ndarray, span: np.ndarray,
                   max_per_segment: int):
    """(piece, segment) pairs whose enclosure may meet the segment, by a k-d tree on the pieces'
    centres (in units of the joint box), the largest pieces tested against every segment; and
    the segments within reach of more than CROWDED x ``max_per_segment`` pieces, and the most
    crowded beyond PAIR_BUDGET candidates in all (crowded: left uncertified, their pairs not
    listed, which bounds the memory where S is cut into millions of pieces; the 3-RPR's
    segments are far below both)."""
    hull = (np.abs(pieces.G).sum(axis=2) + pieces.r) / span
    rad = np.linalg.norm(hull, axis=1)
    R = float(np.quantile(rad, 0.999)) if len(rad) else 0.0
    small = np.flatnonzero(rad <= R)
    big = np.flatnonzero(rad > R)
    seg_r = np.linalg.norm(half / span, axis=1)
    tree = cKDTree((pieces.z[small] - lo) / span)
    centre, radius = (p - lo) / span, seg_r + R + 1e-12
    reach = tree.query_ball_point(centre, radius, return_length=True) + big.size
    crowded = reach > CROWDED * max_per_segment
    order = np.argsort(np.where(crowded, np.iinfo(np.int64).max, reach), kind="stable")
    crowded[order[np.cumsum(reach[order]) > PAIR_BUDGET]] = True   # the total stays within the budget
    lists = [[] for _ in range(len(p))]
    for i, v in zip(np.flatnonzero(~crowded), tree.query_ball_point(centre[~crowded], radius[~crowded])):
        lists[i] = v
    k = np.array([len(v) for v in lists], dtype=np.int64)
    piece = small[np.concatenate([np.asarray(v, dtype=np.int64) for v in lists])] if k.sum() else np.empty(0, int)
    seg = np.repeat(np.arange(len(p)), k)
    if big.size:
        calm = np.flatnonzero(~crowded)
        piece = np.concatenate([piece, np.repeat(big, len(calm))])
        seg = np.concatenate([seg, np.tile(calm, big.size)])
    return piece, seg, crowded


def certify_segments(kin: Kinematics, pieces: SingularPieces, start: np.ndarray, end: np.ndarray,
                     target: np.ndarray, lo: np.ndarray, span: np.ndarray, rounds: int = 8,
                     max_per_segment: int = 4000, group: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Which segments [start, end] (m, n) certainly hold no point of g(S) nor of the image of an
    edge of g's domain (see the module docstring): (m,) bool, and (m,) the round at which the last enclosure left it (-1: not
    certified, to the last round, or stopped where another segment of its group was).

    ``group`` (m,) ints: once a segment of a group is certified, the others of its group stop
    at that round (not certified: they could be only at a later round, and the caller takes a
    group's soonest; at the 3-RPR's default preset this halves the pieces cut)."""
    m = len(start)
    p = (start + end) / 2
    half = np.abs(end - start) / 2
    done = np.full(m, -1, dtype=np.int64)
    if m == 0:
        return np.zeros(0, dtype=bool), done
    group = np.arange(m) if group is None else np.asarray(group)
    piece, seg, crowded = _initial_pairs(pieces, p, half, lo, span, max_per_segment)
    hit = _meets(pieces.z[piece], pieces.G[piece], pieces.r[piece], p[seg], half[seg])
    piece, seg = piece[hit], seg[hit]
    box_lo, box_hi, surface = pieces.lo[piece], pieces.hi[piece], pieces.surface[piece]
    alive = ~crowded
    for k in range(rounds + 1):
        per = np.bincount(seg, minlength=m)
        newly = alive & (per == 0)
        done[newly] = k
        alive &= per > 0
        alive &= per <= max_per_segment
        alive &= ~np.isin(group, group[newly])
        if not alive.any() or k == rounds:
            break
        use = alive[seg]
        box_lo, box_hi, surface, seg = box_lo[use], box_hi[use], surface[use], seg[use]
        # each piece cut again as a piece of its own surface: an edge of g's domain (its image
        # bounds Q) is no zero of det A, and cut as S it would vanish from the test
        sub = cut_again(kin, box_lo, box_hi, surface, target / 4.0 ** (k + 1))
        seg = seg[sub.source]
        hit = _meets(sub.z, sub.G, sub.r, p[seg], half[seg])
        box_lo, box_hi, surface, seg = sub.lo[hit], sub.hi[hit], sub.surface[hit], seg[hit]
    return done >= 0, done


def _find(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


def find_necks(kin: Kinematics, pieces: SingularPieces, js: JointSpace, counts: DomainCounts,
               kept: np.ndarray, target: np.ndarray, rng: np.random.Generator, per_pair: int = 32,
               rounds: int = 8, check_points: int = 65) -> NeckSearch:
    """Decide the necks between the ``kept`` domains of ``js`` (see the module docstring)."""
    kept = np.asarray(kept, dtype=np.int64)
    sig = {}
    for d in kept:
        if counts.counts[d] > 0:
            sig.setdefault((int(counts.counts[d]),) + tuple(int(v) for v in counts.per_aspect[d]), []).append(int(d))
    pairs = np.array([(a, b) for group in sig.values() for i, a in enumerate(group) for b in group[i + 1:]],
                     dtype=np.int64).reshape(-1, 2)
    identity = np.arange(js.n_domains)
    if len(pairs) == 0:
        return NeckSearch(necks=(), pairs=0, segments=0, uncertified=(), lut=identity)
    start, end, which, gaps = neck_candidates(js, pairs, per_pair=per_pair, rng=rng)
    ok, rounds_at = certify_segments(kin, pieces, start, end, target, js.lo, js.span, rounds=rounds, group=which)
    tried = np.unique(which)
    parent = list(range(js.n_domains))
    necks = []
    for pid in tried:
        rows = np.flatnonzero((which == pid) & ok)
        if rows.size == 0:
            continue
        r = rows[np.lexsort((gaps[rows], rounds_at[rows]))[0]]     # the widest clearance first
        a, b = (int(v) for v in pairs[pid])
        along = start[r] + np.linspace(0, 1, check_points)[:, None] * (end[r] - start[r])
        seen = tuple(int(v) for v in np.unique(dkm_solutions(kin, along).counts))
        necks.append(Neck(domains=(a, b), start=tuple(float(v) for v in start[r]),
                          end=tuple(float(v) for v in end[r]), band_cells=int(gaps[r]), rounds=int(rounds_at[r]),
                          dkm_counts=seen))
        ra, rb = _find(parent, a), _find(parent, b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    joined = {tuple(k.domains) for k in necks}
    uncertified = tuple((int(a), int(b)) for a, b in pairs[tried] if (int(a), int(b)) not in joined)
    roots = np.array([_find(parent, d) for d in range(js.n_domains)], dtype=np.int64)
    return NeckSearch(necks=tuple(necks), pairs=len(tried), segments=len(start), uncertified=uncertified,
                      lut=_renumber(js, roots))


def _renumber(js: JointSpace, roots: np.ndarray) -> np.ndarray:
    """New ids for the joined domains (each old domain's root), by decreasing clean volume."""
    vol = np.bincount(roots, weights=js.clean_volumes, minlength=js.n_domains)
    keep = np.unique(roots)
    order = keep[np.lexsort((keep, -vol[keep]))]
    new = np.full(js.n_domains, -1, dtype=np.int64)
    new[order] = np.arange(len(order))
    return new[roots]


def join_domains(js: JointSpace, counts: DomainCounts, lut: np.ndarray) -> tuple[JointSpace, DomainCounts]:
    """The joint space and the counts with the domains relabelled by ``lut`` (old id -> new id):
    the joined domains' counts are the first's (they are equal: that made them candidates), their
    disagreements summed."""
    if np.array_equal(lut, np.arange(js.n_domains)):
        return js, counts
    D = int(lut.max()) + 1
    table = np.concatenate([lut, [-1]]).astype(np.int32)   # index -1 stays -1
    cd = table[js.coarse_domain]
    bd = table[js.block_domain]
    first = np.full(D, -1, dtype=np.int64)
    for old in range(len(lut) - 1, -1, -1):
        first[lut[old]] = old
    c = DomainCounts(counts=counts.counts[first], per_aspect=counts.per_aspect[first],
                     unplaced=np.bincount(lut, weights=counts.unplaced, minlength=D).astype(np.int64),
                     disagreements=np.bincount(lut, weights=counts.disagreements, minlength=D).astype(np.int64),
                     draws=None if counts.draws is None else counts.draws.relabelled(lut))
    new = JointSpace(lo=js.lo, hi=js.hi, coarse=js.coarse, fine=js.fine, coarse_domain=cd, blocks=js.blocks,
                     block_domain=bd, counts=np.zeros(D, dtype=np.int64), count_disagreements=np.zeros(D, dtype=np.int64),
                     periodic=js.periodic)
    new = new.with_counts(c)
    # what is summed over cells is the sum over the joined domains' cells
    for name in ("clean_volumes", "territory_volumes"):
        if name in js.__dict__:
            new.__dict__[name] = np.bincount(lut, weights=js.__dict__[name], minlength=D)
    if "band_cells" in js.__dict__:
        new.__dict__["band_cells"] = js.__dict__["band_cells"]
    return new, c
