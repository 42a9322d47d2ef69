"""The command line: robots, dkm as a table, as JSON and from a file; bad input exits with 2."""

import json
import re

import numpy as np
import pytest

from analyser.io.cli import main


def test_robots_lists_the_shipped_robots(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "rpr3" in out and "3 DOF" in out and "rpr2" in out and "2 DOF" in out
    assert re.search(r"^prr2 +2 DOF +4 modes", out, re.M)


def test_robots_name_prints_the_docstring_and_the_geometry(capsys):
    assert main(["robots", "rpr3"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("Planar 3-RPR parallel manipulator of Wenger and Chablat")
    assert "make(c2=15.91, c3=0.0, d3=10.0, b1b2=17.04" in out and "working modes: 1" in out
    assert main(["robots", "no-such-robot"]) == 2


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
    (["dkm", "rpr3", "--q", "nan", "15", "12"], "--q nan 15 12: every value must be a finite number"),
    (["dkm", "rpr3", "--q", "-inf", "15", "12"], "--q -inf 15 12: every value must be a finite number"),
    (["dkm", "rpr3", "--param", "mirrored=maybe", "--q", "1", "2", "3"], "mirrored takes True or False"),
    (["dkm", "rpr2", "--param", "d=nan", "--q", "8", "8"], "--param d=nan: d must be a finite number"),
    (["dkm", "rpr2", "--param", "d=1e400", "--q", "8", "8"], "d must be a finite number"),
    (["dkm", "rpr2", "--param", "d=abc", "--q", "8", "8"], "--param d=abc: d takes a number (default 10)"),
    (["dkm", "rpr2", "--q", "8", "8", "--plot", "."], "--plot .: is a folder, give a file name"),
    (["dkm", "rpr2", "--q", "8", "8", "--plot", "/no/such/dir/a.png"],
     "--plot /no/such/dir/a.png: the folder /no/such/dir does not exist"),
    (["path", "rpr2", "--q", "8", "8", "--from", "1", "--to", "2", "--margin", "-5"], "--margin -5:"),
    (["path", "rpr2", "--q", "8", "8", "--from-pose", "nan", "0", "--to", "2"], "--from-pose nan 0"),
    (["dkm", "rpr3", "--q-file", "/no/such/file"], "--q-file /no/such/file"),
    (["dkm", "rpr3", "--param", "mirrored", "--q", "1", "2", "3"], "--param takes NAME=VALUE"),
    (["dkm", "rpr3", "--param", "width=3", "--q", "1", "2", "3"], "does not accept"),
])
def test_dkm_bad_input(args, message, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize("args", [["dkm", "rpr2", "--q", "7", "8", "--dkm-seed", "-5"],
                                  ["analyse", "rpr2", "--seed", "-1"], ["analyse", "rpr2", "--dkm-seed", "x"],
                                  ["path", "rpr2", "--q", "8", "8", "--from", "1", "--to", "2", "--seed", "-2"]])
def test_a_negative_seed_is_refused_by_name(args, capsys):
    """(numpy's generator had raised from deep inside: "expected non-negative integer")"""
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert re.search(r"argument --(dkm-)?seed: must be a non-negative integer", err) and "Traceback" not in err


def test_options_take_numpy_integer_seeds_and_refuse_negative_ones():
    from analyser.model.errors import InputError
    from analyser.options import Options
    assert Options(seed=np.int64(3), dkm_seed=np.uint32(7)).seed == 3
    with pytest.raises(InputError, match="seed must be a non-negative integer, got -1"):
        Options(seed=-1)


def test_an_empty_workspace_is_a_problem_not_a_traceback(tmp_path, capsys):
    """The 2-RPR with its base points 30 apart (legs at most 12 long): W is empty. The summary says
    so among the problems (it had raised "min() arg is an empty sequence" writing the summary)."""
    code = main(["analyse", "rpr2", "--param", "d=30", "--preset", "fast", "--no-figures", "--no-cache",
                 "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert code == 3 and "W is empty" in out and "Traceback" not in out   # (3: problems reported)
    assert "D0: 0 solutions (no aspect)" in out and (tmp_path / "out" / "summary.txt").exists()


def test_a_bool_parameter_reads_true_and_false_in_any_case(capsys, rpr3):
    assert main(["dkm", "rpr3", "--param", "mirrored=false", "--q", "14.98", "15.38", "12.0"]) == 0
    assert "6 real solutions" in capsys.readouterr().out     # not the mirrored robot's 2
    assert main(["dkm", "rpr3", "--param", "mirrored=1", "--q", "14.98", "15.38", "12.0"]) == 0
    assert "2 real solutions" in capsys.readouterr().out


def test_negative_numbers_are_values(capsys, rpr2):
    assert main(["dkm", "rpr2", "--q", "-1e1", "8"]) == 0     # argparse alone reads -1e1 as an option
    assert "q = (-10, 8)" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["--out", "FILE"], "--out FILE: exists and is not a folder"),
    (["--out", "FILE/sub"], "--out FILE/sub: cannot create the folder (Not a directory)"),
    (["--w-section", "z=1"], "--w-section: 'z' is not one of ['x', 'y']"),
    (["--q-section", "rho1=100"], "--q-section: rho1=100 lies outside rho1's range"),
    (["--q-section", "rho1=nan"], "--q-section: rho1=nan is not a finite number"),
])
def test_analyse_refuses_bad_outputs_and_sections_before_the_analysis(tmp_path, monkeypatch, capsys, args, message):
    import analyser.io.commands as commands

    def never(*a, **k):
        raise AssertionError("the analysis ran before the arguments were checked")
    monkeypatch.setattr(commands, "_cached_analysis", never)
    (tmp_path / "FILE").write_text("")
    monkeypatch.chdir(tmp_path)
    args = [a.replace("FILE", str(tmp_path / "FILE")) for a in args]
    message = message.replace("FILE", str(tmp_path / "FILE"))
    robot = "rpr3" if any(a.startswith("rho1") for a in args) else "rpr2"
    assert main(["analyse", robot, "--preset", "fast", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_a_bad_preset_is_refused_before_any_working_modes_heading(capsys):
    assert main(["analyse", "prr2", "--preset", "fastest"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "unknown preset 'fastest'" in err


@pytest.mark.parametrize("named", [True, False])
def test_a_file_that_cannot_be_written_is_an_error_not_a_traceback(tmp_path, monkeypatch, capsys, rpr2, named):
    import analyser.io.commands as commands

    def full(batch, path):   # a full disk: a write names no file, an open does
        raise OSError(28, "No space left on device", *([path] if named else []))
    monkeypatch.setattr(commands, "save_npz", full)
    target = str(tmp_path / "out.npz")
    assert main(["dkm", "rpr2", "--q", "8", "8", "--npz", target]) == 2
    where = f"{target}: " if named else ""
    assert f"analyser: error: {where}No space left on device" in capsys.readouterr().err


def test_path_indices_are_checked_before_the_analysis(monkeypatch, capsys, rpr2):
    import analyser.io.commands as commands

    def never(*a, **k):
        raise AssertionError("the analysis ran before the arguments were checked")
    monkeypatch.setattr(commands, "_cached_analysis", never)
    assert main(["path", "rpr2", "--q", "8", "8", "--from", "1", "--to", "9"]) == 2
    assert "--to 9: the joint vector has 2 real solutions (1 to 2)" in capsys.readouterr().err
    assert main(["path", "rpr2", "--q", "4", "4", "--from", "1", "--to", "2"]) == 2   # 4 + 4 < d = 10
    assert "--q 4 4: the joint vector has no real DKM solution" in capsys.readouterr().err
    # outside the joint limits 4..12: its solutions lie outside W (it had said "a singular leaf")
    assert main(["path", "rpr2", "--q", "13", "8", "--from", "1", "--to", "2"]) == 2
    assert "--q 13 8: the joint vector lies outside the joint limits (rho1 = 13 not in [4, 12])" \
        in capsys.readouterr().err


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


def _q_file(tmp_path, rows):
    f = tmp_path / "q.txt"
    np.savetxt(f, rows)
    return f


def test_dkm_csv_and_npz(tmp_path, capsys, rpr3):
    q = np.random.default_rng(3).uniform(10, 32, size=(50, 3))
    f = _q_file(tmp_path, q)
    assert main(["dkm", "rpr3", "--q-file", str(f), "--csv", "--npz", str(tmp_path / "out.npz")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "q_index,rho1,rho2,rho3,x,y,phi,det_A,residual,status,flags"
    rows = [line.split(",") for line in lines[1:]]
    from analyser import solve_dkm
    batch = solve_dkm(rpr3, q)
    assert len(rows) == len(batch.poses)
    np.testing.assert_array_equal([int(r[0]) for r in rows], batch.owner)
    np.testing.assert_array_equal(np.array([r[4:7] for r in rows], dtype=float), batch.poses)
    with np.load(tmp_path / "out.npz") as data:
        np.testing.assert_array_equal(data["counts"], batch.counts)
        np.testing.assert_array_equal(data["poses"], batch.poses)
        assert list(data["flag_names"]) == ["outside-limits", "near-singular", "path-failure"]


def test_dkm_json_streams_the_same_content_as_to_json(tmp_path, capsys, rpr3):
    q = np.vstack([[14.98, 15.38, 12.0], [9.0, 15.0, 12.0], [10.5, 31.0, 31.0]])
    assert main(["dkm", "rpr3", "--q-file", str(_q_file(tmp_path, q)), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    from analyser import solve_dkm
    assert data == [r.to_json() for r in solve_dkm(rpr3, q)]
    assert data[1]["flags"] == ["outside-limits"]


def test_dkm_certify(capsys, rpr3):
    assert main(["dkm", "rpr3", "--q", "14.98", "15.38", "12.0", "--certify"]) == 0
    out = capsys.readouterr().out
    assert "root count 6 (certified by the trace test" in out and "Bezout number 16" in out
    assert "6 real solutions  (count certified)" in out
    rows = [line.split() for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert [r[-1] for r in rows] == ["yes"] * 6
    assert main(["dkm", "rpr3", "--q", "14.98", "15.38", "12.0", "--certify", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["start_system"]["certified"] and data["start_system"]["root_count"] == 6
    result = data["results"][0]
    assert result["count_certified"] and result["why"] == ""
    assert [s["certified"] for s in result["solutions"]] == [True] * 6


def test_a_closed_pipe_ends_quietly(tmp_path, rpr3):
    import subprocess
    import sys
    f = _q_file(tmp_path, np.random.default_rng(1).uniform(10, 32, size=(3000, 3)))
    for flag in ("--json", "--csv", None):
        cmd = [sys.executable, "-m", "analyser", "dkm", "rpr3", "--q-file", str(f)] + ([flag] if flag else [])
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        proc.stdout.readline()
        proc.stdout.close()                                  # as head does after its first lines
        err = proc.stderr.read().decode()
        proc.wait()
        assert "Traceback" not in err and "BrokenPipe" not in err, err
        assert proc.returncode in (0, 141)


def test_cusps_outside_the_joint_limits_say_so(capsys):
    assert main(["cusps", "rpr3", "--section", "rho1=50"]) == 2
    err = capsys.readouterr().err
    assert "--section: rho1=50 lies outside the joint limits of rho1 (10 .. 32)" in err


def test_numpy_huge_page_advice_off_unless_the_user_set_it():
    """Imported before numpy, analyser turns numpy's transparent-huge-page advice off (its page
    faults dominated the analysis on the benchmark machine); a value the user set is kept."""
    import os
    import subprocess
    import sys
    probe = ("import analyser, numpy as np; core = getattr(np, '_core', None) or np.core; "
             "print(core.multiarray._get_madvise_hugepage())")
    env = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    for value, expected in ((None, "False"), ("1", "True")):
        run_env = env if value is None else {**env, "NUMPY_MADVISE_HUGEPAGE": value}
        out = subprocess.run([sys.executable, "-c", probe], env=run_env, capture_output=True, text=True, check=True)
        assert out.stdout.strip() == expected


def test_section_planes_are_checked_and_periodic_values_wrapped():
    """A periodic axis's value is taken into its window (kept where it lies in it); any other
    must lie within its bounds; two axes stay free."""
    import math

    from analyser import load_robot
    from analyser.io.sections import section_axes
    from analyser.model.errors import InputError

    robot = load_robot("rrr3")            # phi periodic in the pose, theta1..3 periodic joints
    bounds, periods = robot.pose_bounds, robot.periods
    _, fixed, _ = section_axes(robot.pose, {"phi": 3 * math.pi}, bounds, periods, 2)
    assert math.isclose(fixed[2], -math.pi) or math.isclose(fixed[2], math.pi)
    _, fixed, _ = section_axes(robot.pose, {"phi": math.pi}, bounds, periods, 2)
    assert fixed[2] == math.pi                                    # within the window: kept
    with pytest.raises(InputError, match="x=99 lies outside x's range"):
        section_axes(robot.pose, {"x": 99.0}, bounds, periods, 2)
    with pytest.raises(InputError, match="fix 1 of"):
        section_axes(robot.pose, {"x": 0.0, "y": 0.0}, bounds, periods, 2)


def test_an_allocation_the_machine_refuses_is_said_plainly(tmp_path, capsys, monkeypatch):
    """numpy's MemoryError (an array larger than the machine gives) ends `analyse` with exit code 4
    and a message that says what to change, not a traceback."""
    from analyser.io import commands

    def refused(robot, args):
        raise MemoryError("Unable to allocate 41.2 GiB for an array with shape (5529600000,) and data type int64")

    monkeypatch.setattr(commands, "_cached_analysis", refused)
    assert main(["analyse", "rpr2", "--no-figures", "--out", str(tmp_path / "out")]) == 4
    err = capsys.readouterr().err
    assert err.startswith("analyser: error: out of memory (Unable to allocate 41.2 GiB") and "--preset fast" in err
    assert "Traceback" not in err


def test_a_file_where_a_folder_is_needed_and_a_folder_of_modes_are_named(tmp_path, capsys):
    """--npz a/x.npz with a a file (it had said "the folder a does not exist"), and `report` on the
    folder that `analyse` of every mode writes (it had said it holds no analysis)."""
    (tmp_path / "afile").write_text("")
    assert main(["dkm", "rpr2", "--q", "7", "8", "--npz", str(tmp_path / "afile" / "x.npz")]) == 2
    assert f"{tmp_path / 'afile'} is a file, not a folder" in capsys.readouterr().err
    for k in (0, 1):
        (tmp_path / "modes" / f"mode_{k}").mkdir(parents=True)
        (tmp_path / "modes" / f"mode_{k}" / "analysis.json").write_text("{}")
    assert main(["report", str(tmp_path / "modes")]) == 2
    err = capsys.readouterr().err
    assert "holds one analysis a working mode: give one of its folders" in err and str(tmp_path / "modes" / "mode_1") in err
