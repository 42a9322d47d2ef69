"""The command line: robots, dkm as a table, as JSON and from a file; bad input exits with 2."""

import json

import numpy as np
import pytest

from analyser.io.cli import main


def test_robots_lists_the_shipped_robots(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "rpr3" in out and "3 DOF" in out and "rpr2" in out and "2 DOF" in out


def test_dkm_table(capsys, rpr3):
    assert main(["dkm", "rpr3", "--q", "14.98", "15.38", "12.0"]) == 0
    out = capsys.readouterr().out
    assert "6 real solutions" in out
    rows = [line.split() for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert [r[0] for r in rows] == ["1", "2", "3", "4", "5", "6"]
    assert [r[4] for r in rows] == ["-", "+", "+", "-", "-", "+"]
    np.testing.assert_allclose(float(rows[1][1]), -5.495, atol=0.02)


def test_dkm_json_and_q_file(tmp_path, capsys, rpr3):
    f = tmp_path / "q.txt"
    f.write_text("# rho1 rho2 rho3\n14.98 15.38 12.0\n\n30, 30, 30\n")
    assert main(["dkm", "rpr3", "--q-file", str(f), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [len(d["solutions"]) for d in data] == [6, 4]
    assert data[0]["q"] == [14.98, 15.38, 12.0]
    sol = data[0]["solutions"][1]
    assert set(sol) >= {"pose", "det_A", "residual"} and sol["det_A"] > 0 and sol["residual"] <= 1e-10


def test_dkm_with_a_geometry_parameter(capsys, rpr3_mirrored):
    assert main(["dkm", "rpr3", "--param", "mirrored=True", "--q", "14.98", "15.38", "12.0"]) == 0
    assert "2 real solutions" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["dkm", "rpr3", "--q", "1", "2"], "--q has 2 values, robot 'rpr3' has 3 joints"),
    (["dkm", "rpr3", "--q", "nan", "15", "12"], "NaN"),
    (["dkm", "rpr3", "--q-file", "/no/such/file"], "--q-file /no/such/file"),
    (["dkm", "rpr3", "--param", "mirrored", "--q", "1", "2", "3"], "--param takes NAME=VALUE"),
    (["dkm", "rpr3", "--param", "width=3", "--q", "1", "2", "3"], "does not accept"),
])
def test_dkm_bad_input(args, message, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_q_file_errors_name_the_line(tmp_path, capsys):
    f = tmp_path / "q.txt"
    f.write_text("14.98 15.38 12.0\n14.98 15.38\n")
    assert main(["dkm", "rpr3", "--q-file", str(f)]) == 2
    assert f"{f}:2: 2 values, the robot has 3 joints" in capsys.readouterr().err
    f.write_text("14.98 abc 12.0\n")
    assert main(["dkm", "rpr3", "--q-file", str(f)]) == 2
    assert f"{f}:1: not a list of numbers" in capsys.readouterr().err


def test_dkm_plot_draws_the_assembly_modes(tmp_path, capsys, rpr3):
    figure = tmp_path / "modes.png"
    assert main(["dkm", "rpr3", "--q", "14.98", "15.38", "12.0", "--plot", str(figure)]) == 0
    assert figure.stat().st_size > 20_000


def test_drawing_points_follow_the_pose():
    from analyser import load_robot
    from analyser.io.drawing import platform_points
    robot = load_robot("rpr3")
    X = np.array([[1.0, 2.0, 0.5]])
    p = platform_points(robot, X)[0]
    np.testing.assert_allclose(p[0], [1.0, 2.0])
    np.testing.assert_allclose(np.linalg.norm(p[1] - p[0]), 17.04)
    np.testing.assert_allclose(np.linalg.norm(p[2] - p[1]), 16.54)
    np.testing.assert_allclose(np.linalg.norm(p[0] - p[2]), 20.84)
    # the leg lengths of the drawing are the joint values
    base = np.array(robot.drawing["base"])
    from analyser import compile_robot
    np.testing.assert_allclose(np.linalg.norm(p - base, axis=1), compile_robot(robot).g(X[0]), rtol=1e-12)


def test_robot_without_drawing_points(tmp_path, capsys):
    f = tmp_path / "plain.py"
    f.write_text("import sympy as sp\nfrom analyser import Robot\n"
                 "def make():\n    u, v, a, b = sp.symbols('u v a b')\n"
                 "    return Robot(name='plain', pose=(u, v), joints=(a, b),\n"
                 "                 equations=(u**2 + v**2 - a**2, (u - 8)**2 + v**2 - b**2),\n"
                 "                 joint_limits=((3, 10), (3, 10)), pose_box={u: (-10, 18), v: (-10, 10)})\n")
    assert main(["dkm", str(f), "--q", "6", "5", "--plot", str(tmp_path / "x.png")]) == 2
    assert "declares no drawing points" in capsys.readouterr().err


def test_bad_drawing_declaration():
    import sympy as sp
    from analyser import Robot, RobotError
    x, y, a, b = sp.symbols("x y a b")
    args = dict(name="r", pose=(x, y), joints=(a, b), equations=(x**2 + y**2 - a**2, (x - 8)**2 + y**2 - b**2),
                joint_limits=((3, 10), (3, 10)), pose_box={x: (-10, 18), y: (-10, 10)})
    with pytest.raises(RobotError, match="does not exist"):
        Robot(**args, drawing={"base": [(0, 0)], "platform": [(x, y)], "legs": [(0, 3)]})
    with pytest.raises(RobotError, match="not pose symbols"):
        Robot(**args, drawing={"base": [(0, 0)], "platform": [(x, a)], "legs": [(0, 0)]})
    with pytest.raises(RobotError, match="all be 2-D or all 3-D"):
        Robot(**args, drawing={"base": [(0, 0, 0)], "platform": [(x, y)]})
