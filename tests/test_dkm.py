"""The all-solutions direct kinematics against the paper's Table 1, an elimination oracle
written here (tests/oracle_rpr3.py) and the closed-form solutions of rpr2; continuation."""

import numpy as np
import pytest

import oracle_rpr3
from analyser import InputError, solve_dkm, track
from analyser.numerics.homotopy import Homotopy
from analyser.numerics.kinematics import Kinematics

TABLE_1_Q = [14.98, 15.38, 12.0]
TABLE_1 = np.array([[-8.715, 12.183, -0.987], [-5.495, -13.935, -0.047], [-14.894, 1.596, 0.244],
                    [-13.417, -6.660, 0.585], [14.920, -1.337, 1.001], [14.673, -3.013, 2.133]])


def test_table_1(rpr3):
    res = solve_dkm(rpr3, TABLE_1_Q)
    assert len(res) == 6 and res.flags == ()
    np.testing.assert_allclose(res.poses[:, :2], TABLE_1[:, :2], atol=0.02)
    np.testing.assert_allclose(res.poses[:, 2], TABLE_1[:, 2], atol=0.005)
    legs = rpr3.g(res.poses)
    assert np.abs(legs - TABLE_1_Q).max() <= 1e-9
    assert res.residual.max() <= 1e-10
    sign = np.sign(res.det_A)
    assert sign[1] == sign[2] == sign[5] == 1      # solutions 2, 3, 6: the paper's WA1
    assert sign[0] == sign[3] == sign[4] == -1
    assert res.status == ("regular",) * 6


def test_mirrored_platform_has_two_solutions(rpr3_mirrored):
    res = solve_dkm(rpr3_mirrored, TABLE_1_Q)
    assert len(res) == 2
    oracle, _ = oracle_rpr3.solve(np.array([TABLE_1_Q]), mirrored=True)
    np.testing.assert_allclose(res.poses, oracle[0], atol=1e-8)


def _compare_with_oracle(kin, q, mirrored):
    batch = solve_dkm(kin, q)
    oracle, ambiguous = oracle_rpr3.solve(q, mirrored=mirrored)
    mismatches = []
    for i, res in enumerate(batch):
        if ambiguous[i]:
            continue
        if len(res) != len(oracle[i]) or not np.allclose(res.poses, oracle[i], atol=1e-7):
            mismatches.append((i, q[i], len(res), len(oracle[i])))
    return batch, ambiguous, mismatches


def test_complete_against_the_elimination_oracle(rpr3):
    rng = np.random.default_rng(2026)
    q = rng.uniform(10, 32, size=(2000, 3))
    batch, ambiguous, mismatches = _compare_with_oracle(rpr3, q, mirrored=False)
    assert mismatches == []
    assert ambiguous.sum() <= 10             # joint vectors the oracle itself cannot decide
    counts = np.bincount(batch.counts, minlength=7)
    assert counts[1::2].sum() == 0           # complex roots pair up: an even number of real ones
    assert counts[6] > 0 and counts[4] > 0 and counts[2] > 0 and counts[0] > 0
    assert all("path-failure" not in f for f in batch.flags)


def test_complete_for_the_mirrored_platform(rpr3_mirrored):
    rng = np.random.default_rng(7)
    q = rng.uniform(10, 32, size=(500, 3))
    _, _, mismatches = _compare_with_oracle(rpr3_mirrored, q, mirrored=True)
    assert mismatches == []


def test_rpr2_closed_form(rpr2):
    d = 10.0
    rng = np.random.default_rng(5)
    q = rng.uniform(2, 14, size=(2000, 2))
    batch = solve_dkm(rpr2, q)
    x = (q[:, 0] ** 2 - q[:, 1] ** 2 + d**2) / (2 * d)
    y2 = q[:, 0] ** 2 - x**2
    for i, res in enumerate(batch):
        if abs(y2[i]) < 1e-6:
            continue
        if y2[i] < 0:
            assert len(res) == 0
        else:
            y = np.sqrt(y2[i])
            np.testing.assert_allclose(res.poses, [[x[i], -y], [x[i], y]], atol=1e-9)
            assert np.sign(res.det_A).tolist() == [-1.0, 1.0]


def test_near_singular_joint_vectors_are_flagged(rpr2):
    on = solve_dkm(rpr2, [5.0, 5.0])            # on the image of the base line: a double solution
    assert "near-singular" in on.flags
    assert len(on) >= 1 and np.abs(on.poses[:, 1]).max() < 1e-4
    just_out = solve_dkm(rpr2, [5.0, 5.0 - 1e-7])
    assert len(just_out) == 0 and "near-singular" in just_out.flags
    clear = solve_dkm(rpr2, [5.0, 5.5])
    assert clear.flags == () and len(clear) == 2


