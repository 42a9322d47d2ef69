"""analyse(): reproducible summaries, save and reload, Q without holes against the DKM, the CLI."""

import json

import numpy as np
import pytest

from analyser import InputError, load_robot, solve_dkm
from analyser import Options, analyse
from analyser.options import with_options
from analyser.io.cli import main
from analyser.result import Analysis


@pytest.fixture(scope="module")
def rpr3_analysis(rpr3_fast):
    return rpr3_fast


def test_same_seed_same_summary(rpr3):
    a = analyse(rpr3.robot, Options(depth=5, seed=4), progress=False)
    b = analyse(rpr3.robot, Options(depth=5, seed=4), progress=False)
    assert a.summary_text() == b.summary_text()
    ja, jb = a.summary(), b.summary()
    ja.pop("timings"), jb.pop("timings")
    assert json.dumps(ja, sort_keys=True) == json.dumps(jb, sort_keys=True)


def test_summary_json_fields(rpr3_analysis):
    s = rpr3_analysis.summary()
    assert {"robot", "options", "workspace", "joint_space", "aspects", "timings"} <= set(s)
    assert {"volume", "leaves"} <= set(s["workspace"])
    assert {"volume", "box_volume", "band_cells", "levels"} <= set(s["joint_space"])
    assert {"w_in_neither_aspect", "q_band_cells", "q_in_no_domain_sampled"} <= set(s["shares"])
    assert all({"solutions", "solutions_per_aspect", "regions", "volume"} <= set(j) for j in s["joint_space_domains"])
    assert all({"id", "sign", "volume", "leaves"} <= set(a) for a in s["aspects"])
    assert len(s["aspects"]) == 2
    assert s["joint_space"]["box_volume"] == 22.0**3
    assert set(s["timings"]) >= {"workspace", "aspects", "joint space", "sheets", "checks"}
    assert s["problems"] == []


def test_joint_space_has_no_holes(rpr3, rpr3_analysis):
    """Every sampled joint vector with a DKM solution lies in Q, and outside the band its DKM count
    is its domain's: the band covers g(S) (a hole would join two domains of different counts)."""
    js = rpr3_analysis.joint_space
    rng = np.random.default_rng(11)
    q = rng.uniform(10, 32, size=(4000, 3))
    counts = solve_dkm(rpr3, q).counts
    dom = js.locate(q)
    assert np.all((dom == -1) | (js.counts[np.maximum(dom, 0)] >= 0) | (counts == 0))
    away = dom >= 0
    counted = away & (js.counts[np.maximum(dom, 0)] >= 0)
    assert counted.mean() > 0.97
    np.testing.assert_array_equal(js.counts[dom[counted]], counts[counted])


def test_save_and_load(tmp_path, rpr3_analysis):
    rpr3_analysis.save(tmp_path)
    back = Analysis.load(tmp_path)
    assert back.summary_text() == rpr3_analysis.summary_text()
    np.testing.assert_array_equal(back.aspects.label, rpr3_analysis.aspects.label)
    with pytest.raises(InputError, match="another robot"):
        Analysis.load(tmp_path, load_robot("rpr3", mirrored=True))
    with pytest.raises(InputError, match="no saved analysis"):
        Analysis.load(tmp_path / "nothing")


def test_options_are_checked():
    with pytest.raises(InputError, match="depth"):
        Options(depth=0)
    with pytest.raises(InputError, match="unknown preset"):
        with_options("huge")
    assert with_options("fast", seed=3).seed == 3 and with_options("fast").depth == 6


