"""Working modes (Chablat and Wenger 1998) and IKMs real on part of the pose box, on the 2-PRR.

The references are closed forms written here: leg i of the 2-PRR reaches P = (x, y) where
its radicand is >= 0, with the slider at x -+ sqrt(l1^2 - y^2) (leg 1) and y -+ sqrt(l2^2 - x^2)
(leg 2); a pose is in the workspace of a mode when its two branches are real and within the
strokes. Its volume is estimated by Monte Carlo; the DKM of a joint vector is two circles.
"""

import dataclasses

import numpy as np
import pytest

from analyser import Options, RobotError, analyse_modes, compile_robot, load_robot, solve_dkm
from analyser.io.cli import main

L1 = L2 = 10.0
LO, HI = -15.0, 15.0


def closed_form_ikm(X: np.ndarray, mode) -> np.ndarray:
    """(N, 2) the sliders' positions of mode (b1, b2) at poses X, NaN where a leg cannot reach."""
    x, y = X[:, 0], X[:, 1]
    with np.errstate(invalid="ignore"):
        r1, r2 = np.sqrt(L1**2 - y**2), np.sqrt(L2**2 - x**2)
    s1, s2 = (-1, 1)[mode[0]], (-1, 1)[mode[1]]
    return np.stack([x + s1 * r1, y + s2 * r2], axis=1)


def monte_carlo_volume(mode, samples=400_000, seed=1) -> tuple[float, float]:
    """vol W of ``mode`` and its standard error, from poses uniform in the box."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([-1.1 * L2, -1.1 * L1]), np.array([1.1 * L2, 1.1 * L1])
    X = lo + rng.random((samples, 2)) * (hi - lo)
    q = closed_form_ikm(X, mode)
    inside = np.all((q >= LO) & (q <= HI), axis=1)   # NaN compares False: unreachable is outside
    box = float(np.prod(hi - lo))
    p = inside.mean()
    return box * p, box * np.sqrt(p * (1 - p) / samples)


def test_a_robot_with_branches_has_one_mode_per_choice_of_branch():
    robot = load_robot("prr2")
    assert robot.modes == ((0, 0), (0, 1), (1, 0), (1, 1))
    assert robot.in_mode(2).mode_ikm[0] == robot.branches[0][1]
    assert robot.in_mode(1).fingerprint() != robot.fingerprint()
    assert "mode 3" in repr(robot.in_mode(3))
    with pytest.raises(RobotError, match="not one of its 4 working modes"):
        robot.in_mode(4)
    rpr3 = load_robot("rpr3")
    assert rpr3.modes == ((0, 0, 0),) and rpr3.mode_ikm == rpr3.ikm and rpr3.mode_name == ""
    # a branch copied twice (a user's slip) would make two working modes one: refused by name
    b = robot.branches
    with pytest.raises(RobotError, match=r"ikm\[1\]'s branches 1 and 2 are the same expression"):
        dataclasses.replace(robot, ikm=(b[0], (b[1][0], b[1][0])))
    x = robot.pose[0]
    with pytest.raises(RobotError, match=r"ikm\[0\]'s branches 1 and 2 are the same expression"):   # as written apart
        dataclasses.replace(robot, ikm=((b[0][0] + (x + 1) ** 2, b[0][0] + x**2 + 2 * x + 1), b[1]))


def test_dkm_solutions_are_attributed_to_the_modes_that_reproduce_the_joints():
    robot = load_robot("prr2")
    kin = compile_robot(robot)
    rng = np.random.default_rng(3)
    q = rng.uniform(LO, HI, size=(300, 2))
    batch = solve_dkm(kin, q)
    # the closed form: circles about (rho1, 0) of radius l1 and (0, rho2) of radius l2 meet
    d = np.hypot(q[:, 0], q[:, 1])
    expected = np.where(d < L1 + L2, 2, 0)   # |l1 - l2| = 0 <= d always
    assert np.array_equal(batch.counts, expected)
    modes = kin.modes_of(q[batch.owner], batch.poses)
    assert modes.any(axis=1).all()          # every solution of F lies in some working mode
    for m, mode in enumerate(robot.modes):
        Xm, qm = batch.poses[modes[:, m]], q[batch.owner][modes[:, m]]
        assert np.max(np.abs(closed_form_ikm(Xm, mode) - qm), initial=0.0) < 1e-9
        others = ~modes[:, m]
        g = closed_form_ikm(batch.poses[others], mode)
        assert np.all(~(np.abs(g - q[batch.owner][others]) < 1e-6).all(axis=1))


@pytest.fixture(scope="module")
def analyses():
    return analyse_modes(load_robot("prr2"), Options(depth=6), progress=False)


def test_each_mode_is_analysed_without_nan_and_its_workspace_matches_monte_carlo(analyses):
    for a in analyses:
        mc, se = monte_carlo_volume(a.robot.modes[a.robot.mode])
        v = a.workspace.volume()
        lo, hi = a.workspace.volume_bounds()
        assert lo - 4 * se <= mc <= hi + 4 * se
        assert abs(v - mc) <= 0.02 * mc, (a.robot.mode, v, mc)
        assert a.problems() == [], a.problems()


def test_the_edge_of_a_legs_reach_bounds_w(analyses):
    """Poses just beyond a leg's reach (|y| > l1) are outside W, found by the interval test."""
    from analyser.sets.workspace import OUTSIDE
    a = analyses[0]
    ws = a.workspace
    centres = ws.tree.centres(np.arange(len(ws.tree)))
    beyond = np.abs(centres[:, 1]) > L1 * 1.02
    assert beyond.any() and np.all(ws.cls[beyond] == OUTSIDE)
    assert not np.isnan(a.joint_space.reachable_volume())


