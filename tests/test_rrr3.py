"""The planar 3-RRR (robots/rrr3.py) against closed forms written here.

The references. Leg i of the 3-RRR (base joint A_i at radius R and 90 + 120 i degrees,
proximal link l1, distal link l2, platform joint B_i at radius r from the platform's centre
(x, y), at 90 + 120 i degrees turned by phi) closes where the triangle A_i E_i B_i does:
|l1 - l2| <= d_i = |A_i B_i| <= l1 + l2, with theta_i = atan2(B_i - A_i) +- alpha_i,
cos alpha_i = (d_i^2 + l1^2 - l2^2) / (2 l1 d_i) (law of cosines; + for the elbow
counter-clockwise from A_i B_i: branch 0). The actuators have no stops, so W is where the
three legs reach, the same set in each of the eight working modes; its volume is estimated by
Monte Carlo. The equations are |B_i - A_i - l1 (cos theta_i, sin theta_i)|^2 = l2^2.

The published fact: with the actuators locked the elbows are fixed and the platform hangs on
three bars of length l2, a 3-RPR with fixed legs, whose direct kinematics has at most six
real solutions (Gosselin, Sefrioui and Richard, 1992; Merlet, "Parallel Robots", 2006); the
real ones come in a number of the same parity as 6 away from singular joint vectors.

The analysis of a mode at the default preset, checked for consistency, is a slow test (about
4 min: `pytest -m slow tests/test_rrr3.py`).
"""

import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from analyser import Options, analyse, compile_robot, load_robot, solve_dkm
from analyser.sets.workspace import INSIDE_NEG, INSIDE_POS, build_workspace

