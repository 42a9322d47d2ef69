"""The IKM solved from F when a robot file gives none (`analyser.model.ikm.solved_ikm`): every
branch within the joint limits, so every working mode, and never a silent choice of one.

The references are the library's own robot files, whose IKMs were written by hand (each branch
checked there against its own closed form), and a biglide written here without an IKM, whose
workspace per working mode is an integral computed here with scipy.
"""

import textwrap

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

from analyser import Options, Robot, RobotError, analyse, compile_robot, load_robot, solve_dkm
from analyser.model.ikm import leg_branches


def _without_ikm(robot: Robot) -> Robot:
    fields = {f: getattr(robot, f) for f in robot.__dataclass_fields__}
    return Robot(**{**fields, "ikm": None, "mode": 0, "pose_box": dict(robot.pose_box),
                    "periodic": dict(robot.periodic)})


def _values(branch, pose, X):
    f = sp.lambdify(pose, branch, "numpy")
    with np.errstate(all="ignore"):
        return np.asarray(f(*X.T), dtype=float) * np.ones(len(X))


@pytest.mark.parametrize("name", ["rpr3", "rpr2", "prr2", "prr3", "fivebar", "rrr3", "upu3", "rps3", "delta"])
def test_the_solved_branches_are_the_library_files_own(name):
    """Per joint, the solved branches are the declared ones (the same functions where real, modulo
    a periodic joint's period, in any order): as many working modes."""
    robot = load_robot(name)
    solved = _without_ikm(robot)
    assert len(solved.modes) == len(robot.modes)
    rng = np.random.default_rng(5)
    lo, hi = np.array(robot.pose_bounds).T
    X = rng.uniform(lo, hi, size=(2000, robot.n))
    for k, (mine, theirs) in enumerate(zip(solved.branches, robot.branches)):
        assert len(mine) == len(theirs)
        period = robot.joint_periods[k]
        for theirs_b in theirs:
            want = _values(theirs_b, robot.pose, X)
            real = np.isfinite(want)
            assert real.sum() > 100
            gaps = []
            for mine_b in mine:
                got = _values(mine_b, robot.pose, X)[real]
                d = got - want[real]
                if period is not None:
                    d = (d + period / 2) % period - period / 2
                gaps.append(np.nanmax(np.abs(d)) if np.isfinite(got).all() else np.inf)
            assert min(gaps) < 1e-9, (k, gaps)


def test_closed_forms_of_a_slider_and_of_a_revolute_joint():
    x, y, q = sp.symbols("x y q", real=True)
    assert leg_branches(2 * q - x, q) == [x / 2]
    roots = leg_branches((x - q)**2 + y**2 - 4, q)
    assert {sp.simplify(r - x) for r in roots} == {-sp.sqrt(4 - y**2), sp.sqrt(4 - y**2)}
    # a revolute leg: (x - 3 cos q)^2 + (y - 3 sin q)^2 = 4 at (x, y) = (2, 2): both branches solve it
    for branch in leg_branches((x - 3 * sp.cos(q))**2 + (y - 3 * sp.sin(q))**2 - 4, q):
        v = float(branch.subs({x: 2.0, y: 2.0}))
        assert abs((2 - 3 * np.cos(v))**2 + (2 - 3 * np.sin(v))**2 - 4) < 1e-12
    assert leg_branches(q**3 - x, q) is None            # not of a closed form here: no IKM
    assert leg_branches(sp.cos(q) * q - x, q) is None


