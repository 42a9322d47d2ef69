"""The command line: robots, dkm as a table, as JSON and from a file; bad input exits with 2."""

import json

import numpy as np
import pytest

from analyser.cli import main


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
