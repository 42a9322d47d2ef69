"""Shared fixtures: compiled kinematics of the shipped robots and analyses, built once per test session.

The session uses its own cache folder, so the suite also checks the path from a clean
machine: code generation, compilation and the start solutions of the homotopy.
"""

import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("ANALYSER_CACHE", tempfile.mkdtemp(prefix="analyser-test-cache-"))
sys.path.insert(0, str(Path(__file__).parent))  # the oracles beside the tests

import pytest  # noqa: E402

from analyser import Options, analyse, compile_robot, load_robot  # noqa: E402


@pytest.fixture(scope="session")
def rpr3():
    return compile_robot(load_robot("rpr3"))


@pytest.fixture(scope="session")
def rpr3_mirrored():
    return compile_robot(load_robot("rpr3", mirrored=True))


@pytest.fixture(scope="session")
def rpr2():
    return compile_robot(load_robot("rpr2"))


@pytest.fixture(scope="session")
def rpr3_fast(rpr3):
    """The analysis of the 3-RPR at the fast preset (depth 6; about 20 s)."""
    return analyse(rpr3.robot, Options(depth=6), progress=False)


@pytest.fixture(scope="session")
def rpr3_default(rpr3):
    """The analysis of the 3-RPR at the default preset (depth 7), the one the README reports."""
    return analyse(rpr3.robot, Options(), progress=False)


@pytest.fixture(scope="session")
def rpr3_unsquared():
    """The 3-RPR with its leg equations unsquared (tests/robots/rpr3_unsquared.py)."""
    return compile_robot(load_robot(Path(__file__).parent / "robots" / "rpr3_unsquared.py"))