def test_domain_counts_in_one_mode_count_only_that_modes_solutions(analyses):
    """A 2-PRR has two DKM solutions over most of its joint box; in one working mode, a joint
    vector's solutions are those that mode's branches reproduce, as the DKM measures them."""
    for a in analyses:
        counts = sorted({d.solutions for d in a.domains.joint_domains})
        assert max(counts) <= 2
        assert a.checks["count_mismatch"] == 0


def closed_form_counts(q: np.ndarray, mode) -> np.ndarray:
    """(N,) the number of DKM solutions of joint vectors q (N, 2) in ``mode``: the points where
    the circles about (rho1, 0) and (0, rho2) meet, each in the mode of its sides of the sliders
    as `closed_form_ikm` gives them (rho1 = x + s1 sqrt(.): rho1 - x has the sign of s1)."""
    c1 = np.stack([q[:, 0], np.zeros(len(q))], axis=1)
    c2 = np.stack([np.zeros(len(q)), q[:, 1]], axis=1)
    d = np.linalg.norm(c2 - c1, axis=1)
    a = (L1**2 - L2**2 + d**2) / (2 * d)
    with np.errstate(invalid="ignore"):
        h = np.sqrt(L1**2 - a**2)                       # NaN where the circles do not meet
    u = (c2 - c1) / d[:, None]
    s1, s2 = (-1, 1)[mode[0]], (-1, 1)[mode[1]]
    count = np.zeros(len(q), dtype=np.int64)
    for side in (-1, 1):
        P = c1 + a[:, None] * u + side * h[:, None] * np.stack([-u[:, 1], u[:, 0]], axis=1)
        count += (np.sign(q[:, 0] - P[:, 0]) == s1) & (np.sign(q[:, 1] - P[:, 1]) == s2)
    return count


def test_each_modes_domains_hold_the_closed_form_counts_on_a_grid(analyses):
    """Every node of a 256^2 grid of the joint box that lies in a joint-space domain of a mode
    has that domain's count of solutions in that mode by the closed form (`closed_form_counts`),
    and every domain holds nodes: a domain whose count was measured wrong, or a band with a gap
    through which a domain leaks across g(S) or an edge of the legs' reach, fails here."""
    axis = LO + (np.arange(256) + 0.5) / 256 * (HI - LO)
    q = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
    for a in analyses:
        expected = closed_form_counts(q, a.robot.modes[a.robot.mode])
        assert set(np.unique(expected)) >= {0, 1}
        where = a.joint_space.locate(q)
        count_of = {j.id: j.solutions for j in a.domains.joint_domains}
        in_domain = np.isin(where, list(count_of))
        assert in_domain.mean() > 0.9 and set(where[in_domain]) == set(count_of)
        found = np.array([count_of.get(int(d), -1) for d in where])
        wrong = in_domain & (found != expected)
        assert not wrong.any(), (a.robot.mode, q[wrong][:5], found[wrong][:5], expected[wrong][:5])


def test_analyse_runs_every_mode_side_by_side(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["analyse", "prr2", "--preset", "fast", "--out", str(out), "--no-figures"])
    text = capsys.readouterr().out
    assert code == 0
    for m in range(4):
        assert (out / f"mode_{m}" / "summary.json").exists()
    assert "mode 3 (branches 2 2)" in (out / "modes.txt").read_text()
    assert "=== working mode 0" in text
    assert ": 1 solution (" in text and "1 solutions" not in text and "1 basic regions" not in text
    assert main(["analyse", "prr2", "--preset", "fast", "--mode", "7", "--out", str(out)]) == 2


def test_dkm_lists_the_working_modes_of_each_solution(capsys):
    assert main(["dkm", "prr2", "--q", "1", "2"]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert "working modes" in out and len(rows) == 2
    for row in rows:
        X = np.array([[float(row[1]), float(row[2])]])
        mode = load_robot("prr2").modes[int(row[-1])]
        assert np.allclose(closed_form_ikm(X, mode), [[1.0, 2.0]], rtol=0, atol=2e-5)   # 6 decimals printed
