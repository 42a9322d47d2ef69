"""The image g(S) of the type-2 singular surface, covered by a thin band of fine joint cells.

Only g(S) cuts the inside of the joint box into joint-space domains (the joint-limit
surfaces map onto its faces), so a sound, thin cover of g(S) is what separates the
domains, thin ones included. It is built in two steps:

1. **Pieces.** Every leaf of W that S may cross is cut into pieces P, each split along the
   axis that widens its enclosure most, until the affine enclosure of g over it is thin:

       g(P)  ⊂  g(c) + M (P - c)  ⊕  [-r, r],      M = mid Jg(P),  r = rad Jg(P) . h,

   (mean-value theorem with the interval Jacobian Jg(P) of g; c the centre and h the
   half-widths of P). On S the Jacobian of g is singular, so the zonotope M (P - c) is flat
   to first order and r is second order: the image of a piece is a thin plate, not the
   box hull of a fat parallelepiped. Pieces on which det A is certified nonzero (S does not
   cross them) or whose image certainly misses the joint box are dropped.

   "Thin" is what the band needs: the enclosure's half-width across its plate (along the
   plate's normal) within the remainder, ``r <= target`` joint by joint, or, where an
   ``overhang`` is given, the half-width across the plate within the target and r within the
   overhang along it. Near the edge of g's domain (a leg almost stretched) one joint's
   remainder grows like h^2 / m^3 at reach margin m while the plate lies along that joint:
   the first test alone cut S there into needles a tenth of a joint cell wide (the 3-PRR's
   leaves near its legs' edges: hundreds of pieces each).
2. **Marking.** Every fine cell of the joint grid that meets a piece's enclosure is marked,
   by an exact separating-axis test descending from coarser cells
   (`analyser.sets.raster_c`). Whatever the sampling, every point of g(S) lies in a
   marked cell.

The edges of g's domain (a leg stretched or folded: a radicand c of g vanishes) bound Q inside
the joint box and are cut likewise, with g on the edge (`singular_pieces`' ``edge_boxes``). g is
not singular there, so a piece's affine enclosure is a solid as thick as its box's image; on the
edge one coordinate follows from c's value at the centre and its interval gradient, and the
piece is enclosed as a plate in the tangent plane of the edge's image (`analyser.sets.edge_plates`).

A periodic joint's values are taken modulo its period: each enclosure is moved into the
window, with a copy one period over where it crosses the window's edge (`wrap_copies`).

A piece of S whose Jacobian cannot be bounded (g not differentiable there, e.g. a square root
at zero: a leg almost stretched) is cut in the space of (X, q), where F is smooth, into thin
plates of its image (`analyser.sets.lifted_pieces`). Where that cannot run, it is enclosed by
its plain interval box after a few splits: still sound. That box's image is a needle along the
leg's joint, and S crosses a short stretch of it: where det A has a test of its own as a
function of (X, q) (`SignEnclosure.lifted_sign`), the box is cut along the joints and the parts
where det A(X, q) keeps its sign are dropped (`analyser.sets.image_cut`), as it is for any piece
still too wide after the most splits.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np

from ..numerics.kinematics import Kinematics
from ..numerics.regularity import SignEnclosure
from .image_cut import IMAGE_CELLS, cut_images, halves
from .lifted_pieces import lifted_pieces
from .edge_plates import edge_plates
from .raster_c import mark_zonotopes, separating_axes

__all__ = ["SingularPieces", "singular_pieces", "cut_again", "mark_singular_image", "zonotope_tests",
           "affine_enclosure", "wrap_copies", "thin_across"]


@dataclass(frozen=True, eq=False)
class SingularPieces:
    """Affine enclosures of g over pieces of S and of the edges of g's domain:
    g(piece) ⊂ {z + G v : |v| <= 1} ⊕ [-r, r].

    z : (P, n) centres g(c); G : (P, n, n) generators (column j: M e_j h_j; an edge's plate has a
        zero column, `analyser.sets.edge_plates`; a piece taken by its interval box has none); r : (P, n).
    lo, hi : (P, n) the pose box of each piece; source : (P,) the input box it was cut from.
    surface : (P,) which surface the piece covers: 0 for S, k + 1 for the edge k of g's domain
        (`Kinematics.edges`), so that it is cut again as the same surface (`cut_again`).
    evaluations : interval evaluations spent cutting them.
    """
    z: np.ndarray
    G: np.ndarray
    r: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    source: np.ndarray
    surface: np.ndarray
    evaluations: int

    def __len__(self) -> int:
        return len(self.z)


UNBOUNDED_SPLITS = 3  # per axis: where g is not Lipschitz, cutting more thins the band little
# (where F and A of (X, q) have the centred form, such pieces are cut in (X, q) instead, at once:
# `analyser.sets.lifted_pieces`)


def wrap_copies(kinematics: Kinematics, z: np.ndarray, G: np.ndarray, r: np.ndarray):
    """Zonotopes of the lifted g (a periodic joint's values need not lie in its window) moved into
    the joint box: each centre taken modulo the period into the window, and a copy shifted by
    one period wherever the zonotope crosses the window's edge, so that marking or testing the
    copies inside the box is sound for g modulo the period. Returns z, G, r and the owner of
    each copy (its index in the input)."""
    periods = kinematics.robot.joint_periods
    owner = np.arange(len(z))
    if not any(p is not None for p in periods) or len(z) == 0:
        return z, G, r, owner
    z = kinematics.wrap_joints(z)
    hull = np.abs(G).sum(axis=2) + r
    lo, _ = np.array(kinematics.robot.joint_limits, dtype=float).T
    parts = [(z, owner)]
    for i, period in enumerate(periods):
        if period is None:
            continue
        zz, oo = np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
        hh = hull[oo, i]
        for shift, cross in ((period, zz[:, i] - hh < lo[i]), (-period, zz[:, i] + hh > lo[i] + period)):
            moved = zz[cross].copy()
            moved[:, i] += shift
            parts.append((moved, oo[cross]))
    z2 = np.concatenate([p[0] for p in parts])
    owner = np.concatenate([p[1] for p in parts])
    return z2, G[owner], r[owner], owner


def affine_enclosure(kinematics: Kinematics, lo: np.ndarray, hi: np.ndarray):
    """g(box) ⊂ {z + G v : |v| <= 1} ⊕ [-r, r] for pose boxes [lo, hi] (M, n), by the mean-value
    theorem with the interval Jacobian of g; boxes where it is unbounded get their interval box
    (G = 0). Returns z (M, n), G (M, n, n), r (M, n)."""
    n = kinematics.robot.n
    JL, JH = kinematics.g_jacobian_enclosure()(lo, hi)
    JL, JH = JL.reshape(-1, n, n), JH.reshape(-1, n, n)
    h = (hi - lo) / 2
    with np.errstate(invalid="ignore"):
        M = (JL + JH) / 2
        R = np.maximum(JH - M, M - JL) * (1 + 1e-12)
        r = (R * h[:, None, :]).sum(axis=2)
    z = kinematics.g((lo + hi) / 2) if len(lo) else np.empty((0, n))
    r = r + 1e-12 * (1 + np.abs(z))
    bad = ~(np.isfinite(r).all(axis=1) & np.isfinite(M).all(axis=(1, 2)))
    if bad.any():
        L, H = kinematics.enclosure(centred=True)(lo[bad], hi[bad])
        z[bad] = (L[:, :n] + H[:, :n]) / 2
        r[bad] = (H[:, :n] - L[:, :n]) / 2 * (1 + 1e-12) + 1e-12 * (1 + np.abs(H[:, :n]))
        M[bad] = 0.0
    return z, M * h[:, None, :], r


def singular_pieces(kinematics: Kinematics, lo: np.ndarray, hi: np.ndarray, target: np.ndarray,
                    max_splits: int = 40, mean_value: bool = True, edge_boxes=None, progress=None,
                    overhang: np.ndarray | None = None) -> SingularPieces:
    """Cut the pose boxes [lo, hi] (M, n) into pieces of S whose affine enclosure of g has a
    remainder at most ``target`` (n,) per joint, or is as thin across its plate with a
    remainder at most ``overhang`` (n,) along it (see the module docstring), and likewise the
    boxes ``edge_boxes`` (lo, hi) that an edge of g's domain may cross into pieces of that edge
    (g on the edge), so that the band covers the image of every surface that bounds a
    joint-space domain inside the joint box. ``progress(what, split, pending, pieces)`` hears
    of each round of splits."""
    say = (lambda what: None) if progress is None else (lambda what: lambda *a: progress(what, *a))
    parts = [_pieces(kinematics, 0, lo, hi, target, max_splits, mean_value, say("S"), overhang)]
    if edge_boxes is not None and kinematics.edges:
        e_lo, e_hi = (np.asarray(b, dtype=float) for b in edge_boxes)
        for k, rows in enumerate(_edge_rows(kinematics, e_lo, e_hi)):
            part = _pieces(kinematics, k + 1, e_lo[rows], e_hi[rows], target, max_splits, mean_value,
                           say(f"edge {k + 1} of g's domain"), overhang)
            parts.append(replace(part, source=rows[part.source]))
    return _concatenate(parts)


def _edge_rows(kinematics: Kinematics, lo: np.ndarray, hi: np.ndarray) -> list[np.ndarray]:
    """For each edge {c = 0} of g's domain, the boxes [lo, hi] whose enclosure of c holds 0: one
    evaluation of the conditions (`Kinematics.g_real`) for all the edges, where each edge's own
    enclosure (g on it, all the conditions, with the centred form) would be evaluated on every box
    first. Sound: a box where c is certainly of one sign holds no point of the edge."""
    L, H = kinematics.g_real(lo, hi)
    n = kinematics.robot.n
    out = []
    for edge in kinematics.edges:
        j = n + kinematics.conditions.index(edge.condition)
        out.append(np.flatnonzero(~((L[:, j] > 0) | (H[:, j] < 0))))   # (a NaN bound keeps its box)
    return out


def cut_again(kinematics: Kinematics, lo: np.ndarray, hi: np.ndarray, surface: np.ndarray, target: np.ndarray,
              max_splits: int = 40, mean_value: bool = True) -> SingularPieces:
    """Cut the pose boxes [lo, hi] (M, n) of pieces of ``surface`` (M,) (their `SingularPieces.surface`)
    again with the remainder ``target``, each as a piece of its own surface (S, or an edge of g's
    domain); ``source`` indexes the input rows."""
    surface = np.asarray(surface)
    parts = []
    for s in np.unique(surface):
        rows = np.flatnonzero(surface == s)
        part = _pieces(kinematics, int(s), lo[rows], hi[rows], target, max_splits, mean_value)
        parts.append(replace(part, source=rows[part.source]))
    return _concatenate(parts, kinematics.robot.n)


def _concatenate(parts: list[SingularPieces], n: int | None = None) -> SingularPieces:
    if len(parts) == 1:
        return parts[0]
    if not parts:
        e = np.empty((0, n))
        return SingularPieces(z=e, G=np.empty((0, n, n)), r=e, lo=e, hi=e, source=np.empty(0, dtype=np.int64),
                              surface=np.empty(0, dtype=np.int64), evaluations=0)
    cat = lambda name: np.concatenate([getattr(p, name) for p in parts])
    return SingularPieces(z=cat("z"), G=cat("G"), r=cat("r"), lo=cat("lo"), hi=cat("hi"), source=cat("source"),
                          surface=cat("surface"), evaluations=sum(p.evaluations for p in parts))


def _surface(kinematics: Kinematics, surface: int, mean_value: bool):
    """What `_pieces` cuts for a surface (0: S, k + 1: the edge k of g's domain): the enclosure
    whose output n vanishes on it, the Jacobian of g on it, g's value at points, and the first
    output that says where g is real, and det A(X, q)'s sign test over pose boxes times joint
    boxes where there is one (`cut_images`), else None."""
    n = kinematics.robot.n
    if surface == 0:
        enclose = kinematics.singular_enclosure if mean_value else kinematics.enclosure(centred=False)
        lifted = None
        if isinstance(enclose, SignEnclosure):   # det A's sign alone: det B's tests skipped
            lifted = enclose.lifted_sign if enclose.lifted is not None else None
            enclose = functools.partial(enclose, det_b=False)
        return enclose, kinematics.g_jacobian_enclosure(), kinematics.g, n + 2, lifted
    edge = kinematics.edges[surface - 1]
    return edge.enclosure, edge.jacobian, _point_value(edge.enclosure, n), n + 1, None


def _point_value(enclosure, n: int):
    """The value of the first n outputs at points, from the enclosure of the degenerate box (its
    rounding is far below the remainders added to it)."""
    def value(c):
        L, H = enclosure(c, c)
        return (L[:, :n] + H[:, :n]) / 2
    return value


def thin_across(M: np.ndarray, h: np.ndarray, r: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Whether each enclosure g(c) + M (P - c) ⊕ [-r, r] (M (P, n, n), half-widths h and
    remainders r (P, n)) lies within ``target`` (n,) of a plane through g(c): in coordinates
    scaled by the target, its half-width sum_j |ν . M h_j| + sum_i |ν_i| r_i along a unit
    normal ν is at most 1, for ν among the normals of its generators taken n - 1 at a time
    (n = 3: the cross products of two; n = 2: the perpendicular of each; otherwise the last left
    singular vector of the scaled generators, the plate's normal). (P,) bool."""
    P, n = h.shape
    if P == 0:
        return np.zeros(0, dtype=bool)
    G = M * h[:, None, :] / target[:, None]
    r = r / target
    if n == 3:   # the cross products of the generators two at a time, spelled out (np.cross is slow)
        a = G.transpose(0, 2, 1).copy()          # a[:, j] is generator j
        normals = [np.stack([a[:, p, 1] * a[:, q, 2] - a[:, p, 2] * a[:, q, 1],
                             a[:, p, 2] * a[:, q, 0] - a[:, p, 0] * a[:, q, 2],
                             a[:, p, 0] * a[:, q, 1] - a[:, p, 1] * a[:, q, 0]], axis=1)
                   for p, q in ((0, 1), (1, 2), (0, 2))]
    elif n == 2:
        normals = [np.stack([-G[:, 1, j], G[:, 0, j]], axis=1) for j in range(2)]
    else:
        normals = [np.linalg.svd(G)[0][:, :, -1]]
    best = np.full(P, np.inf)
    rr = np.abs(r)
    for v in normals:
        norm = np.sqrt((v * v).sum(axis=1))
        with np.errstate(invalid="ignore", divide="ignore"):
            v = v / norm[:, None]
            across = np.abs(np.matmul(v[:, None, :], G)[:, 0]).sum(axis=1) + (np.abs(v) * rr).sum(axis=1)
        best = np.where(norm > 0, np.fmin(best, across), best)
    return best <= 1.0


def _pieces(kinematics: Kinematics, surface: int, lo, hi, target, max_splits, mean_value,
            progress=None, overhang=None) -> SingularPieces:
    """Pieces of ``surface`` (`_surface`), the zero set of output n of its enclosure (det A, or
    an edge's condition), where the first n outputs (g, or g on the edge) meet the joint box and
    the outputs that say where g is real are not all certainly negative, with affine
    enclosures by the Jacobian of g on it, thin as `singular_pieces` says. A piece of S whose
    Jacobian is unbounded is cut in the space of (X, q) where F and A have the centred form there
    (`analyser.sets.lifted_pieces`); elsewhere it is taken with its interval box after
    ``UNBOUNDED_SPLITS`` n splits, as is any piece at ``max_splits``, whose box's image is then
    cut along the joints where det A(X, q) has a sign test of its own and an ``overhang`` is
    given (`cut_images`)."""
    enclose, jac, point, real_from, lifted = _surface(kinematics, surface, mean_value)
    plates = edge_plates(kinematics.edges[surface - 1]) if surface else None
    robot = kinematics.robot
    n = robot.n
    cut = lifted is not None and overhang is not None   # (overhang: one fine joint cell)
    lift = surface == 0 and mean_value and kinematics.lifted_f is not None
    early = 0 if lift else UNBOUNDED_SPLITS * n
    qlo, qhi = kinematics.stops
    lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
    src = np.arange(len(lo))
    out_c, out_h, out_M, out_R, out_lo, out_hi, out_src = [], [], [], [], [], [], []
    evaluations = 0
    for it in range(max_splits + 1):
        if len(lo) == 0:
            break
        L, H = enclose(lo, hi)
        evaluations += len(lo)
        keep = (L[:, n] <= 0) & (H[:, n] >= 0) & np.all((H[:, :n] >= qlo) & (L[:, :n] <= qhi), axis=1) \
            & np.all(H[:, real_from:] >= 0, axis=1)
        lo, hi, L, H, src = lo[keep], hi[keep], L[keep], H[keep], src[keep]
        # its radicands among the conditions, where those have the centred form
        JL, JH = jac(lo, hi, (L[:, real_from:], H[:, real_from:]) if mean_value or surface else None)
        JL, JH = JL.reshape(-1, n, n), JH.reshape(-1, n, n)
        h = (hi - lo) / 2
        with np.errstate(invalid="ignore"):
            M = (JL + JH) / 2
            R = np.maximum(JH - M, M - JL) * (1 + 1e-12)
            contrib = R * h[:, None, :]                     # (P, i, j): rad Jg_ij h_j
        r = contrib.sum(axis=2)
        finite = np.isfinite(r).all(axis=1) & np.isfinite(M).all(axis=(1, 2))
        done = finite & np.all(r <= target, axis=1)
        if plates is not None:   # an edge's pieces as plates (`analyser.sets.edge_plates`) where they hold
            shift, plate_G, plate_r, plate = plates(lo, hi, M, h, r)   # (finite only where M and r are)
            if overhang is not None:
                along = np.flatnonzero(plate & ~done & np.all(plate_r <= overhang, axis=1))
                done[along[thin_across(plate_G[along], np.ones((len(along), n)), plate_r[along], target)]] = True
        if overhang is not None:   # (across a plane, at least min_i r_i / target_i: one joint within its target)
            along = np.flatnonzero(finite & ~done & np.all(r <= overhang, axis=1) & np.any(r <= target, axis=1))
            done[along[thin_across(M[along], h[along], r[along], target)]] = True
        # by its plain interval box (a zonotope with axis generators): the rest at max_splits, and
        # early a piece whose Jacobian stays unbounded (g not Lipschitz: the edge of its domain),
        # which is cut in (X, q) where it can be
        box = ~done if it == max_splits else (~finite if it >= early else np.zeros(len(lo), bool))
        taken = box.copy()
        if lift and box.any():
            rows = np.flatnonzero(box & ~finite)
            box[rows] = False
            z, G, r_, p_lo, p_hi, part, spent = lifted_pieces(kinematics, lo[rows], hi[rows], L[rows, :n], H[rows, :n],
                                                              target)
            evaluations += spent
            out_c.append(z), out_h.append(np.ones((len(z), n))), out_M.append(G), out_R.append(r_)
            out_lo.append(p_lo), out_hi.append(p_hi), out_src.append(src[rows][part])
        if box.any():
            rows = np.flatnonzero(box)
            b_lo, b_hi = L[rows, :n], H[rows, :n]
            if cut:   # the image cut along the joints where det A(X, q) keeps its sign (`cut_images`)
                b_lo, b_hi = np.maximum(b_lo, qlo), np.minimum(b_hi, qhi)
                p_lo, p_hi, part = cut_images(lifted, lo[rows], hi[rows], b_lo, b_hi, IMAGE_CELLS * overhang)
                b_lo, b_hi, rows = p_lo, p_hi, rows[part]
            out_c.append((b_lo + b_hi) / 2)
            out_h.append(np.zeros((len(rows), n)))
            out_M.append(np.zeros((len(rows), n, n)))
            out_R.append((b_hi - b_lo) / 2 * (1 + 1e-12) + 1e-12 * (1 + np.abs(b_hi)))
            out_lo.append(lo[rows]), out_hi.append(hi[rows]), out_src.append(src[rows])
        out_lo.append(lo[done]), out_hi.append(hi[done]), out_src.append(src[done])
        c = (lo[done] + hi[done]) / 2
        out_c.append(point(c) if len(c) else np.empty((0, n)))
        if plates is None:
            out_h.append(h[done])
            out_M.append(M[done])
            out_R.append(r[done] + 1e-12 * (1 + np.abs(out_c[-1])))   # the rounding of g(c)
        else:   # an edge's piece as its plate wherever that holds, however it was found thin (the plate
            # is the image of the edge's part of the box; its r' may pass the target that r met)
            flat = plate[done]
            out_c[-1] = out_c[-1] + np.where(flat[:, None], shift[done], 0.0)
            out_h.append(np.where(flat[:, None], 1.0, h[done]))
            out_M.append(np.where(flat[:, None, None], plate_G[done], M[done]))
            out_R.append(np.where(flat[:, None], plate_r[done], r[done]) + 1e-12 * (1 + np.abs(out_c[-1])))
        if progress is not None:
            progress(it, int((~done & ~taken).sum()), sum(len(c) for c in out_c))
        if it == max_splits:
            break
        go = ~done & ~taken
        lo, hi, h, contrib, finite, src = lo[go], hi[go], h[go], contrib[go], finite[go], src[go]
        if len(lo) == 0:
            break
        # split along the axis whose column widens the remainder most (the widest where unbounded)
        score = np.where(finite[:, None], np.nan_to_num(contrib.max(axis=1), nan=np.inf, posinf=np.inf), 0.0)
        score = np.where(finite[:, None], score, hi - lo)
        lo, hi = halves(lo, hi, np.argmax(score, axis=1))
        src = np.concatenate([src, src])
    if not out_c:
        e = np.empty((0, n))
        return SingularPieces(z=e, G=np.empty((0, n, n)), r=e, lo=e, hi=e, source=np.empty(0, dtype=np.int64),
                              surface=np.empty(0, dtype=np.int64), evaluations=evaluations)
    c = np.concatenate(out_c)
    h = np.concatenate(out_h)
    M = np.concatenate(out_M)
    r = np.concatenate(out_R)
    z, G, r, own = wrap_copies(kinematics, c, M * h[:, None, :], r)
    return SingularPieces(z=z, G=G, r=r, lo=np.concatenate(out_lo)[own], hi=np.concatenate(out_hi)[own],
                          source=np.concatenate(out_src)[own], surface=np.full(len(z), surface, dtype=np.int64),
                          evaluations=evaluations)


def zonotope_tests(z: np.ndarray, G: np.ndarray, r: np.ndarray, cell: np.ndarray):
    """What the separating-axis tests of `analyser.sets.raster_c` need for the zonotopes
    {z + G v : |v| <= 1} ⊕ [-r, r]: their axes (P, A, n) (those where the zonotope is thinnest
    against a cell of half-widths ``cell`` first: they separate most cells), their radii on
    each axis (P, A), and the half-widths of their box hulls (P, n)."""
    axes = separating_axes(G)
    zrad = np.abs(np.einsum("pak,pkj->paj", axes, G)).sum(axis=2) + np.einsum("pak,pk->pa", np.abs(axes), r)
    order = np.argsort(zrad / (np.abs(axes) @ cell + 1e-300), axis=1)
    axes = np.take_along_axis(axes, order[:, :, None], axis=1)
    zrad = np.take_along_axis(zrad, order, axis=1)
    return axes, zrad, np.abs(G).sum(axis=2) + r


def mark_singular_image(pieces: SingularPieces, lo: np.ndarray, hi: np.ndarray, fine: int,
                        start: int | None = None) -> np.ndarray:
    """Sorted Morton indices (`analyser.sets.raster_c.morton`; 2^fine cells per axis of the box
    [lo, hi]) of the fine cells that meet the enclosure of some piece: a band that covers g(S)."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if len(pieces) == 0:
        return np.empty(0, dtype=np.int64)
    start = max(0, fine - 3) if start is None else start
    return mark_zonotopes(pieces.z, pieces.G, pieces.r, lo, hi - lo, fine, start)