R, RP, L1, L2 = 10.0, 5.0, 8.0, 7.0      # the defaults of robots/rrr3.py, given explicitly
ANGLES = np.radians([90.0, 210.0, 330.0])
BASE = R * np.column_stack([np.cos(ANGLES), np.sin(ANGLES)])
MODES = tuple((a, b, c) for a in (0, 1) for b in (0, 1) for c in (0, 1))   # branch of legs 1, 2, 3
TWO_PI = 2 * np.pi
DEPTH = 5                                 # the depth of the workspace trees and of the analysis below


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles to [-pi, pi)."""
    return (a + np.pi) % TWO_PI - np.pi


def platform(X: np.ndarray) -> np.ndarray:
    """(N, 3, 2) the platform joints B_i at poses X (N, 3)."""
    a = X[:, 2:3] + ANGLES[None, :]
    return X[:, None, :2] + RP * np.stack([np.cos(a), np.sin(a)], axis=2)


def closed_form_ikm(X: np.ndarray, mode) -> np.ndarray:
    """(N, 3) the actuated angles of ``mode`` at poses X, NaN where a leg cannot reach."""
    D = platform(X) - BASE[None]
    d = np.hypot(D[..., 0], D[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        alpha = np.arccos((d**2 + L1**2 - L2**2) / (2 * L1 * d))   # NaN outside [-1, 1]
    sign = np.where(np.array(mode) == 0, 1.0, -1.0)
    return wrap(np.arctan2(D[..., 1], D[..., 0]) + sign * alpha)


def closed_form_F(q: np.ndarray, X: np.ndarray) -> np.ndarray:
    """(N, 3) the leg equations |B_i - E_i|^2 - l2^2, E_i the elbow of theta_i."""
    E = BASE[None] + L1 * np.stack([np.cos(q), np.sin(q)], axis=2)
    return ((platform(X) - E) ** 2).sum(axis=2) - L2**2


def closed_form_det_A(q: np.ndarray, X: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """det dF/dX by central differences of the closed form."""
    cols = []
    for k in range(3):
        step = np.zeros(3)
        step[k] = h
        cols.append((closed_form_F(q, X + step) - closed_form_F(q, X - step)) / (2 * h))
    return np.linalg.det(np.stack(cols, axis=2))


def in_w(X: np.ndarray) -> np.ndarray:
    """Poses where the three legs reach (every mode's W: no joint stops)."""
    return np.isfinite(closed_form_ikm(X, MODES[0])).all(axis=1)


def monte_carlo_volume(samples: int = 1_000_000, seed: int = 1) -> tuple[float, float]:
    """vol W and its standard error, from poses uniform in a box that holds W (|centre| < 13)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([-13.0, -13.0, -np.pi]), np.array([13.0, 13.0, np.pi])
    X = lo + rng.random((samples, 3)) * (hi - lo)
    inside = in_w(X)
    assert not (inside & (np.hypot(X[:, 0], X[:, 1]) > 12.5)).any()   # the box holds W
    box = float(np.prod(hi - lo))
    p = inside.mean()
    return box * p, box * math.sqrt(p * (1 - p) / samples)


def random_poses_in_w(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    X = rng.uniform([-13, -13, -np.pi], [13, 13, np.pi], size=(40 * n, 3))
    return X[in_w(X)][:n]


@pytest.fixture(scope="module")
def robot():
    return load_robot("rrr3")


@pytest.fixture(scope="module")
def kin(robot):
    return compile_robot(robot)


_TREES: dict = {}


def workspace_tree(robot, mode: int, options: Options):
    """W of one working mode as `analyse` builds it in its first step (same depths and forms),
    built once per mode and options."""
    o = options
    key = (robot.fingerprint(), mode, o.key())
    if key not in _TREES:
        _TREES[key] = build_workspace(compile_robot(robot.in_mode(mode)), o.depth, o.min_depth, o.mean_value,
                                      singular_depth=o.w_singular_depth())
    return _TREES[key]


def test_the_robot_file_declares_eight_modes_whose_ikm_is_the_closed_form(robot):
    assert robot.modes == MODES
    assert len(robot.joints) == 3 and all(robot.periodic[j] == pytest.approx(TWO_PI) for j in robot.joints)
    X = random_poses_in_w(500, seed=5)
    for m, mode in enumerate(MODES):
        g = compile_robot(robot.in_mode(m)).g(X)
        assert np.abs(wrap(g - closed_form_ikm(X, mode))).max() < 1e-9, mode
    outside = np.array([[12.0, 0.0, 0.0], [0.0, -12.5, 1.0]])
    assert not in_w(outside).any() and np.isnan(compile_robot(robot).g(outside)).any(axis=1).all()


def test_dkm_contains_the_pose_satisfies_the_equations_and_attributes_the_modes(robot, kin):
    """For random poses X of W and a mode m, q = g_m(X) (closed form): solve_dkm(q) holds X,
    every solution satisfies the closed-form equations, at most 6 solutions (the published
    bound), and kin.modes_of names the modes whose closed-form branches reproduce q.

    The joints enter G(z; q) through cos(theta_i), sin(theta_i): the start system is certified
    over free (cos, sin) pairs (6 solutions there, 6 on the circle), in seconds; over the
    joints themselves the trace test's curve is not algebraic and cannot close (973 witnesses,
    then "a path of the pencil was lost", 400-560 s and no certificate before the lift)."""
    st = kin.start_system().start_system
    assert st.certified and st.root_count == st.lifted_root_count == 6, repr(st)
    X = random_poses_in_w(120, seed=7)
    for m in (0, 3, 6):
        mode = MODES[m]
        q = closed_form_ikm(X, mode)
        keep = np.abs(closed_form_det_A(q, X)) > 1e-3 * np.median(np.abs(closed_form_det_A(q, X)))
        Xk, qk = X[keep], q[keep]
        batch = solve_dkm(kin, qk)
        counts = np.asarray(batch.counts)
        assert counts.max() <= 6 and counts.min() >= 1, np.bincount(counts)
        owner, poses = np.asarray(batch.owner), np.asarray(batch.poses)
        d = poses[None, :, :] - Xk[:, None, :]
        d[..., 2] = wrap(d[..., 2])
        close = (np.abs(d).max(axis=2) < 1e-6) & (owner[None, :] == np.arange(len(Xk))[:, None])
        assert close.any(axis=1).all(), f"mode {mode}: {(~close.any(axis=1)).sum()} poses not found"
        # every solution satisfies the equations
        assert np.abs(closed_form_F(qk[owner], poses)).max() < 1e-9
        # the attribution to the working modes: the closed-form branches that reproduce q
        want = np.stack([np.abs(wrap(closed_form_ikm(poses, md) - qk[owner])).max(axis=1) < 1e-7
                         for md in MODES], axis=1)
        # a leg nearly stretched or folded has both branches within the tolerance: left out
        gap = np.abs(wrap(closed_form_ikm(poses, (0, 0, 0)) - closed_form_ikm(poses, (1, 1, 1)))).min(axis=1)
        clear = gap > 1e-4
        got = kin.modes_of(qk[owner], poses)
        assert got.shape == (len(poses), 8)
        assert np.array_equal(got[clear], want[clear])
        assert (want[clear].sum(axis=1) == 1).all()        # one mode per solution off the type-1 edges
        assert got[close.argmax(axis=1)][:, m].all()       # the pose X is in its own mode
        print(f"mode {mode}: DKM counts {np.bincount(counts, minlength=7).tolist()} over {len(Xk)} joint vectors")


def test_the_workspace_volume_matches_monte_carlo_in_two_modes(robot):
    """vol W of modes 0 and 1 (the two classes of modes under the robot's symmetries: 000 ~ 111,
    and the six mixed ones) from the workspace tree of the analysis's first step, at depth 5
    (at depth 4 the midpoint volume is as close: 712.55 against about 713.1)."""
    mc, se = monte_carlo_volume()
    for m in (0, 1):
        ws = workspace_tree(robot, m, Options(depth=DEPTH))
        v = ws.volume()
        lo, hi = ws.volume_bounds()
        assert lo - 4 * se <= mc <= hi + 4 * se, (m, lo, mc, hi)
        assert abs(v - mc) <= 0.02 * mc, (m, v, mc)


def test_the_workspace_tree_certifies_the_sign_of_det_a_on_part_of_w(robot):
    """Aspects need leaves of W where det A has one certified sign: with the mean-value
    determinant beside the regularity test on the interval A(g(X), X), 57 % of W's volume at
    depth 5 (25 % with the regularity test alone; none before the centred form was decided per
    output: g's atan2 made every entry of A take the natural form alone)."""
    ws = workspace_tree(robot, 0, Options(depth=DEPTH))
    certain = np.isin(ws.cls, (INSIDE_POS, INSIDE_NEG))
    share = float(ws.tree.volumes()[certain].sum() / ws.volume())
    print(f"det A's sign certified on {share:.1%} of W")
    assert share > 0.5   # 57 % at depth 5


@pytest.mark.slow
def test_one_mode_is_analysed_consistently_at_the_default_preset(robot):
    """Mode 0 at the default preset (about 4 min and 3.2 GB: excluded from the default suite) with
    no contradiction between its steps. At the depth of the tests above (5), an earlier stop
    measured the band of g(S) covering 83 % of Q's joint cells and 3 domains whose regions differ
    from their DKM counts: depth 5 is too coarse for the first-order sign tests."""
    a = analyse(robot.in_mode(0), Options(), progress=False)
    assert a.problems() == [], a.problems()
    assert a.checks["checked"] > 0
    assert a.w_on_pose_box_faces() == []
    assert abs(a.workspace.volume() - monte_carlo_volume()[0]) <= 0.02 * monte_carlo_volume()[0]
    assert {d.solutions for d in a.domains.joint_domains} <= set(range(7))


def test_set_up_time_is_reported(tmp_path, capsys):
    """compile_robot + the enclosures from an empty cache, in a fresh process (reported, target <= 10 s)."""
    code = ("import time, json\n"
            "from analyser import compile_robot, load_robot\n"
            "t = time.perf_counter()\n"
            "kin = compile_robot(load_robot('rrr3'))\n"
            "t1 = time.perf_counter()\n"
            "kin.enclosure(centred=True)\n"
            "t2 = time.perf_counter()\n"
            "kin.g_jacobian_enclosure()\n"
            "t3 = time.perf_counter()\n"
            "print(json.dumps([t1 - t, t2 - t1, t3 - t2]))\n")
    env = {**os.environ, "ANALYSER_CACHE": str(tmp_path / "cache")}
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - start
    compile_s, enclosure_s, jacobian_s = json.loads(out.stdout.strip().splitlines()[-1])
    with capsys.disabled():
        print(f"\nrrr3 set-up from an empty cache: compile_robot {compile_s:.2f} s, enclosure(centred=True) "
              f"{enclosure_s:.2f} s, g_jacobian_enclosure {jacobian_s:.2f} s: "
              f"{compile_s + enclosure_s + jacobian_s:.2f} s (target <= 10 s); process {wall:.2f} s")