def test_an_angle_with_stops_is_solved_within_one_turn_about_its_limits():
    """The five-bar's actuated angles given stops instead of a period: each solved branch is a
    declared one modulo 2 pi, taken within the turn centred on the limits (no jump inside them);
    limits wider than a turn leave g unknown (one angle, two joint values), said when needed."""
    fivebar = load_robot("fivebar")
    fields = {f: getattr(fivebar, f) for f in fivebar.__dataclass_fields__}
    limits = ((2.0, 2.0 + 5.5), (-2.5, 2.5))     # the first across pi, where atan2 jumps
    robot = Robot(**{**fields, "ikm": None, "mode": 0, "pose_box": dict(fivebar.pose_box), "periodic": {},
                     "joint_limits": limits})
    assert len(robot.modes) == 4
    rng = np.random.default_rng(6)
    lo, hi = np.array(robot.pose_bounds).T
    X = rng.uniform(lo, hi, size=(3000, 2))
    for k, (mine, theirs) in enumerate(zip(robot.branches, fivebar.branches)):
        middle = sum(limits[k]) / 2
        for theirs_b in theirs:
            want = _values(theirs_b, robot.pose, X)
            real = np.isfinite(want)
            gaps = []
            for mine_b in mine:
                got = _values(mine_b, robot.pose, X)[real]
                assert np.all(np.abs(got - middle) <= np.pi + 1e-12)
                gaps.append(np.max(np.abs((got - want[real] + np.pi) % (2 * np.pi) - np.pi)))
            assert min(gaps) < 1e-9
    wide = Robot(**{**fields, "ikm": None, "mode": 0, "pose_box": dict(fivebar.pose_box), "periodic": {},
                    "joint_limits": ((-4.0, 4.0), (-2.5, 2.5))})
    assert wide.ikm is None
    with pytest.raises(RobotError, match="needs the IKM g"):
        analyse(wide, Options(depth=3), progress=False)


def test_a_five_bar_without_ikm_analyses_as_with_its_own():
    """The five-bar's revolute legs solved from F as one atan2 over a square root (the form its
    file writes: g's domain edges are square roots' radicands): its mode 0 analysed at depth 4
    has the W where both legs reach (the lens of two discs of radius l1 + l2 about the base
    joints, less the two discs of radius l2 - l1 about them, inside it), two aspects, and domains of 1 and 2 solutions, no problem. (Written with an acos, g
    had edges with an unbounded Jacobian: the band covered the whole joint box, no domain.)"""
    fivebar = load_robot("fivebar")
    robot = _without_ikm(fivebar)
    assert all("acos" not in str(b) for leg in robot.branches for b in leg)
    a = analyse(robot.in_mode(0), Options(depth=4, check_samples=300), progress=False)
    R, r, d = 22.0, 2.0, 8.0     # the file's l1 + l2, l2 - l1 and base length
    area = 2 * R**2 * np.arccos(d / (2 * R)) - d / 2 * np.sqrt(4 * R**2 - d**2) - 2 * np.pi * r**2
    lo, hi = a.workspace.volume_bounds()
    assert lo <= area <= hi and abs(a.workspace.volume() - area) < 0.01 * area
    assert len(a.aspects.aspects) == 2 and a.problems() == [], a.problems()
    by_count = {}
    for dom in a.domains.joint_domains:
        by_count[dom.solutions] = by_count.get(dom.solutions, 0.0) + dom.volume
    assert by_count.get(1, 0) > 5 and by_count.get(2, 0) > 0, by_count


BIGLIDE = textwrap.dedent('''
    import sympy as sp
    from analyser import Robot

    def make(d=5.0, l=8.0, stroke=12.0):
        """Two parallel vertical guides at x = -d and x = d, sliders at heights r1 and r2, legs of
        length l to the point P = (x, y); no IKM given."""
        x, y = sp.symbols("x y", real=True)
        r1, r2 = sp.symbols("r1 r2", real=True)
        return Robot(name="biglide", pose=(x, y), joints=(r1, r2),
                     equations=((x + d)**2 + (y - r1)**2 - l**2, (x - d)**2 + (y - r2)**2 - l**2),
                     joint_limits=((-stroke, stroke),) * 2,
                     pose_box={x: (-l + d, l - d), y: (-stroke - l, stroke + l)})
''')


