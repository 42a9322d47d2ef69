"""The paper's 3-RPR with its leg equations unsquared: F_i = |A_i B_i| - rho_i (a test robot).

The same manipulator as robots/rpr3.py, whose equations are |A_i B_i|^2 - rho_i^2: the
direct kinematics must give the same solutions whatever the form (and the units) of F.
"""

from dataclasses import replace

from analyser.robots import rpr3


def make(**geometry):
    """rpr3.make(**geometry) with each equation written as the leg length minus rho_i."""
    base = rpr3.make(**geometry)
    return replace(base, name=base.name + "-unsquared",
                   equations=tuple(g - r for g, r in zip(base.ikm, base.joints)))
