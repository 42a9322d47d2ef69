"""Degenerate robots are refused at load (analyser/model/degenerate.py): an equation without pose
symbols, det A = det(dF/dX) or det B = det(dF/dq) vanishing identically; the CLI exits with 2."""

import textwrap
import time
from pathlib import Path

import pytest
import sympy as sp

from analyser import Robot, RobotError, load_robot
from analyser.io.cli import main
from analyser.model import degenerate
from analyser.model.degenerate import check_not_degenerate

TWO_DOF = textwrap.dedent('''
    import sympy as sp
    from analyser import Robot

    def make(ikm=True):
        x, y = sp.symbols("x y", real=True)
        r1, r2 = sp.symbols("rho1 rho2", real=True)
        legs = [{leg1}, {leg2}]
        return Robot(name="{name}", pose=(x, y), joints=(r1, r2),
                     equations=({eq1}, {eq2}),
                     joint_limits=((4, 12), (4, 12)), pose_box={{x: (-12, 22), y: (-12, 12)}},
                     ikm=tuple(sp.sqrt(l) for l in legs) if ikm else None)
''')


def _file(tmp_path, name, leg1="x**2 + y**2", leg2="(x - 10)**2 + y**2",
          eq1="legs[0] - r1**2", eq2="legs[1] - r2**2") -> Path:
    path = tmp_path / f"{name}.py"
    path.write_text(TWO_DOF.format(name=name, leg1=leg1, leg2=leg2, eq1=eq1, eq2=eq2))
    return path


@pytest.fixture(autouse=True)
def _fresh():
    degenerate._passed.clear()


@pytest.mark.parametrize("name, geometry", [("rpr2", {}), ("rpr3", {}), ("rpr3", {"mirrored": True}),
                                            (Path(__file__).parent / "robots" / "rpr3_unsquared.py", {})])
def test_good_robots_load(name, geometry):
    robot = load_robot(name, **geometry)
    check_not_degenerate(robot)


def test_a_good_robot_file_loads_with_and_without_ikm(tmp_path):
    path = _file(tmp_path, "good")
    assert load_robot(path).n == 2
    solved = load_robot(path, ikm=False)   # the IKM solved from F: the branch within the limits
    assert len(solved.modes) == 1
    assert all(sp.simplify(a - b) == 0 for a, b in zip(solved.ikm, load_robot(path).ikm))


def test_check_is_fast_for_rpr3():
    robot = load_robot("rpr3")
    best = float("inf")
    for _ in range(3):
        degenerate._passed.clear()
        t = time.perf_counter()
        check_not_degenerate(robot)
        best = min(best, time.perf_counter() - t)
    assert best < 0.3


@pytest.mark.parametrize("ikm", [True, False])
def test_equations_of_x_plus_y_only_are_refused(tmp_path, ikm):
    path = _file(tmp_path, "sum", leg1="(x + y)**2", leg2="(x + y - 10)**2")
    with pytest.raises(RobotError) as info:
        load_robot(path, ikm=ikm)
    message = str(info.value)
    assert str(path) in message
    assert "robot 'sum': det A = det(dF/dX) vanishes at every pose tried" in message
    assert "architecturally singular" in message and "rank at most 1 < 2" in message


def test_a_geometry_that_makes_the_robot_singular_is_refused():
    with pytest.raises(RobotError, match=r"robot 'rpr2': det A = det\(dF/dX\) vanishes"):
        load_robot("rpr2", d=0.0)   # both legs from the same base point


def test_a_pose_symbol_in_no_equation_is_named(tmp_path):
    path = tmp_path / "point3.py"
    path.write_text(textwrap.dedent('''
        import math
        import sympy as sp
        from analyser import Robot

        def make():
            x, y, phi = sp.symbols("x y phi", real=True)
            rho = sp.symbols("rho1 rho2 rho3", real=True)
            legs = [x**2 + y**2, (x - 15)**2 + y**2, x**2 + (y - 10)**2]
            return Robot(name="point3", pose=(x, y, phi), joints=rho,
                         equations=tuple(l - r**2 for l, r in zip(legs, rho)),
                         joint_limits=((10, 32),) * 3, pose_box={x: (-32, 32), y: (-32, 32)},
                         periodic={phi: 2 * math.pi})
    '''))
    with pytest.raises(RobotError, match=r"robot 'point3': det A .* the pose symbols \['phi'\] appear in no equation"):
        load_robot(path)


def test_an_equation_without_pose_symbols_is_refused(tmp_path):
    path = _file(tmp_path, "joints_only", eq2="r1 - r2")
    with pytest.raises(RobotError, match=r"robot 'joints_only': equations\[1\] = rho1 - rho2 involves no pose "
                                         r"symbol"):
        load_robot(path, ikm=False)


@pytest.mark.parametrize("ikm", [True, False])
def test_det_b_identically_zero_is_refused(tmp_path, ikm):
    path = _file(tmp_path, "joint_sum", eq1="legs[0] - (r1 + r2)**2", eq2="legs[1] - (r1 + r2)**2")
    with pytest.raises(RobotError) as info:
        load_robot(path, ikm=ikm)
    message = str(info.value)
    assert "robot 'joint_sum': det B = det(dF/dq) vanishes at every pose tried" in message
    assert "rank at most 1 < 2" in message


