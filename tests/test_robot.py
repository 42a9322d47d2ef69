"""Robot files and their validation: each malformed declaration gets a clear message naming
the file and the problem, and the command line exits with code 2 without a traceback."""

import math
import subprocess
import sys
import textwrap

import pytest
import sympy as sp

from analyser import Robot, RobotError, list_robots, load_robot
from analyser.io.cli import main

HEADER = "import sympy as sp\nfrom analyser import Robot\nx, y, r1, r2 = sp.symbols('x y rho1 rho2')\n"


def robot_file(body: str) -> str:
    return HEADER + textwrap.dedent(body)


GOOD = """
def make(d=10.0):
    return Robot(name="two", pose=(x, y), joints=(r1, r2),
                 equations=(x**2 + y**2 - r1**2, (x - d)**2 + y**2 - r2**2),
                 joint_limits=((4, 12), (4, 12)), pose_box={x: (-12, 22), y: (-12, 12)})
"""


def _variant(old: str, new: str) -> str:
    assert old in GOOD
    return robot_file(GOOD.replace(old, new))


BAD_FILES = {
    "syntax error": (robot_file("def make(:\n    pass\n"), "syntax error at line"),
    "import raises": (robot_file("import not_a_module_anywhere\n"), "importing the file raised"),
    "no make": (robot_file("def build():\n    pass\n"), "defines no function make"),
    "make raises": (robot_file("def make():\n    raise ValueError('bad geometry')\n"),
                    "make() raised ValueError: bad geometry"),
    "make returns something else": (robot_file("def make():\n    return 42\n"), "returned int, not an analyser Robot"),
    "wrong number of joints": (_variant("joints=(r1, r2)", "joints=(r1,)"), "1 joints for 2 pose symbols"),
    "wrong number of equations": (_variant("equations=(x**2 + y**2 - r1**2, (x - d)**2 + y**2 - r2**2)",
                                           "equations=(x**2 + y**2 - r1**2,)"),
                                  "1 equations for 2 pose symbols"),
    "equations not a sequence": (_variant("equations=(x**2 + y**2 - r1**2, (x - d)**2 + y**2 - r2**2)",
                                          "equations=x**2 + y**2 - r1**2"),
                                 "equations must be a sequence of sympy expressions"),
    "duplicated symbol": (_variant("pose=(x, y), joints=(r1, r2)", "pose=(x, y), joints=(r1, x)"),
                          "symbol 'x' is declared twice"),
    "unknown symbol": (_variant("x**2 + y**2 - r1**2", "x**2 + y**2 - r1**2 + sp.Symbol('z')"),
                       "uses unknown symbols ['z']"),
    "limits out of order": (_variant("((4, 12), (4, 12))", "((12, 4), (4, 12))"), "out of order"),
    "limits not finite": (_variant("((4, 12), (4, 12))", "((4, float('nan')), (4, 12))"), "is not finite"),
    "periodic axis not a pose symbol": (_variant("pose_box=", "periodic={sp.Symbol('w'): 6.28}, pose_box="),
                                        "periodic axis w is neither a pose symbol nor a joint"),
    "periodic joint with stops": (_variant("pose_box=", "periodic={r1: 6.28}, pose_box="),
                                  "the limits of the periodic joint rho1 span 8, not its period 6.28"),
    "no limits for a joint with stops": (_variant("((4, 12), (4, 12))", "((4, 12), (None, None))"),
                                         "joint_limits[1] (rho2) has no limits, but rho2 is not in periodic"),
    "equation without joints": (_variant("x**2 + y**2 - r1**2", "x**2 + y**2 - 1"),
                                "does not involve the joints"),
    "unknown function": (_variant("x**2 + y**2 - r1**2", "x**2 + sp.Function('f')(y)**2 - r1**2"),
                         "equations[0] = -rho1**2 + x**2 + f(y)**2: analyser cannot compile f in f(y)"),
    "missing pose box": (_variant("pose_box={x: (-12, 22), y: (-12, 12)}", "pose_box={x: (-12, 22)}"),
                         "no bounds for the non-periodic axis y"),
}


def test_a_periodic_joint_may_give_its_limits_as_none_or_a_pair_of_none():
    x, y, t1, t2 = sp.symbols("x y theta1 theta2")
    eqs = (x**2 + y**2 - 4 * sp.cos(t1) ** 2 - 1, x - sp.sin(t2))
    made = [Robot(name="p", pose=(x, y), joints=(t1, t2), equations=eqs, joint_limits=limits,
                  pose_box={x: (-3, 3), y: (-3, 3)}, periodic={t1: 2 * math.pi, t2: 2 * math.pi}).joint_limits
            for limits in ((None, None), ((None, None), None))]
    assert made[0] == made[1] == ((-math.pi, math.pi),) * 2


def test_good_file_loads(tmp_path):
    path = tmp_path / "two.py"
    path.write_text(robot_file(GOOD))
    robot = load_robot(path, d=8.0)
    assert robot.n == 2 and robot.pose_bounds == ((-12, 22), (-12, 12))


@pytest.mark.parametrize("kind", sorted(BAD_FILES))
def test_bad_file_message(tmp_path, kind):
    text, message = BAD_FILES[kind]
    path = tmp_path / "bad_robot.py"
    path.write_text(text)
    with pytest.raises(RobotError) as info:
        load_robot(path)
    assert message in str(info.value)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("kind", ["syntax error", "wrong number of joints", "limits out of order",
                                  "make raises", "equation without joints"])
def test_bad_file_from_the_command_line(tmp_path, kind):
    text, message = BAD_FILES[kind]
    path = tmp_path / "bad_robot.py"
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "analyser", "dkm", str(path), "--q", "5", "5"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and str(path) in lines[0]


def test_unknown_robot_name_and_missing_file(capsys):
    assert main(["dkm", "no_such_robot", "--q", "1", "2"]) == 2
    assert "unknown robot 'no_such_robot'" in capsys.readouterr().err
    assert main(["dkm", "missing/robot.py", "--q", "1", "2"]) == 2
    assert "no such robot file" in capsys.readouterr().err


def test_make_argument_unknown(tmp_path):
    path = tmp_path / "two.py"
    path.write_text(robot_file(GOOD))
    with pytest.raises(RobotError, match="does not accept"):
        load_robot(path, width=3)


def test_robot_values_are_frozen_and_fingerprinted():
    a, b = load_robot("rpr3"), load_robot("rpr3")
    assert a.fingerprint() == b.fingerprint()
    assert load_robot("rpr3", b1b2=17.0).fingerprint() != a.fingerprint()
    with pytest.raises(AttributeError):
        a.name = "other"
    with pytest.raises(TypeError):
        a.pose_box[a.pose[0]] = (0, 1)


def test_shipped_robots():
    assert {"rpr2", "rpr3"} <= set(list_robots())
    rpr3 = load_robot("rpr3")
    assert rpr3.periods == (None, None, 2 * math.pi)
    assert rpr3.joint_limits == ((10.0, 32.0),) * 3


def test_direct_construction_names_the_robot():
    x, y = sp.symbols("x y")
    with pytest.raises(RobotError, match="robot 'r': 0 joints|joints must be a non-empty"):
        Robot(name="r", pose=(x, y), joints=(), equations=(x, y), joint_limits=(), pose_box={})
