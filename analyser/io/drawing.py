"""Drawing the manipulator: its assembly modes (the paper's Figure 7) and frames along a path.

A robot file may declare drawing points (`Robot.drawing`): the base joints (numbers), the
platform joints (expressions of the pose), the legs joining them and the platform's
edges. Robots without them get a clear message.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import sympy as sp  # noqa: E402

from ..model.errors import InputError  # noqa: E402

__all__ = ["platform_points", "draw_assembly_modes", "draw_frames"]

SIGN_COLOURS = {1: "#3b75af", -1: "#ef8636", 0: "#202020"}


def _require(robot):
    if robot.drawing is None:
        raise InputError(f"robot {robot.name!r} declares no drawing points: add drawing={{'base': ..., "
                         "'platform': ..., 'legs': ...} to its make() to draw it")
    return robot.drawing


def platform_points(robot, X: np.ndarray) -> np.ndarray:
    """The platform's drawing points at poses X (N, n): (N, P, d)."""
    d = _require(robot)
    f = sp.lambdify([robot.pose], [list(p) for p in d["platform"]], "numpy")
    X = np.atleast_2d(X)
    out = np.array([np.array(f(x), dtype=float) for x in X])
    return out.reshape(len(X), len(d["platform"]), -1)


def _draw(ax, robot, X, colour, three):
    d = robot.drawing
    base = np.array(d["base"])
    plat = platform_points(robot, X)[0]
    for a, b in d["legs"]:
        ax.plot(*[[base[a, k], plat[b, k]] for k in range(base.shape[1])], color="#555555", lw=1.2)
    for a, b in d["platform_edges"]:
        ax.plot(*[[plat[a, k], plat[b, k]] for k in range(plat.shape[1])], color=colour, lw=2.5)
    ax.scatter(*base.T, color="k", s=18, marker="s")
    ax.scatter(*plat.T, color=colour, s=18)
    if not three:
        ax.set_aspect("equal")


def draw_assembly_modes(robot, result, file: str | Path) -> Path:
    """Every real DKM solution of one joint vector, coloured by the sign of det A (its aspect)."""
    _require(robot)
    k = max(len(result), 1)
    three = len(robot.drawing["base"][0]) == 3
    cols = min(k, 3)
    rows = -(-k // cols)
    fig = plt.figure(figsize=(4 * cols, 4 * rows))
    for i, (X, det) in enumerate(zip(result.poses, result.det_A)):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d" if three else None)
        sign = int(np.sign(det))
        _draw(ax, robot, X, SIGN_COLOURS[sign], three)
        ax.set_title(f"{i + 1}: det A {'>' if sign > 0 else '<'} 0\n"
                     + ", ".join(f"{s.name} = {v:.3f}" for s, v in zip(robot.pose, X)), fontsize=8)
    if len(result) == 0:
        fig.text(0.5, 0.5, "no real solution", ha="center")
    fig.suptitle(f"{robot.name}: assembly modes at q = ({', '.join(f'{v:g}' for v in result.q)})")
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)
    return Path(file)


def draw_frames(robot, poses: np.ndarray, sign: int, file: str | Path, frames: int = 8) -> Path:
    """The manipulator at ``frames`` poses evenly spaced along a path (a strip of frames)."""
    _require(robot)
    three = len(robot.drawing["base"][0]) == 3
    idx = np.linspace(0, len(poses) - 1, frames).round().astype(int)
    fig = plt.figure(figsize=(3 * frames, 3.4))
    for k, i in enumerate(idx):
        ax = fig.add_subplot(1, frames, k + 1, projection="3d" if three else None)
        _draw(ax, robot, poses[i], SIGN_COLOURS[sign], three)
        ax.set_title(f"t = {i / max(len(poses) - 1, 1):.2f}", fontsize=8)
    fig.tight_layout()
    fig.savefig(file, dpi=90)
    plt.close(fig)
    return Path(file)
