"""Planar two-legged 2-DOF robot: two prismatic legs from A1 = (0, 0) and A2 = (d, 0) to one point.

A textbook case with a closed-form direct kinematics: the point P = (x, y) lies on the
circles of radius rho1 about A1 and rho2 about A2, so its DKM has two mirror solutions
(y > 0 and y < 0), which meet on the base line y = 0, the type-2 singular set.

          P (x, y)
          o
   rho1  / \\  rho2       x = (rho1^2 - rho2^2 + d^2) / (2 d)
        /   \\            y = +- sqrt(rho1^2 - x^2)
       o-----o
      A1  d  A2
"""

import sympy as sp

from analyser import Robot


def make(d: float = 10.0, rho_min: float = 4.0, rho_max: float = 12.0) -> Robot:
    """The two-legged planar robot with base length ``d`` and joint limits ``rho_min..rho_max``."""
    x, y = sp.symbols("x y", real=True)
    rho = sp.symbols("rho1 rho2", real=True)
    legs = [x**2 + y**2, (x - d)**2 + y**2]
    return Robot(
        name="rpr2",
        pose=(x, y),
        joints=rho,
        equations=tuple(leg - r**2 for leg, r in zip(legs, rho)),
        joint_limits=((rho_min, rho_max),) * 2,
        pose_box={x: (-rho_max, d + rho_max), y: (-rho_max, rho_max)},
        ikm=tuple(sp.sqrt(leg) for leg in legs),
        description="planar 2-DOF robot with two legs to one point, base length d",
        drawing={"base": [(0.0, 0.0), (d, 0.0)], "platform": [(x, y)], "legs": [(0, 0), (1, 0)]},
    )
