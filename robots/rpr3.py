"""Planar 3-RPR parallel manipulator of Wenger and Chablat (1997), after Merlet (1990) and Innocenti (1992).

Source: P. Wenger, D. Chablat, "Uniqueness domains in the workspace of parallel
manipulators", section 2.1 and equations (1)-(3); kinematic equations from Gosselin,
Sefrioui and Richard (1992).

        A3 (0, d3)
         o
          \\ rho3           B3
           \\         _.-o
            \\    _.-'   |            The platform B1 B2 B3 is a rigid triangle;
             \\.-'       |            B3 lies on the counter-clockwise side of B1B2,
          B1 o-----------o B2        at the angle theta from B1B2 (law of cosines).
            /    l2  __/             Pose X = (x, y, phi): B1 = (x, y), phi the angle
    rho1   /     __/  rho2           of B1B2 with the base axis.
          /  __/                     Joints q = (rho1, rho2, rho3): the leg lengths,
         o--------------------o      prismatic and actuated; all revolute joints are
        A1 (0, 0)            A2 (c2, 0)   passive and unlimited.

The equations are written F_i = |A_i B_i|^2 - rho_i^2 (squared leg lengths), so that
A = dF/dX has det A > 0 in the aspect holding Table 1's solutions 2, 3 and 6 (the
paper's WA1).
"""

import math

import sympy as sp

from analyser import Robot


def make(c2: float = 15.91, c3: float = 0.0, d3: float = 10.0,
         b1b2: float = 17.04, b2b3: float = 16.54, b3b1: float = 20.84,
         rho_min: float = 10.0, rho_max: float = 32.0, mirrored: bool = False) -> Robot:
    """The 3-RPR with the paper's dimensions; ``mirrored=True`` puts B3 on the clockwise side."""
    x, y, phi = sp.symbols("x y phi", real=True)
    rho = sp.symbols("rho1 rho2 rho3", real=True)
    l2, l3 = b1b2, b3b1
    theta = math.acos((l2**2 + l3**2 - b2b3**2) / (2 * l2 * l3))
    if mirrored:
        theta = -theta
    b2 = (x + l2 * sp.cos(phi), y + l2 * sp.sin(phi))
    b3 = (x + l3 * sp.cos(phi + theta), y + l3 * sp.sin(phi + theta))
    legs = [x**2 + y**2,
            (b2[0] - c2)**2 + b2[1]**2,
            (b3[0] - c3)**2 + (b3[1] - d3)**2]
    return Robot(
        name="rpr3-mirrored" if mirrored else "rpr3",
        pose=(x, y, phi),
        joints=rho,
        equations=tuple(leg - r**2 for leg, r in zip(legs, rho)),
        joint_limits=((rho_min, rho_max),) * 3,
        pose_box={x: (-rho_max, rho_max), y: (-rho_max, rho_max)},
        periodic={phi: 2 * math.pi},
        ikm=tuple(sp.sqrt(leg) for leg in legs),
        description="planar 3-RPR of Wenger & Chablat (1997), joint limits 10..32",
        drawing={"base": [(0.0, 0.0), (c2, 0.0), (c3, d3)], "platform": [(x, y), b2, b3],
                 "legs": [(0, 0), (1, 1), (2, 2)], "platform_edges": [(0, 1), (1, 2), (2, 0)]},
    )
