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