def biglide_volume(below1: bool, below2: bool, d=5.0, l=8.0, stroke=12.0) -> float:
    """vol W of the biglide's mode whose slider i is below P (below_i) or above it: at abscissa x,
    y - s_i(x) (below) or y + s_i(x) (above) within the stroke, s_i = sqrt(l^2 - (x -+ d)^2)."""
    s = [lambda x: np.sqrt(l**2 - (x + d)**2), lambda x: np.sqrt(l**2 - (x - d)**2)]

    def length(x):
        shift = [(-1 if below else 1) * si(x) for below, si in zip((below1, below2), s)]   # y = r - shift
        return max(0.0, 2 * stroke - (max(shift) - min(shift)))
    return quad(length, d - l, l - d, points=[0.0])[0]


def _below(robot, mode) -> list[bool]:
    """Whether each leg's branch in ``mode`` puts its slider below P (y - s_i: negative at P = 0)."""
    return [float(robot.branches[i][b].subs({robot.pose[0]: 0.0, robot.pose[1]: 0.0})) < 0
            for i, b in enumerate(mode)]


def test_a_robot_file_without_ikm_gets_every_working_mode(tmp_path):
    path = tmp_path / "biglide.py"
    path.write_text(BIGLIDE)
    robot = load_robot(path)
    assert len(robot.modes) == 4     # the + and - branch of each leg, all within the strokes
    assert sorted(map(tuple, (_below(robot, m) for m in robot.modes))) == \
        [(False, False), (False, True), (True, False), (True, True)]
    # the DKM's solutions are attributed to the modes whose solved IKM reproduces q
    kin = compile_robot(robot)
    q = np.random.default_rng(2).uniform(-12, 12, size=(200, 2))
    batch = solve_dkm(kin, q)
    modes = kin.modes_of(q[batch.owner], batch.poses)
    assert len(batch.poses) > 100 and (modes.sum(axis=1) == 1).all()   # one mode each (off the edges)
    for m in range(len(robot.modes)):
        X = batch.poses[modes[:, m]]
        s = np.sqrt(64 - (X[:, 0] + 5)**2), np.sqrt(64 - (X[:, 0] - 5)**2)
        sign = [-1 if b else 1 for b in _below(robot, robot.modes[m])]
        g = np.stack([X[:, 1] + sign[0] * s[0], X[:, 1] + sign[1] * s[1]], axis=1)
        assert np.abs(g - q[batch.owner][modes[:, m]]).max(initial=0.0) < 1e-9
    # a mode with both sliders below P (no type-2 singularity) and one with a slider on either
    # side (S: x = 0) analysed: W against the integral (the other two are their mirror images)
    o = Options(depth=5, check_samples=500)
    for k, mode in enumerate(robot.modes):
        if _below(robot, mode)[0] is False:
            continue
        a = analyse(robot.in_mode(k), o, progress=False)
        lo, hi = a.workspace.volume_bounds()
        want = biglide_volume(*_below(robot, mode))
        assert lo <= want <= hi and abs(a.workspace.volume() - want) < 0.02 * want, (k, lo, want, hi)
        assert a.problems() == [], a.problems()


def test_a_declared_angle_branch_a_turn_outside_its_stops_is_refused():
    """The five-bar's own branches (atan2 forms, within -pi..pi) with stops 2..7.5: at many poses
    a branch gives a value below 2 whose angle a turn up lies within the stops; the analysis would
    put those poses outside W, so the file is refused with a message that names the branch, a
    pose and the fix. Stops within -pi..pi load as they are."""
    fivebar = load_robot("fivebar")
    fields = {f: getattr(fivebar, f) for f in fivebar.__dataclass_fields__}
    common = {**fields, "mode": 0, "pose_box": dict(fivebar.pose_box), "periodic": {}}
    with pytest.raises(RobotError, match=r"ikm\[0\]\[0\] gives theta1 = .* outside its limits 2..7.5, where "
                                         r"the same angle, .*, lies within them"):
        Robot(**{**common, "joint_limits": ((2.0, 7.5), (-2.5, 2.5))})
    assert len(Robot(**{**common, "joint_limits": ((-2.5, 2.5), (-2.5, 2.5))}).modes) == 4
