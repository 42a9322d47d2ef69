"""Declaring a new robot inline and analysing it: a planar 2-DOF robot with legs from
(0, 0) and (8, 2) to one point, with no explicit IKM (analyser solves F for it).

    python examples/new_robot.py
"""

import sympy as sp

from analyser import Robot, compile_robot, solve_dkm
from analyser import Options, analyse

u, v, a, b = sp.symbols("u v a b")
robot = Robot(name="legs2", pose=(u, v), joints=(a, b),
              equations=(u**2 + v**2 - a**2, (u - 8)**2 + (v - 2)**2 - b**2),
              joint_limits=((3, 10), (3, 10)), pose_box={u: (-10, 18), v: (-10, 12)},
              drawing={"base": [(0, 0), (8, 2)], "platform": [(u, v)], "legs": [(0, 0), (1, 0)]})
print(solve_dkm(compile_robot(robot), [6.0, 5.0]))
print(analyse(robot, Options(depth=8)).summary_text())
