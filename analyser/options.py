"""`Options`: what an analysis computes and how finely, with named presets.

Every random choice of an analysis is seeded from here: ``seed`` seeds the samples (the
DKM counts of the joint-space domains and the checks), ``dkm_seed`` the monodromy loops that
find the start solutions of the direct-kinematics homotopy.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, replace

from .model.errors import InputError
from .numerics.homotopy import DEFAULT_START_SEED

__all__ = ["Options", "PRESETS", "with_options"]


@dataclass(frozen=True)
class Options:
    """What an analysis computes, and how finely.

    depth : the workspace tree's depth (at most 2^depth cells per axis).
    joint_depth : the joint-space grid's depth (None: depth + 1, at most 2^24 cells).
    characteristic_levels : levels of refinement beyond depth around the characteristic surfaces.
    min_depth : levels subdivided before any classification.
    mean_value : add the centred interval form where the natural one does not decide.
    band_cells : the width, in joint cells, of the image enclosures that mark the band covering g(S).
    speck_fraction : components below this fraction of vol W are specks, not aspects.
    count_samples : joint vectors solved per joint-space domain to measure its DKM count.
    region_fraction : basic regions below this fraction of their aspect are slivers.
    check_samples : joint vectors drawn for the checks of Proposition 1 and Theorem 1.
    check_margin : their distance to the band around g(S), in joint cells.
    seed : seeds the samples (domain counts, checks).
    dkm_seed : seeds the monodromy loops of the DKM start system.
    """
    depth: int = 7
    joint_depth: int | None = None
    characteristic_levels: int = 1
    min_depth: int = 2
    mean_value: bool = True
    band_cells: float = 2.0
    speck_fraction: float = 1e-4
    count_samples: int = 3
    region_fraction: float = 1e-4
    check_samples: int = 2000
    check_margin: int = 1
    seed: int = 0
    dkm_seed: int = DEFAULT_START_SEED

    def __post_init__(self):
        if not isinstance(self.depth, int) or not 1 <= self.depth <= 12:
            raise InputError(f"depth must be an integer from 1 to 12, got {self.depth!r}")
        if self.joint_depth is not None and not 1 <= self.joint_depth <= 12:
            raise InputError(f"joint_depth must be from 1 to 12, got {self.joint_depth!r}")
        if self.band_cells <= 0 or self.count_samples < 1 or not 0 <= self.speck_fraction < 1:
            raise InputError("band_cells must be > 0, count_samples >= 1 and 0 <= speck_fraction < 1")

    def q_depth(self, n: int) -> int:
        """The joint grid's depth for an n-DOF robot."""
        if self.joint_depth is not None:
            return self.joint_depth
        return min(self.depth + 1, 24 // n)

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
