"""Region adjacency across g(S): the sheets of neighbouring joint-space domains paired by crossings.

Along an axis line from a clean coarse cell of a domain D1 through the band to a clean coarse
cell of D2 (the fine cells on the line go from D1 through the band to D2), the solutions of
D1's sheets at the first end are tracked across; those that stay regular arrive at solutions
of D2's sheets, which lie in the same aspect: the two sheets' regions are adjacent across the
characteristic surfaces (paper, section 5.1). The sheets come from `analyser.sets.sheets`.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..numerics.continuation import CONVERGED, continue_along
from ..numerics.kinematics import Kinematics
from .jointspace import JointSpace
from .sheets import Sheets, solution_slots

__all__ = ["cross_band", "crossing_lines"]


def crossing_lines(js: JointSpace, rng: np.random.Generator, per_pair: int, max_gap: int = 4,
                   tries: int = 20):
    """Candidate crossings: (axis, first clean coarse cell u (n coordinates), gap + 1, domain of u,
    domain of w) along an axis, where u and the clean cell w after a gap of mixed cells belong to
    two domains, and the fine cells of the gap on the line through the middle fine cell of its
    blocks run from u's domain through the band to w's. Up to ``per_pair`` per pair of domains,
    from ``tries`` times as many drawn at random."""
    n, s = js.n, js.sub
    R = 1 << js.coarse
    shape_c = (R,) * n
    cd = js.coarse_domain.reshape(shape_c)
    found = []
    for axis in range(n):
        g = np.moveaxis(cd, axis, -1)                      # lines along the axis, last
        lines = g.reshape(-1, R)
        clean = lines >= 0
        # a clean cell followed by a mixed one, then the next clean cell within max_gap
        li, p0 = np.nonzero(clean[:, :-1] & ~clean[:, 1:])
        gap = np.zeros(len(li), dtype=np.int64)
        for t in range(2, max_gap + 2):
            at = p0 + t
            open_ = (gap == 0) & (at < R)
            hit = open_.copy()
            hit[open_] = clean[li[open_], at[open_]]
            gap[hit] = t - 1
        k_ok = gap > 0
        li, p0, gap = li[k_ok], p0[k_ok], gap[k_ok]
        d1, d2 = lines[li, p0], lines[li, p0 + gap + 1]
        keep = d1 != d2
        li, p0, d1, d2, gap = li[keep], p0[keep], d1[keep], d2[keep], gap[keep]
        if li.size == 0:
            continue
        # a few random candidates per pair of domains
        pair = d1.astype(np.int64) * (js.n_domains + 1) + d2
        order = np.lexsort((rng.random(len(li)), pair))
        first = np.searchsorted(pair[order], pair[order])
        pick = order[np.arange(len(order)) - first < tries * per_pair]
        li, p0, d1, d2, gap = li[pick], p0[pick], d1[pick], d2[pick], gap[pick]
        other = np.array(np.unravel_index(li, g.shape[:-1])).T             # (m, n - 1)
        coords = np.insert(other, axis, p0, axis=1)                         # u's coordinates
        # the fine cells on the line through the gap: s per mixed coarse cell, band marked -2 past the gap
        local = [s // 2] * n
        line_local = []
        for t in range(s):
            local[axis] = t
            line_local.append(np.ravel_multi_index(local, (s,) * n))
        line_local = np.array(line_local)
        line = np.full((len(li), max_gap * s), -2, dtype=np.int64)
        for step in range(1, max_gap + 1):
            inside = step <= gap
            c = coords[inside].copy()
            c[:, axis] += step
            b = np.searchsorted(js.blocks, np.ravel_multi_index(c.T, shape_c))
            line[np.flatnonzero(inside)[:, None], (step - 1) * s + np.arange(s)[None, :]] = \
                js.block_domain[b[:, None], line_local[None, :]]
        used = line != -2
        band = line == -1
        has = band.any(axis=1)
        first_b = np.argmax(band, axis=1)
        last_b = line.shape[1] - 1 - np.argmax(band[:, ::-1], axis=1)
        cols = np.arange(line.shape[1])[None, :]
        before, after = cols < first_b[:, None], (cols > last_b[:, None]) & used
        ok = has & np.all(~before | (line == d1[:, None]), axis=1) & np.all(~after | (line == d2[:, None]), axis=1)
        ok &= np.all(before | after | ~used | band, axis=1)
        rows = np.flatnonzero(ok)
        found.append(np.column_stack([np.full(len(rows), axis), coords[rows], gap[rows] + 1, d1[rows], d2[rows]]))
    if not found:
        return np.empty((0, n + 4), dtype=np.int64)
    out = np.concatenate(found).astype(np.int64)
    pair = out[:, -2] * (js.n_domains + 1) + out[:, -1]
    order = np.lexsort((rng.random(len(out)), pair))
    first = np.searchsorted(pair[order], pair[order])
    return out[np.sort(order[np.arange(len(order)) - first < per_pair])]


def cross_band(kin: Kinematics, js: JointSpace, sheets: Sheets, per_pair: int = 12,
               rng: np.random.Generator | None = None) -> Sheets:
    """``sheets`` with their adjacency across g(S) (see the module docstring): ``per_pair``
    lines per pair of neighbouring domains."""
    rng = np.random.default_rng(0) if rng is None else rng
    adjacency, count = _cross(kin, js, sheets, per_pair, rng)
    return replace(sheets, adjacency=adjacency, crossings=count)


def _cross(kin: Kinematics, js: JointSpace, sheets: Sheets, per_pair: int, rng: np.random.Generator):
    n, s = js.n, js.sub
    cands = crossing_lines(js, rng, per_pair)
    if len(cands) == 0:
        return set(), 0
    axis, u, step, d1, d2 = cands[:, 0], cands[:, 1:n + 1], cands[:, n + 1], cands[:, n + 2], cands[:, n + 3]
    w_c = js.span / (1 << js.coarse)
    w_f = js.span / (1 << js.fine)
    # the line through the middle fine cell (s // 2) of the gap's blocks, from u's centre to w's
    q1 = js.lo + (u * s + s // 2 + 0.5) * w_f
    rows_ = np.arange(len(cands))
    q1[rows_, axis] = js.lo[axis] + (u[rows_, axis] + 0.5) * w_c[axis]
    q2 = q1.copy()
    q2[rows_, axis] += step * w_c[axis]
    tree = sheets.tree
    l1, l2 = tree.locate(q1), tree.locate(q2)
    use = sheets.reached[l1] & sheets.reached[l2]
    q1, q2, l1, l2, d1, d2 = q1[use], q2[use], l1[use], l2[use], d1[use], d2[use]
    k_of = np.array([len(sheets.sheet_aspect.get(int(d), ())) for d in d1], dtype=np.int64)
    rows, slot = solution_slots(np.arange(len(q1)), k_of)
    # the sheets of the first end, carried from its leaf's centre to the end point, then across
    c1 = tree.centres(l1[rows])
    Xa, st_a = continue_along(kin, c1, q1[rows], sheets.solutions[l1[rows], slot])
    Xb, st_b = continue_along(kin, q1[rows], q2[rows], Xa)
    good = (st_a == CONVERGED) & (st_b == CONVERGED)
    arrive = sheets.label(kin, q2[rows[good]], Xb[good], l2[rows[good]])
    out = set()
    for r, s_, t in zip(rows[good], slot[good], arrive):
        if t >= 0:
            a, b = (int(d1[r]), int(s_)), (int(d2[r]), int(t))
            out.add((min(a, b), max(a, b)))
    return out, len(q1)
