"""Cusp points of the singular curve in the section rho1 = 14.98, each checked independently:
on the singular surface with the kernel of A tangent to it (numerical SVD, sympy gradient),
and by the DKM on a small circle around it; and a loop around a cusp that changes the
assembly mode without meeting a singularity."""

import json

import numpy as np
import pytest
import sympy as sp

from analyser import solve_dkm, track
from analyser.io.cli import main
from analyser.cusps import cusp_points

SECTION = {"rho1": 14.98}


@pytest.fixture(scope="module")
def cusps(rpr3, rpr3_fast):
    return cusp_points(rpr3_fast, rpr3, SECTION)


def test_cusps_of_the_section(cusps):
    assert len(cusps.poses) == 4
    np.testing.assert_allclose(cusps.q[:, 0], 14.98, atol=1e-9)
    assert np.all((cusps.q >= 10) & (cusps.q <= 32))


def test_each_cusp_is_on_s_with_the_kernel_tangent(rpr3, cusps):
    det_A = rpr3.symbolic.det_A
    grad = sp.lambdify([rpr3.robot.pose], sp.Matrix([det_A]).jacobian(rpr3.robot.pose), "numpy")
    for X in cusps.poses:
        A = rpr3.A(rpr3.g(X), X)
        s = np.linalg.svd(A, compute_uv=False)
        assert s[-1] / s[0] < 1e-8                                  # A is singular there
        kernel = np.linalg.svd(A)[2][-1]
        gvec = np.array(grad(X), dtype=float).ravel()
        assert abs(gvec @ kernel) / np.linalg.norm(gvec) < 1e-8      # the kernel is tangent to S


def test_three_solutions_meet_at_each_cusp(rpr3, cusps):
    """On a small circle around the cusp in the section, the number of DKM solutions near the
    cusp's pose takes two values, c and c + 2, the larger on one short arc, switching exactly
    twice; on the arc the cusp's three solutions are there, two of one aspect and one of the
    other (c is 1, or 2 where an unrelated solution also lies nearby)."""
    M, r = 3600, 0.01
    th = np.linspace(0, 2 * np.pi, M, endpoint=False)
    for X0, q0 in zip(cusps.poses, cusps.q):
        Q = np.tile(q0, (M, 1))
        Q[:, 1] += r * np.cos(th)
        Q[:, 2] += r * np.sin(th)
        b = solve_dkm(rpr3, Q)
        d = b.poses - X0
        d[:, 2] = (d[:, 2] + np.pi) % (2 * np.pi) - np.pi
        dist = np.linalg.norm(d, axis=1)
        nearest = np.full(M, np.inf)
        np.minimum.at(nearest, b.owner, dist)
        near = dist < 4 * np.median(nearest)
        count = np.bincount(b.owner[near], minlength=M)
        values = np.unique(count)
        assert len(values) == 2 and values[1] == values[0] + 2
        arc = count == values[1]
        assert 0 < arc.sum() < M / 4
        assert (count != np.roll(count, 1)).sum() == 2
        for i in np.flatnonzero(arc)[:: max(1, arc.sum() // 5)]:
            signs = np.sign(b.det_A[(b.owner == i) & near])
            assert min((signs > 0).sum(), (signs < 0).sum()) >= 1 and max((signs > 0).sum(), (signs < 0).sum()) >= 2


def test_a_loop_around_a_cusp_changes_the_assembly_mode(rpr3, cusps):
    """The literature's explanation of the paper's trajectories: a joint path in the section that
    encircles a cusp carries a solution to another of the same aspect, det A never vanishing."""
    changed = 0
    for q0 in cusps.q:
        th = np.linspace(0, 2 * np.pi, 3600, endpoint=False)
        loop = np.tile(q0, (3600, 1))
        loop[:, 1] += 0.3 * np.cos(th)
        loop[:, 2] += 0.3 * np.sin(th)
        counts = solve_dkm(rpr3, loop).counts
        wedge = np.flatnonzero(counts == counts.max())
        start = wedge[len(wedge) // 2]                          # inside the cusp's wedge
        path = np.vstack([np.roll(loop, -start, axis=0), loop[start:start + 1]])
        sols = solve_dkm(rpr3, path[0])
        for X, det in zip(sols.poses, sols.det_A):
            tr = track(rpr3, X, path)
            if not tr.ok:
                continue                                        # it met the fold where a pair merges
            assert tr.sign_changes == ()
            d = sols.poses - tr.poses[-1]
            d[:, 2] = (d[:, 2] + np.pi) % (2 * np.pi) - np.pi
            j = int(np.argmin(np.abs(d).max(axis=1)))
            assert np.abs(d[j]).max() < 1e-6
            if np.abs(sols.poses[j] - X).max() > 1e-6:
                assert np.sign(sols.det_A[j]) == np.sign(det)   # same aspect, another assembly mode
                changed += 1
    assert changed >= len(cusps.q)


def test_cli_cusps(tmp_path, capsys, monkeypatch, rpr3_fast):
    from analyser.io import commands as cli
    monkeypatch.setattr(cli, "_analysis", lambda robot, args: rpr3_fast)
    csv, png = tmp_path / "c.csv", tmp_path / "c.png"
    assert main(["cusps", "rpr3", "--section", "rho1=14.98", "--json", "--csv", str(csv), "--plot", str(png)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["count"] == 4 and data["section"] == {"rho1": 14.98}
    assert len(csv.read_text().strip().splitlines()) == 5 and png.stat().st_size > 10_000
    assert main(["cusps", "rpr3", "--section", "rho9=1"]) == 2
    assert "not a joint" in capsys.readouterr().err