def _rpr2_mirror_pair(q, d):
    """The closed-form solutions (x, -+y) of rpr2 at q, written so that rho1 + rho2 - d loses
    nothing when q lies just beyond the image of the base line."""
    r1, r2 = q
    s = r1 - (d - r2)                        # exact here (Sterbenz)
    x = r1 - s * (r2 + d - r1) / (2 * d)     # r1 - x = (r2^2 - (d - r1)^2) / (2 d)
    y = np.sqrt(s * (r2 + d - r1) / (2 * d) * (r1 + x))
    return np.array([[x, -y], [x, y]])


@pytest.mark.parametrize("k", [7, 8, 10])
def test_rpr2_mirror_pair_close_to_the_base_line(rpr2, k):
    # 2 sqrt(5 10^-k) apart (1.4e-3 at k = 7), far above the polish's accuracy: two solutions,
    # though every dF/dy = 2y is small, so the length scale of y is large
    q = [5.0, 5.0 + 10.0**-k]
    res = solve_dkm(rpr2, q)
    assert len(res) == 2
    np.testing.assert_allclose(res.poses, _rpr2_mirror_pair(q, 10.0), rtol=0, atol=1e-9)
    assert np.sign(res.det_A).tolist() == [-1.0, 1.0]
    if k == 7:
        assert res.status == ("regular",) * 2
        cert = solve_dkm(rpr2, q, certify=True)
        assert len(cert) == 2 and cert.count_certified and all(cert.certified)


def test_rpr2_mirror_pair_close_to_the_base_line_other_geometry():
    from analyser import compile_robot, load_robot
    q = [4.5, 4.5000001]
    res = solve_dkm(compile_robot(load_robot("rpr2", d=9.0)), q)
    assert len(res) == 2
    np.testing.assert_allclose(res.poses, _rpr2_mirror_pair(q, 9.0), rtol=0, atol=1e-9)


def test_rpr3_close_to_its_singular_image(rpr3):
    # joint vectors 1e-8..1e-12 from the images of points of S: the oracle's real count
    from singular_points import bisect_sign
    rng = np.random.default_rng(11)
    X = np.repeat(solve_dkm(rpr3, TABLE_1_Q).poses, 4, axis=0)   # the poses of Table 1 and random
    far = X + rng.normal(size=X.shape) * [3.0, 3.0, 0.5]           # poses about them, bisected
    on, straddle = bisect_sign(lambda P: rpr3.det_A(rpr3.g(P), P), X, far, 60)   # onto S
    q_on = rpr3.g(on[straddle])[:4]
    assert len(q_on) == 4
    q = np.concatenate([q_on + s * 10.0**-k * np.eye(3)[j] for k in (8, 10, 12) for s in (1, -1)
                        for j in range(3)])
    batch = solve_dkm(rpr3, q)
    oracle, ambiguous = oracle_rpr3.solve(q)
    for i, res in enumerate(batch):
        if not ambiguous[i]:
            assert len(res) == len(oracle[i]), q[i]
            # the fold's pair is accepted at the RESIDUAL tolerance, ~sqrt(RESIDUAL) from the oracle's
            np.testing.assert_allclose(res.poses, oracle[i], atol=1e-3)


def test_outside_the_limits_is_flagged_not_refused(rpr3):
    res = solve_dkm(rpr3, [9.0, 15.0, 12.0])
    assert "outside-limits" in res.flags
    oracle, _ = oracle_rpr3.solve(np.array([[9.0, 15.0, 12.0]]))
    assert len(res) == len(oracle[0])


def test_bad_joint_vectors(rpr3):
    with pytest.raises(InputError, match="q must have 3 values"):
        solve_dkm(rpr3, [1.0, 2.0])
    with pytest.raises(InputError, match="NaN"):
        solve_dkm(rpr3, [[14.0, 15.0, 12.0], [np.nan, 1.0, 1.0]])


def test_start_solutions_are_cached_and_reused(rpr3):
    again = Homotopy(rpr3.robot)
    np.testing.assert_array_equal(again.start, rpr3.dkm.start)
    assert len(again.start) == 6 and again.start_system.certified
    assert again.residual(again.start, again.q_start).max() < 1e-9


def test_tracker_presets_agree(rpr3):
    from analyser.numerics.homotopy import CONSERVATIVE_TRACKER, FAST_TRACKER
    q = np.random.default_rng(9).uniform(10, 32, size=(300, 3))
    counts = [solve_dkm(rpr3, q, tracker=t).counts for t in (FAST_TRACKER, CONSERVATIVE_TRACKER)]
    np.testing.assert_array_equal(counts[0], solve_dkm(rpr3, q).counts)
    np.testing.assert_array_equal(counts[1], counts[0])


