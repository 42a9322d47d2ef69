"""Non-singular assembly-mode changing trajectories between Table 1's solutions, checked by an
independent dense evaluation (the closed-form leg lengths and det A of tests/oracle_rpr3.py)
and by continuation."""

import json

import numpy as np
import pytest

import oracle_rpr3
from analyser.io.cli import main
from analyser.paths import find_path

TABLE_1_Q = [14.98, 15.38, 12.0]


def _independent_check(path):
    """Leg lengths within the limits and det A of one sign at every dense point, from the oracle."""
    f, J = oracle_rpr3.legs(path.poses)
    legs = np.sqrt(f)
    det = np.linalg.det(J)
    return legs.min(), legs.max(), np.sign(det)


@pytest.mark.parametrize("start, goal", [(2, 3), (2, 6), (3, 6), (1, 4), (1, 5), (4, 5)])
def test_same_aspect_solutions_are_joined(rpr3, rpr3_fast, start, goal):
    path = find_path(rpr3_fast, rpr3, TABLE_1_Q, start, goal)
    assert path.found and path.tracked
    lo, hi, sign = _independent_check(path)
    assert lo >= 10.0 and hi <= 32.0
    assert np.all(sign == sign[0])
    np.testing.assert_allclose(path.poses[0], path.start, atol=1e-12)
    assert np.abs(path.poses[-1][:2] - path.goal[:2]).max() < 1e-9
    # the dense path is dense: consecutive poses close, so the sign check cannot skip a crossing
    assert np.abs(np.diff(path.poses, axis=0)).max(axis=0)[2] < 0.01
    # the paper (section 5.2): such a trajectory passes through a domain with only two solutions
    dkm_count = {d.id: d.solutions for d in rpr3_fast.domains.joint_domains}     # measured by the DKM
    assert 2 in [dkm_count.get(d) for d in path.domains]
    assert path.domains[0] == path.domains[-1]                 # it starts and ends at Table 1's q


def test_solutions_of_different_aspects_are_not_joined(rpr3, rpr3_fast):
    path = find_path(rpr3_fast, rpr3, TABLE_1_Q, 1, 2)
    assert not path.found and "different aspects" in path.reason


def test_cli_path_json(rpr3_fast, capsys, monkeypatch, tmp_path):
    from analyser.io import commands as cli
    monkeypatch.setattr(cli, "_analysis", lambda robot, args: rpr3_fast)
    figure = tmp_path / "path.png"
    assert main(["path", "rpr3", "--q", "14.98", "15.38", "12.0", "--from", "2", "--to", "3", "--json",
                 "--plot", str(figure)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert figure.stat().st_size > 10_000
    assert (tmp_path / "path_frames.png").stat().st_size > 10_000      # the manipulator along the path
    assert data["found"] and data["tracked"] and len(data["waypoints"]) >= 2
    assert {"min_abs_det_A", "q_min", "q_max", "domains", "domain_solutions"} <= set(data)
    assert min(data["q_min"]) >= 10 and max(data["q_max"]) <= 32
    assert main(["path", "rpr3", "--q", "14.98", "15.38", "12.0", "--from", "1", "--to", "2"]) == 1
    assert "different aspects" in capsys.readouterr().out


def test_cli_path_from_poses(rpr3_fast, capsys, monkeypatch):
    from analyser.io import commands as cli
    monkeypatch.setattr(cli, "_analysis", lambda robot, args: rpr3_fast)
    assert main(["path", "rpr3", "--q", "14.98", "15.38", "12.0", "--from-pose", "-5.495", "-13.935", "-0.047",
                 "--to-pose", "-14.894", "1.596", "0.244", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["found"] and abs(data["start"][0] + 5.4957) < 1e-3 and abs(data["goal"][0] + 14.8961) < 1e-3
    assert main(["path", "rpr3", "--q", "14.98", "15.38", "12.0", "--to", "3"]) == 2
    assert "give --from INDEX or --from-pose POSE" in capsys.readouterr().err
