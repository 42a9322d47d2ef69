"""Joints that enter the DKM system through cos and sin, lifted to parameter pairs.

A revolute actuator's angle q enters G(z; q) = 0 through cos q and sin q: the family is then
analytic in q but not algebraic, and the trace test, which cuts an algebraic curve of the
parameter line with a pencil, finds infinitely many witnesses (cos is periodic along any
complex line) and cannot close. Replacing (cos q, sin q) by two free parameters (C, S) gives a
family polynomial in its parameters again, over a larger parameter space in which the circle
C^2 + S^2 = 1 is a subvariety. Its fibre over a generic (C, S) can be certified by the trace
test; tracked to a generic point of the circle, its paths end at every isolated solution
there (coefficient-parameter continuation, Morgan and Sommese 1989), and the ones that go to
infinity are solutions that the circle lacks.

`lift_joints(system, joints)` returns the lifted system, or None where no joint needs it or
where a joint enters otherwise too (inside another function, or both inside and outside
cos and sin).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

__all__ = ["JointLift", "lift_joints"]


@dataclass(frozen=True)
class JointLift:
    """G(z; p) with p the lifted parameters: per joint, q itself, or (C, S) for (cos q, sin q).

    parameters : the sympy symbols p, joint by joint.
    system : the polynomial system with cos q, sin q replaced by C, S.
    pairs : per joint, whether it is lifted.
    """
    parameters: tuple
    system: tuple
    pairs: tuple

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """The lifted parameters (..., k) of joint vectors q (..., n), complex."""
        q = np.asarray(q, dtype=complex)
        cols = []
        for j, paired in enumerate(self.pairs):
            cols += [np.cos(q[..., j]), np.sin(q[..., j])] if paired else [q[..., j]]
        return np.stack(cols, axis=-1)

    def generic(self, q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Lifted parameters near those of q (n,), each pair moved off the circle C^2 + S^2 = 1
        by a random complex factor: a generic point of the lifted parameter space."""
        p = self(q)
        for k in self._pair_columns():
            p[k] *= 1 + 0.5 * (rng.normal() + 1j * rng.normal())
        return p

    def _pair_columns(self) -> list[int]:
        out, k = [], 0
        for paired in self.pairs:
            if paired:
                out += [k, k + 1]
            k += 2 if paired else 1
        return out


def lift_joints(system, joints) -> JointLift | None:
    """The system with every joint that appears inside cos or sin lifted to a pair (C, S), or
    None where none does, or where the lifted system is not rational in its parameters (a
    joint also outside cos and sin, or inside another function)."""
    system = [sp.expand(sp.expand_trig(e)) for e in system]
    inside = {q for e in system for f in e.atoms(sp.cos, sp.sin) for q in joints if f.has(q)}
    if not inside:
        return None
    parameters, replace, pairs = [], {}, []
    for q in joints:
        if q in inside:
            C, S = sp.symbols(f"C_{q.name} S_{q.name}")
            replace.update({sp.cos(q): C, sp.sin(q): S})
            parameters += [C, S]
        else:
            parameters.append(q)
        pairs.append(q in inside)
    lifted = [sp.expand(e.xreplace(replace)) for e in system]
    if any(e.has(q) for e in lifted for q in inside) or not all(e.is_rational_function(*parameters)
                                                                for e in lifted):
        return None
    return JointLift(tuple(parameters), tuple(lifted), tuple(pairs))
