"""`Options`: what an analysis computes and how finely, with named presets.

Every random choice of an analysis is seeded from here: ``seed`` seeds the samples (the
DKM counts of the joint-space domains and the checks), ``dkm_seed`` the monodromy loops that
find the start solutions of the direct-kinematics homotopy.
"""

from __future__ import annotations

import hashlib
import json
import numbers
from dataclasses import asdict, dataclass, replace

from .model.errors import InputError
from .numerics.homotopy import DEFAULT_START_SEED

__all__ = ["Options", "PRESETS", "with_options"]


@dataclass(frozen=True)
class Options:
    """What an analysis computes, and how finely.

    depth : the workspace tree's depth (2^depth cells per axis at most), where W is classified.
    singular_depth : the depth of W's leaves where the singular surface may pass (None: depth + 2),
        so that the aspects' boundary is thin.
    joint_depth : the fine joint grid's depth, where the band covering g(S) lies (None: depth + 3,
        at most 33 // n).
    band_remainder : the second-order remainder of the affine image of a singular piece, in fine
        joint cells: the band's thickness beyond the cells g(S) crosses (across the piece's
        plate; along it, at most one fine cell).
    characteristic_depth : the depth to which leaves straddling S_c are refined (None: depth).
    min_depth : levels subdivided before any classification.
    mean_value : the centred interval form, intersected with the natural one (W's cells, the pieces of S).
    speck_fraction : aspects below this fraction of vol W, and joint-space domains below this
        fraction of vol Q, are specks: reported apart.
    count_samples : joint vectors solved per joint-space domain to measure its DKM count.
    crossings_per_pair : lines tracked across g(S) per pair of neighbouring domains.
    check_samples : joint vectors drawn uniformly in the joint box for the checks.
    seed : seeds the samples (domain counts, crossings, checks).
    dkm_seed : seeds the monodromy loops of the DKM start system.
    """
    depth: int = 7
    singular_depth: int | None = None
    joint_depth: int | None = None
    band_remainder: float = 0.15
    characteristic_depth: int | None = None
    min_depth: int = 2
    mean_value: bool = True
    speck_fraction: float = 1e-4
    count_samples: int = 3
    crossings_per_pair: int = 12
    check_samples: int = 10000
    seed: int = 0
    dkm_seed: int = DEFAULT_START_SEED

    def __post_init__(self):
        for name in ("depth", "singular_depth", "joint_depth", "characteristic_depth"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, int) or not 1 <= v <= 16):
                raise InputError(f"{name} must be an integer from 1 to 16, got {v!r}")
        for name in ("seed", "dkm_seed"):   # (numpy's generators take no negative seed)
            v = getattr(self, name)
            if not isinstance(v, numbers.Integral) or isinstance(v, bool) or v < 0:
                raise InputError(f"{name} must be a non-negative integer, got {v!r}")
        if not self.band_remainder > 0:
            raise InputError(f"band_remainder must be > 0, got {self.band_remainder!r}")
        if self.count_samples < 1 or self.check_samples < 0 or not 0 <= self.speck_fraction < 1:
            raise InputError("count_samples must be >= 1, check_samples >= 0 and 0 <= speck_fraction < 1")

    def w_singular_depth(self) -> int:
        return max(self.depth, self.depth + 2 if self.singular_depth is None else self.singular_depth)

    def q_depth(self, n: int) -> int:
        """The fine joint grid's depth for an n-DOF robot."""
        if self.joint_depth is not None:
            return self.joint_depth
        return max(1, min(self.depth + 3, 33 // n))

    def sc_depth(self) -> int:
        return self.depth if self.characteristic_depth is None else self.characteristic_depth

    def key(self) -> str:
        """A hash of every option: with the robot's fingerprint, the key of a cached analysis."""
        return hashlib.sha256(json.dumps(asdict(self), sort_keys=True).encode()).hexdigest()[:16]


PRESETS = {"fast": Options(depth=6), "default": Options(depth=7), "fine": Options(depth=8)}


def with_options(base: str | Options = "default", **changes) -> Options:
    """A preset (or options) with some fields changed: ``with_options("fast", seed=3)``."""
    if isinstance(base, str):
        if base not in PRESETS:
            raise InputError(f"unknown preset {base!r}: the presets are {sorted(PRESETS)}")
        base = PRESETS[base]
    return replace(base, **{k: v for k, v in changes.items() if v is not None})
