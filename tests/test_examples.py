"""The example scripts run (the quick one here; the others are exercised by the same APIs)."""

import runpy
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_new_robot_example(capsys):
    runpy.run_path(str(EXAMPLES / "new_robot.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "2 real solutions" in out and "uniqueness domains: 2" in out


def test_steps_example(capsys, monkeypatch):
    monkeypatch.setattr("sys.argv", ["steps.py", "5"])
    runpy.run_path(str(EXAMPLES / "steps.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "aspects: [" in out and "count mismatch 0" in out and "two in one region 0" in out


def test_library_robot_example(capsys, monkeypatch):
    monkeypatch.setattr("sys.argv", ["library_robot.py", "11"])
    runpy.run_path(str(EXAMPLES / "library_robot.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "4 working modes" in out and out.count("problems 0") == 4 and "in working mode(s) [" in out


def test_a_users_copy_of_a_library_robot_loads_and_analyses(tmp_path):
    """Copy robots/prr2.py, change one geometry default, load the copy by its path."""
    from analyser import Options, analyse, load_robot
    text = (EXAMPLES.parent / "robots" / "prr2.py").read_text()
    assert "l1: float = 10.0" in text
    mine = tmp_path / "my_prr2.py"
    mine.write_text(text.replace("l1: float = 10.0", "l1: float = 11.0"))
    robot = load_robot(mine)
    assert abs(robot.pose_box[robot.pose[1]][1] - 1.1 * 11.0) < 1e-9   # the box follows l1
    a = analyse(robot.in_mode(1), Options(depth=7), progress=False)
    b = analyse(load_robot("prr2").in_mode(1), Options(depth=7), progress=False)
    assert a.problems() == [] and a.checks["count_mismatch"] == 0
    assert a.robot.fingerprint() != b.robot.fingerprint()
    assert abs(a.workspace.volume() - b.workspace.volume()) > 1e-3 * b.workspace.volume()   # another W


def test_a_users_copy_analysed_by_the_cli_reloads_without_naming_its_robot(tmp_path, capsys, monkeypatch):
    """`analyse ./my_rpr2.py` (the library's rpr2 with d = 9, still named "rpr2"), then
    Analysis.load(folder) as the README writes it: the robot comes from the file and geometry in
    robot.json, not from the shipped rpr2 of the saved name (which had been refused as "saved for
    another robot")."""
    from analyser import Analysis, load_robot
    from analyser.io.cli import main
    text = (EXAMPLES.parent / "robots" / "rpr2.py").read_text()
    assert "d: float = 10.0" in text
    mine = tmp_path / "my_rpr2.py"
    mine.write_text(text.replace("d: float = 10.0", "d: float = 9.0"))
    monkeypatch.chdir(tmp_path)
    assert main(["analyse", str(mine), "--preset", "fast", "--no-figures"]) == 0
    capsys.readouterr()
    out = tmp_path / "out" / "my_rpr2"   # the file's stem: not out/rpr2, the shipped robot's folder
    assert not (tmp_path / "out" / "rpr2").exists()
    a = Analysis.load(out)
    assert a.robot.fingerprint() == load_robot(mine).fingerprint() != load_robot("rpr2").fingerprint()
    # another file of the same stem is refused the folder (give --out), before any analysis
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "my_rpr2.py").write_text(text)
    assert main(["analyse", str(tmp_path / "other" / "my_rpr2.py"), "--preset", "fast", "--no-figures"]) == 2
    assert f"holds the analysis of {mine.resolve()}" in capsys.readouterr().err
    assert main(["analyse", str(mine), "--preset", "fast", "--no-figures"]) == 0   # its own folder: again
    mine.unlink()   # a record of a file since deleted is stale: the folder is free again
    assert main(["analyse", str(tmp_path / "other" / "my_rpr2.py"), "--preset", "fast", "--no-figures"]) == 0
