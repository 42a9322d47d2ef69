"""Clavel's Delta, its translational part: three revolute actuated arms, parallelogram forearms.

Source: R. Clavel, "DELTA, a fast robot with parallel geometry", 18th International Symposium on
Industrial Robots, Lausanne, 1988, pp. 91-100; the kinematics as in J.-P. Merlet, "Parallel
Robots", 2nd ed., Springer, 2006 (section 3.5, translational robots) and R. L. Williams II, "The
Delta parallel robot: kinematics solutions" (Ohio University, 2016). The dimensions below are
chosen here, not taken from those works.

      side view of leg i (its vertical plane)       Base: the actuated joints A_i = R e_i,
                                                    e_i = (cos t_i, sin t_i, 0), t_i = 120 i
     O ------------------ A_i ----- base, z = 0     degrees (i = 0, 1, 2), each with its axis
                           \\  theta_i               horizontal and perpendicular to e_i.
                         L1 \\                       Arm: the elbow E_i = A_i + L1 (cos theta_i e_i
                             o E_i                  - sin theta_i e_z): theta_i = 0 points the arm
                            /                       straight out, theta_i > 0 turns it down.
                       L2  /  (a parallelogram:     Forearm: a parallelogram of length L2 from
                          /    the platform keeps   E_i to the platform point P_i = X + r e_i,
     X +--------------- o P_i  its orientation)     whose universal joints keep the platform
       platform (radius r)                          parallel to the base: it translates only.

Pose X = (x, y, z): the platform's centre. Joints theta_i: the arms' angles, revolute and actuated,
without stops (periodic, 2 pi). Leg i closes where |P_i - E_i| = L2: F_i = |P_i - E_i|^2 - L2^2,
with P_i - E_i = X - C_i(theta_i), C_i = (R - r + L1 cos theta_i) e_i - L1 sin theta_i e_z. The
direct kinematics is the intersection of three spheres of radius L2 about the C_i (subtracting
two pairs of them gives a line): at most two solutions, mirror images in the plane of the three
centres. A = dF/dX has the rows 2 (X - C_i): det A = 8 det[P_i - E_i] vanishes where the three
forearms are parallel to one plane (a type-2 singularity; the two assembly modes meet, e.g. at
theta = 0 with these defaults, where the forearms lie flat: R - r + L1 = L2).

The IKM, leg by leg: with u, w, h the coordinates of X + r e_i - A_i along e_i, along e_z x e_i
and along e_z, F_i = a cos theta_i + b sin theta_i + c with a = -2 L1 u, b = 2 L1 h and
c = u^2 + w^2 + h^2 + L1^2 - L2^2, so theta_i = atan2(-c b - s a D, -c a + s b D) (a^2 + b^2 > 0)
with D = sqrt(a^2 + b^2 - c^2) and s = -1 (branch 0) or +1 (branch 1): the two elbows, mirror
images across the line from A_i to the centre of the forearm's sphere in the leg's plane. Leg i
reaches X where D is real: the distance from X + r e_i to the arm's circle (radius L1 about A_i
in the leg's plane) spans L2, so W is the intersection of three such solids, the same for the
eight working modes (no stops); where D = 0 the two elbows meet (arm and forearm in one line
seen in the leg's plane: a type-1 singularity on W's boundary). For the usual assembly (the
platform below the base, the elbows out: theta_i in (0, pi / 2)) the working mode is branch 0 in
every leg, mode 0.

Defaults: base radius R = 10, platform radius r = 4, arms L1 = 8, forearms L2 = 14 (any unit of
length; a choice made here). The pose box is |x|, |y| <= R - r + L1 + L2 and |z| <= L1 + L2,
which holds W clear of its faces: the platform may pass above the base, the arms having no stops.
"""

import math

import sympy as sp

from analyser import Robot


def make(R: float = 10.0, r: float = 4.0, L1: float = 8.0, L2: float = 14.0) -> Robot:
    """The Delta with base radius ``R``, platform radius ``r``, arms ``L1`` and forearms ``L2``."""
    if not (R > 0 and r >= 0 and L1 > 0 and L2 > 0):
        raise ValueError(f"delta: need R, L1, L2 > 0 and r >= 0, got R={R}, r={r}, L1={L1}, L2={L2}")
    if R == r:
        raise ValueError("delta: R = r puts the three arms' circles about one axis: take R != r")
    x, y, z = sp.symbols("x y z", real=True)
    th = sp.symbols("theta1 theta2 theta3", real=True)
    equations, branches, base, platform = [], [], [], []
    for i, t in enumerate(th):
        angle = 2 * sp.pi * i / 3
        e = (sp.cos(angle), sp.sin(angle))
        A = (R * e[0], R * e[1], 0)
        E = (A[0] + L1 * sp.cos(t) * e[0], A[1] + L1 * sp.cos(t) * e[1], -L1 * sp.sin(t))
        P = (x + r * e[0], y + r * e[1], z)
        equations.append(sum((p - q) ** 2 for p, q in zip(P, E)) - L2**2)
        u = (P[0] - A[0]) * e[0] + (P[1] - A[1]) * e[1]          # along e_i
        w = -(P[0] - A[0]) * e[1] + (P[1] - A[1]) * e[0]         # along e_z x e_i
        h = z
        a, b, c = -2 * L1 * u, 2 * L1 * h, u**2 + w**2 + h**2 + L1**2 - L2**2
        D = sp.sqrt(a**2 + b**2 - c**2)
        branches.append(tuple(sp.atan2(-c * b - s * a * D, -c * a + s * b * D) for s in (-1, 1)))
        base.append(tuple(float(v) for v in A))
        platform.append(P)
    reach = abs(R - r) + L1 + L2
    return Robot(
        name="delta",
        pose=(x, y, z),
        joints=th,
        equations=tuple(equations),
        joint_limits=(None,) * 3,
        pose_box={x: (-reach, reach), y: (-reach, reach), z: (-(L1 + L2), L1 + L2)},
        periodic={t: 2 * math.pi for t in th},
        ikm=tuple(branches),
        description="Clavel's Delta (translational part), revolute arms without stops: eight working modes",
        drawing={"base": base, "platform": platform, "legs": [(0, 0), (1, 1), (2, 2)],
                 "platform_edges": [(0, 1), (1, 2), (2, 0)]},
    )
