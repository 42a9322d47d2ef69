"""A planar 3-RPR whose platform is its base scaled by k = 1/2, the same way round: singular on
the whole plane phi = pi.

Base A1 = (0, 0), A2 = (20, 0), A3 = (6, 14); platform B_i = X + k R(phi) A_i, X = (x, y) = B1.
At phi = pi, B_i = X - k A_i, so B_i - A_i = X - (1 + k) A_i: every leg's line passes through
X / (1 + k), the three meet, and det A = 0 for every (x, y). That plane lies on the seam of
phi's window [-pi, pi] (tests/test_workspace.py). Legs 8..25.
"""

import math

import sympy as sp

from analyser import Robot


def make(k: float = 0.5, rho_min: float = 8.0, rho_max: float = 25.0) -> Robot:
    x, y, phi = sp.symbols("x y phi", real=True)
    rho = sp.symbols("rho1 rho2 rho3", real=True)
    c, s = sp.cos(phi), sp.sin(phi)
    base = [(0.0, 0.0), (20.0, 0.0), (6.0, 14.0)]
    platform = [(x + k * (ax * c - ay * s), y + k * (ax * s + ay * c)) for ax, ay in base]
    legs = [(bx - ax)**2 + (by - ay)**2 for (bx, by), (ax, ay) in zip(platform, base)]
    return Robot(
        name="rpr3_similar",
        pose=(x, y, phi),
        joints=rho,
        equations=tuple(leg - r**2 for leg, r in zip(legs, rho)),
        joint_limits=((rho_min, rho_max),) * 3,
        pose_box={x: (-rho_max - 1, rho_max + 1), y: (-rho_max - 1, rho_max + 1)},
        periodic={phi: 2 * math.pi},
        ikm=tuple(sp.sqrt(leg) for leg in legs),
        description="3-RPR with the platform its base scaled by 1/2: singular on the plane phi = pi",
    )
