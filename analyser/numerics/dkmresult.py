"""The results of `analyser.numerics.dkm.solve_dkm`: one joint vector (`DKMResult`) or many (`DKMBatch`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .conditioning import condition_numbers

__all__ = ["DKMResult", "DKMBatch", "FLAGS"]

# the joint-vector flags, in the order of their bits in DKMBatch.flag_bits
FLAGS = ("outside-limits", "near-singular", "path-failure")


@dataclass(frozen=True)
class DKMResult:
    """The real direct-kinematic solutions of one joint vector q.

    Attributes
    ----------
    q : (n,) joint vector.
    poses : (k, n) solutions, periodic coordinates wrapped, ordered by the periodic
        coordinates then the others (Table 1's order for the 3-RPR).
    det_A : (k,) det A at each solution; its sign names the aspect.
    residual : (k,) max |F(q, X)| after the Newton polish.
    cond_A : (k,) condition number of A.
    status : (k,) "regular" or "near-singular".
    flags : joint-vector level flags: "outside-limits", "near-singular", "path-failure".
    certified : (k,) with ``certify=True``: each solution proved by the Krawczyk test (a
        unique real solution in a small box around it); None when not asked.
    count_certified : with ``certify=True``: every complex solution certified, in disjoint
        boxes, as many as the certified root count: k is the number of real solutions.
    why : why the count is not certified ("" when it is, or when not asked).
    """
    q: np.ndarray
    poses: np.ndarray
    det_A: np.ndarray
    residual: np.ndarray
    cond_A: np.ndarray
    status: tuple[str, ...]
    flags: tuple[str, ...] = ()
    certified: tuple[bool, ...] | None = None
    count_certified: bool | None = None
    why: str = ""

    def __len__(self) -> int:
        return len(self.poses)

    def __repr__(self) -> str:
        head = f"DKMResult with {len(self)} real solutions at q = {np.round(self.q, 6).tolist()}"
        if self.count_certified is not None:
            head += ", count certified" if self.count_certified else f", count not certified ({self.why})"
        lines = [head + (f" [{', '.join(self.flags)}]" if self.flags else "")]
        cert = self.certified if self.certified is not None else (None,) * len(self)
        for i, (X, d, r, s, c) in enumerate(zip(self.poses, self.det_A, self.residual, self.status, cert)):
            lines.append(f"  {i + 1}: X = {np.round(X, 6).tolist()}, det A {'+' if d > 0 else '-'}, "
                         f"residual {r:.1e}{'' if s == 'regular' else ', ' + s}"
                         + ("" if c is None else (", certified" if c else ", not certified")))
        return "\n".join(lines)

    def to_json(self) -> dict:
        out = {"q": self.q.tolist(), "flags": list(self.flags),
               "solutions": [{"pose": X.tolist(), "det_A": float(d), "residual": float(r), "status": s}
                             for X, d, r, s in zip(self.poses, self.det_A, self.residual, self.status)]}
        if self.certified is not None:
            for sol, c in zip(out["solutions"], self.certified):
                sol["certified"] = bool(c)
            out["count_certified"] = bool(self.count_certified)
            out["why"] = self.why
        return out


@dataclass(frozen=True)
class DKMBatch:
    """The solutions of N joint vectors, as flat arrays; ``batch[i]`` is the `DKMResult` of q[i].

    Attributes
    ----------
    q : (N, n) joint vectors.
    owner : (M,) index into q of each solution; solutions of one q are contiguous, in order.
    poses, det_A, residual : (M, n), (M,), (M,).
    A : (M, n, n) A = dF/dX at each solution; cond_A : (M,) its condition number (computed on
        first use).
    near_singular : (M,) bool, the solution is near a type-2 singularity (the scaled condition
        number of A above `analyser.numerics.tolerances.NEAR_SINGULAR_COND`, or its path
        stalled at a merging pair).
    flag_bits : (N,) uint8, bit b set for FLAGS[b]; ``flags``: the same as N tuples of names.
    certified : (M,) bool with ``certify=True`` (else None); count_certified : (N,) bool (else
        None); why : N strings, why a count is not certified.
    counts : (N,) number of real solutions per joint vector; offsets : (N + 1,) where each
        joint vector's solutions start.
    """
    q: np.ndarray
    owner: np.ndarray
    poses: np.ndarray
    det_A: np.ndarray
    residual: np.ndarray
    A: np.ndarray = field(repr=False)
    near_singular: np.ndarray
    flag_bits: np.ndarray = field(repr=False)
    certified: np.ndarray | None = field(default=None, repr=False)
    count_certified: np.ndarray | None = field(default=None, repr=False)
    why: tuple[str, ...] | None = field(default=None, repr=False)

    @cached_property
    def cond_A(self) -> np.ndarray:
        return condition_numbers(self.A)

    @cached_property
    def counts(self) -> np.ndarray:
        return np.bincount(self.owner, minlength=len(self.q))

    @cached_property
    def offsets(self) -> np.ndarray:
        return np.concatenate([[0], np.cumsum(self.counts)])

    @cached_property
    def flags(self) -> tuple[tuple[str, ...], ...]:
        names = [tuple(f for b, f in enumerate(FLAGS) if bits >> b & 1) for bits in range(1 << len(FLAGS))]
        return tuple(names[b] for b in self.flag_bits.tolist())

    def __len__(self) -> int:
        return len(self.q)

    def __getitem__(self, i: int) -> DKMResult:
        if not -len(self) <= i < len(self):
            raise IndexError(i)
        i %= len(self)
        sel = slice(self.offsets[i], self.offsets[i + 1])
        status = tuple("near-singular" if s else "regular" for s in self.near_singular[sel])
        cert = None if self.certified is None else tuple(bool(c) for c in self.certified[sel])
        return DKMResult(q=self.q[i], poses=self.poses[sel], det_A=self.det_A[sel], residual=self.residual[sel],
                         cond_A=self.cond_A[sel], status=status, flags=self.flags[i], certified=cert,
                         count_certified=None if self.count_certified is None else bool(self.count_certified[i]),
                         why="" if self.why is None else self.why[i])

    def __iter__(self):
        return (self[i] for i in range(len(self)))