def test_dkm_without_compiler(monkeypatch, rpr3):
    monkeypatch.setenv("ANALYSER_NO_COMPILER", "1")
    vm = Kinematics(rpr3.robot)
    assert not vm.compiled and not vm.dkm.compiled
    res = solve_dkm(vm, TABLE_1_Q)
    np.testing.assert_allclose(res.poses, solve_dkm(rpr3, TABLE_1_Q).poses, atol=1e-10)


def test_track_follows_one_solution(rpr3):
    start = solve_dkm(rpr3, TABLE_1_Q)
    q_end = np.array([16.0, 16.5, 13.0])
    path = np.linspace(TABLE_1_Q, q_end, 50)
    tr = track(rpr3, start.poses[1], path)
    assert tr.ok and tr.sign_changes == ()
    assert np.abs(rpr3.F(tr.q, tr.poses)).max() < 1e-9
    end = solve_dkm(rpr3, q_end)
    d = np.abs(end.poses - tr.poses[-1]).max(axis=1)
    assert d.min() < 1e-9                     # it arrives at one of the solutions of q_end
    assert np.sign(end.det_A[np.argmin(d)]) == np.sign(start.det_A[1])


def test_track_reports_a_sign_change_of_det_A(rpr2):
    # a pose path crossing the singular base line y = 0; its image touches g(S) and turns back
    X = np.stack([np.full(101, 5.0), np.linspace(1.0, -1.0, 101) + 0.005], axis=1)
    tr = track(rpr2, X[0], rpr2.g(X))
    assert tr.ok
    np.testing.assert_allclose(tr.poses[-1], X[-1], atol=1e-6)
    assert len(tr.sign_changes) == 1
    k = tr.sign_changes[0]
    assert tr.poses[k - 1, 1] > 0 > tr.poses[k, 1]


def test_track_stops_at_the_singular_image(rpr2):
    # rho1 + rho2 falls below d = 10: the two assembly modes merge on y = 0 and vanish
    path = np.linspace([8.0, 7.0], [8.0, 1.5], 40)
    start = solve_dkm(rpr2, path[0]).poses[1]
    tr = track(rpr2, start, path)
    assert not tr.ok
    assert abs(tr.q[-1, 1] - 2.0) < 1e-3
    assert abs(tr.det_A[-1]) < 0.01 * abs(tr.det_A[0])


def test_track_refuses_a_pose_off_the_path(rpr3):
    with pytest.raises(InputError, match="does not solve"):
        track(rpr3, [0.0, 0.0, 0.0], np.linspace(TABLE_1_Q, [16, 16, 13], 5))


def test_unsquared_leg_equations_give_the_same_solutions(rpr3, rpr3_unsquared):
    q = np.random.default_rng(500).uniform(10, 32, size=(500, 3))
    squared, unsquared = solve_dkm(rpr3, q), solve_dkm(rpr3_unsquared, q)
    np.testing.assert_array_equal(unsquared.counts, squared.counts)
    np.testing.assert_allclose(unsquared.poses, squared.poses, atol=1e-9)
    np.testing.assert_array_equal(np.sign(unsquared.det_A), np.sign(squared.det_A))  # A differs by 2 rho > 0
    assert rpr3_unsquared.start_system().start_system.root_count == 6


def test_tolerances_do_not_depend_on_the_units():
    from analyser import compile_robot, load_robot
    mm = {k: 1000 * v for k, v in dict(c2=15.91, d3=10.0, b1b2=17.04, b2b3=16.54, b3b1=20.84,
                                        rho_min=10.0, rho_max=32.0).items()}
    kin = compile_robot(load_robot("rpr3", **mm))
    q = np.random.default_rng(8).uniform(10, 32, size=(200, 3))
    metres, millimetres = solve_dkm(kin, q * 1000), oracle_rpr3.solve(q)
    np.testing.assert_array_equal(metres.counts, [len(s) for s in millimetres[0]])
    res = solve_dkm(kin, np.array(TABLE_1_Q) * 1000)
    np.testing.assert_allclose(res.poses[:, :2] / 1000, TABLE_1[:, :2], atol=0.02)
    assert res.flags == ()


def test_the_batch_indexes_its_joint_vectors_in_linear_time(rpr3):
    q = np.random.default_rng(12).uniform(10, 32, size=(300, 3))
    batch = solve_dkm(rpr3, q)
    assert batch.offsets[-1] == len(batch.poses) and (np.diff(batch.offsets) == batch.counts).all()
    items = list(batch)
    assert len(items) == 300
    for i in (0, 7, 299, -1):
        res = batch[i]
        np.testing.assert_array_equal(res.poses, batch.poses[batch.owner == (i % 300)])
        np.testing.assert_array_equal(res.q, q[i])
    assert items[5].flags == batch.flags[5] and len(items[5].cond_A) == len(items[5])
    np.testing.assert_allclose(batch.cond_A, np.linalg.cond(batch.A), rtol=1e-8)
    with pytest.raises(IndexError):
        batch[300]