def test_per_leg_ikm_branches_use_the_first_branch():
    good = load_robot("rpr2")
    object.__setattr__(good, "ikm", tuple((g, -g) for g in good.ikm))
    check_not_degenerate(good)
    x, y = good.pose
    bad = Robot(name="sum", pose=(x, y), joints=good.joints,
                equations=tuple((x + y - c)**2 - r**2 for c, r in zip((0, 10), good.joints)),
                joint_limits=good.joint_limits, pose_box=good.pose_box)
    object.__setattr__(bad, "ikm", ((sp.Abs(x + y), -sp.Abs(x + y)), (sp.Abs(x + y - 10), -sp.Abs(x + y - 10))))
    with pytest.raises(RobotError, match="architecturally singular"):
        check_not_degenerate(bad)


def test_an_ikm_that_is_nowhere_real_falls_back_to_random_joints(tmp_path):
    good = _file(tmp_path, "unreachable", leg1="-1 - x**2 - y**2", leg2="-1 - y**2",
                 eq1="x**2 + y**2 - r1**2", eq2="(x - 10)**2 + y**2 - r2**2")
    assert load_robot(good).ikm is not None          # IKM NaN everywhere: random joints, A is regular
    bad = _file(tmp_path, "unreachable_sum", leg1="-1 - x**2", leg2="-1 - y**2",
                eq1="(x + y)**2 - r1**2", eq2="(x + y - 10)**2 - r2**2")
    with pytest.raises(RobotError, match="architecturally singular"):
        load_robot(bad)


def test_nothing_is_said_when_no_point_can_be_evaluated(tmp_path):
    path = _file(tmp_path, "nowhere", eq1="sp.sqrt(-1 - (x + y)**2) - r1", eq2="sp.sqrt(-2 - (x + y)**2) - r2")
    assert load_robot(path, ikm=False).name == "nowhere"


@pytest.mark.parametrize("command", [["analyse", "{path}", "--out", "{out}"], ["dkm", "{path}", "--q", "6", "7"]])
def test_cli_exits_with_2_on_a_degenerate_robot(tmp_path, capsys, command):
    path = _file(tmp_path, "sum", leg1="(x + y)**2", leg2="(x + y - 10)**2")
    out = tmp_path / "out"
    assert main([a.format(path=path, out=out) for a in command]) == 2
    captured = capsys.readouterr()
    assert "robot 'sum': det A = det(dF/dX) vanishes at every pose tried" in captured.err
    assert captured.err.startswith("analyser: error: ") and "Traceback" not in captured.err
    assert not out.exists()


def test_an_ikm_that_does_not_solve_the_equations_is_refused(tmp_path, capsys):
    """A leg's IKM copied onto the other (a user's slip): refused at load, naming a pose where the
    residual is not 0; the CLI exits with 2 (it had been analysed as "consistent", every domain
    with 0 solutions)."""
    path = _file(tmp_path, "wrongikm", leg2="x**2 + y**2", eq2="(x - 10)**2 + y**2 - r2**2")
    with pytest.raises(RobotError, match=r"robot 'wrongikm': the ikm does not solve the equations: at \d+ of \d+ "
                                         r"poses where it is real, e\.g\. at \(x=.*equations\[1\]"):
        load_robot(path)
    assert main(["dkm", str(path), "--q", "6", "7"]) == 2
    assert "the ikm does not solve the equations" in capsys.readouterr().err


def test_a_wrong_branch_of_one_leg_is_named_by_its_working_mode():
    """The five-bar's four modes, one branch of its second leg shifted by 0.1 rad: the modes that
    take it are refused, by name; the five-bar as shipped (every library robot, in every mode)
    loads."""
    for name in ("fivebar", "prr2", "prr3", "rrr3", "delta", "rps3", "upu3"):
        check_not_degenerate(load_robot(name))
    robot = load_robot("fivebar")
    (a1, b1), (a2, b2) = robot.branches
    object.__setattr__(robot, "ikm", ((a1, b1), (a2, b2 + 0.1)))
    degenerate._passed.clear()
    with pytest.raises(RobotError, match=r"the ikm does not solve the equations in working mode 1 \(branches 1 2\)"):
        check_not_degenerate(robot)


def test_an_equation_the_dkm_cannot_take_names_the_robot_and_the_term(tmp_path, capsys):
    """sinh(x) in an equation (the interval code takes it, the polynomial DKM does not): the message
    names the robot, the equation as written and the term (it had named none of them)."""
    path = _file(tmp_path, "sinhleg", eq1="legs[0] + 1e-15 * sp.sinh(x) - r1**2")   # (the ikm still solves it)
    assert main(["dkm", str(path), "--q", "6", "7"]) == 2
    err = capsys.readouterr().err
    assert "robot 'sinhleg': equations[0] = " in err and "is not polynomial" in err and "(it holds sinh(x))" in err


@pytest.mark.parametrize("eq1", ["(legs[0] - r1**2) / (legs[0] + 1)", "(legs[0] - r1**2) * (x**2 + 5)"])
def test_an_equation_written_as_a_product_or_quotient_keeps_its_ikm(tmp_path, eq1):
    """The IKM's residual is measured against the equation's magnitude (every sum as a sum of
    absolute values), not its top-level terms: one product or quotient had been its own scale, so
    any rounding read as 100 % and a right IKM was refused (found in review)."""
    assert load_robot(_file(tmp_path, "factored", eq1=eq1)).n == 2