def test_cli_analyse_writes_summary_figures_and_exports(tmp_path, capsys, rpr2):
    out = tmp_path / "rpr2"
    assert main(["analyse", "rpr2", "--depth", "7", "--out", str(out), "--vtu", "--no-cache"]) == 0
    text = capsys.readouterr().out
    assert "aspects: 2" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["robot"] == "rpr2" and len(summary["aspects"]) == 2
    for name in ("joint_space", "workspace", "singular", "aspects", "workspace_section", "joint_section",
                 "basic_regions", "basic_components", "uniqueness_domains", "domains_section"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 1000
    assert (out / "workspace.vtu").exists() and (out / "joint_space.vtu").exists()
    assert (out / "summary.txt").read_text().strip() == text.split("\nfigures:")[0].strip()
    # the analysis itself is in the output folder (copied from the cache once written there)
    back = Analysis.load(out)
    assert back.summary()["aspects"] == summary["aspects"] and len(back.workspace.tree) > 0
    # the second run reads the cache and gives the same summary
    assert main(["analyse", "rpr2", "--depth", "7", "--out", str(out), "--no-figures"]) == 0
    assert json.loads((out / "summary.json").read_text())["aspects"] == summary["aspects"]


def test_the_cli_cache_is_keyed_by_the_code_too(tmp_path, monkeypatch, capsys):
    """A result cached by another analyser (another source version) is not reused: it is
    computed again (a cached five-bar result from before a fix was served after it)."""
    import analyser.io.commands as commands
    from analyser.numerics.cache import source_version

    monkeypatch.setenv("ANALYSER_CACHE", str(tmp_path / "cache"))
    args = ["analyse", "rpr2", "--depth", "5", "--no-figures", "--out", str(tmp_path / "out")]
    calls = []
    real = commands.analyse
    monkeypatch.setattr(commands, "analyse", lambda *a, **k: calls.append(1) or real(*a, **k))
    assert main(args) == 0 and main(args) == 0 and len(calls) == 1          # the second run reads the cache
    monkeypatch.setattr(commands, "source_version", lambda: source_version() + "-other")
    assert main(args) == 0 and len(calls) == 2                                # another code: computed again
    import shutil
    from pathlib import Path

    from analyser.numerics.cache import tree_hash
    copy = tmp_path / "copy"
    shutil.copytree(Path(commands.__file__).parents[1], copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert tree_hash(copy) == source_version()
    (copy / "options.py").write_text((copy / "options.py").read_text() + "\n# another line\n")
    assert tree_hash(copy) != source_version()


def test_cli_analyse_bad_section(capsys):
    assert main(["analyse", "rpr2", "--depth", "5", "--q-section", "theta=3", "--out", "/tmp/analyser-bad",
                 "--no-cache"]) == 2
    assert "section: 'theta' is not one of" in capsys.readouterr().err


def test_progress_on_request(capsys, rpr2):
    analyse(rpr2.robot, Options(depth=5, check_samples=50), progress=True)
    err = capsys.readouterr().err
    assert "workspace: level 3" in err and "joint space:" in err and "sheets:" in err and "checks:" in err
    analyse(rpr2.robot, Options(depth=5, check_samples=50), progress=False)
    assert capsys.readouterr().err == ""


def test_an_unwritable_cache_still_leaves_the_analysis_in_the_output_folder(tmp_path, monkeypatch, capsys):
    """The cache is written in a thread and the output folder copies it; where the cache cannot be
    written, the analysis is saved into the output folder directly, and the user is told."""
    from pathlib import Path

    from analyser.numerics.cache import cache_dir

    real = Analysis.save

    def save(self, folder):
        if Path(folder).is_relative_to(cache_dir()):
            raise OSError("read-only file system")
        return real(self, folder)

    monkeypatch.setattr(Analysis, "save", save)
    out = tmp_path / "out"
    assert main(["analyse", "rpr2", "--depth", "5", "--no-figures", "--no-cache", "--out", str(out)]) == 0
    assert "cache could not be written" in capsys.readouterr().err
    assert len(Analysis.load(out).aspects.aspects) == 2


def test_figures_drawn_in_a_forked_process_are_the_serial_ones(tmp_path, rpr2, monkeypatch):
    """The command line draws the domains' figures in a forked process: the same files, byte for
    byte, as drawn in one; and if that process fails, this one draws them. (On the 2-RPR at depth
    5: its 14 figures are the 3-RPR's kinds, drawn in 1.8 s instead of 3.2 s a set.)"""
    import os

    from analyser.io import forked as forking, plot

    small = analyse(rpr2.robot, Options(depth=5, check_samples=200), progress=False)
    serial = plot.figures(small, tmp_path / "serial")
    forked = plot.figures(small, tmp_path / "forked", fork=True)
    assert [p.name for p in forked] == [p.name for p in serial] and len(serial) > 10
    for a, b in zip(serial, forked):
        assert a.read_bytes() == b.read_bytes(), a.name
    parent, draw = os.getpid(), plot.domain_figures

    def fails_in_the_child(*args):
        if os.getpid() != parent:
            raise RuntimeError("a child that fails")
        return draw(*args)

    monkeypatch.setattr(plot, "domain_figures", fails_in_the_child)
    again = plot.figures(small, tmp_path / "again", fork=True)
    assert [p.name for p in again] == [p.name for p in serial] and all(p.stat().st_size > 0 for p in again)
    # a child that hangs is killed after the timeout; one that cannot be forked is not needed
    def hangs_in_the_child(*args):
        if os.getpid() != parent:
            import time
            time.sleep(60)
        return draw(*args)

    monkeypatch.setattr(plot, "domain_figures", hangs_in_the_child)
    monkeypatch.setattr(forking, "FORKED_TIMEOUT", 0.5)
    hung = plot.figures(small, tmp_path / "hung", fork=True)
    assert [p.name for p in hung] == [p.name for p in serial]

    def no_fork():
        raise OSError("Resource temporarily unavailable")

    monkeypatch.setattr(forking.os, "fork", no_fork)
    unforked = plot.figures(small, tmp_path / "unforked", fork=True)
    assert [p.name for p in unforked] == [p.name for p in serial]


def test_an_interrupt_on_the_q_side_returns_without_waiting_for_the_w_side(monkeypatch):
    """Ctrl-C while the W side still runs in its thread: `analyse` raises at once (the thread's
    job is left to end on its own), and the command ends at once with 130 though a thread is
    still busy (it does not wait for the W side's compiled loops)."""
    import subprocess
    import sys
    import threading
    import time

    import analyser.analysis as analysis_module

    release = threading.Event()

    def slow_w_side(*args):
        release.wait(60)
        raise RuntimeError("released")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(analysis_module, "_w_side", slow_w_side)
    monkeypatch.setattr(analysis_module, "carry_sheets", interrupted)
    t = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            analyse(load_robot("rpr2"), Options(depth=5), progress=False)
        assert time.monotonic() - t < 30
    finally:
        release.set()
    script = ("import threading, time, analyser.io.cli as cli\n"
              "def main():\n"
              "    threading.Thread(target=time.sleep, args=(60,)).start()   # a busy thread, not a daemon\n"
              "    return 130\n"
              "cli.main = main\n"
              "cli.run()\n")
    t = time.monotonic()
    done = subprocess.run([sys.executable, "-c", script], timeout=50)
    assert done.returncode == 130 and time.monotonic() - t < 30


def test_an_aspect_without_basic_regions_claims_no_minimum(rpr3_analysis):
    """Where an aspect holds no basic region (an analysis that found no domain, or an aspect whose
    regions all lie in specks), its line says so instead of 'exact minimum' over nothing."""
    from dataclasses import replace
    d = rpr3_analysis.domains
    first = rpr3_analysis.aspects.aspects[0].id
    emptied = replace(d, regions=tuple(x for x in d.regions if x.aspect != first),
                      uniqueness_domains=tuple(u for u in d.uniqueness_domains if u.aspect != first))
    text = replace(rpr3_analysis, domains=emptied).summary_text()
    assert f"uniqueness domains in WA{first + 1}: 0 (no basic region in this aspect)" in text
    line = next(x for x in rpr3_analysis.summary_text().splitlines() if x.startswith(f"uniqueness domains in WA{first + 1}:"))
    assert "exact minimum" in line and "no basic region" not in line


def test_progress_as_lines_for_a_log(tmp_path, capsys, monkeypatch):
    """`analyse --progress` where stderr is not a terminal (a log): plain lines, each step's start
    and end, no carriage returns; without it, no progress at all there."""
    from analyser.io import progress
    monkeypatch.setattr(progress, "LINES_EVERY", 0.0)   # every update a line
    args = ["analyse", "rpr2", "--depth", "4", "--no-figures", "--no-cache", "--out", str(tmp_path / "a")]
    assert main(args + ["--progress"]) == 0
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert "\r" not in err and "\033" not in err
    assert "analyser: workspace ..." in lines and any(x.startswith("analyser: workspace: level") for x in lines)
    assert any(x.startswith("analyser: joint space: ") and x.endswith(" s") for x in lines)
    assert any(x.startswith("analyser: checks: ") for x in lines)
    assert main(args) == 0
    assert "analyser: workspace" not in capsys.readouterr().err
    with pytest.raises(ValueError, match="progress must be"):
        progress.Progress("yes")


def test_a_minimum_over_an_adjacency_the_w_side_contradicts_is_not_claimed_exact(rpr3_analysis):
    """Where W shows two regions of an aspect adjacent that no solution tracked across g(S) crossed
    between (a five-bar of unequal links at the fast preset), or regions lie in no aspect, the
    partition's minimum is over an adjacency graph that may lack edges: above its lower bound it
    is said to be not proven, and the consistency line names the aspect (the summary had said
    'exact minimum' for 4 uniqueness domains where the fine preset finds 2)."""
    from dataclasses import replace
    d = rpr3_analysis.domains
    a = rpr3_analysis.aspects.aspects[0].id
    mine = [r.id for r in d.regions if r.aspect == a][:2]
    held = len([u for u in d.uniqueness_domains if u.aspect == a])
    below = tuple(b - 1 if k == a else b for k, b in enumerate(d.lower_bound))   # as if above its bound
    seen = replace(d, lower_bound=below, disagreements=d.disagreements + (
        {"kind": "adjacency_only_on_w_side", "pairs": [mine], "faces": [3]},))
    text = replace(rpr3_analysis, domains=seen).summary_text()
    line = next(x for x in text.splitlines() if x.startswith(f"uniqueness domains in WA{a + 1}:"))
    assert "exact minimum" not in line and "not proven: 1 pair of its regions adjacent in W" in line
    assert text.splitlines()[-1].endswith(f"not resolved at this depth: the uniqueness domains in WA{a + 1} "
                                          "(a finer preset)")
    assert f"uniqueness domains in WA{a + 1}: {held} (lower bound {held - 1}, not met" in line
    unseen = replace(rpr3_analysis, domains=replace(d, lower_bound=below)).summary_text()
    assert f"(lower bound {held - 1}, not met; exact minimum)" in unseen and "not resolved" not in unseen


def test_regions_in_no_aspect_leave_every_aspects_minimum_unproven(rpr3_analysis):
    """A basic region whose solutions lie in no aspect found (an aspect too thin for W's leaves:
    a five-bar of unequal links at the default preset, whose third aspect the fine preset finds)
    may belong to any aspect: no aspect's count is claimed exact, even at its lower bound."""
    from dataclasses import replace
    d = rpr3_analysis.domains
    lost = replace(d.regions[0], aspect=-1)
    text = replace(rpr3_analysis, domains=replace(d, regions=(lost,) + d.regions[1:])).summary_text()
    lines = [x for x in text.splitlines() if x.startswith("uniqueness domains in WA")]
    assert lines and all("exact minimum" not in x and f"1 basic region over D{lost.domain} in no aspect" in x
                         for x in lines)
    assert "not resolved at this depth: 1 basic region in no aspect and the uniqueness domains in" in text
