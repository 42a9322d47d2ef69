"""Figures of a sweep's table (PNG, matplotlib): each quantity against the swept parameters.

One parameter: a line per quantity, a line per count k for the per-count quantities
(joint-space domains with k DKM solutions, share of the joint box with k solutions).
Two parameters: a heat map per quantity (per count k: one heat map each). More than two:
heat maps over the first two, one set of figures per value of the others. Failed designs
are left blank (lines) or grey (heat maps) and marked with a red x. A parameter given one
value is no axis: its value goes in the titles.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from ..numerics.cache import atomic_write_bytes  # noqa: E402
from ..study.table import QUANTITIES, SweepTable, count_columns  # noqa: E402
from .report_figures import png  # noqa: E402

__all__ = ["sweep_figures"]


def _axis(values: list) -> tuple[np.ndarray, list[str] | None]:
    """Positions of parameter values: the numbers themselves, or 0, 1, ... with tick labels."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=float), None
    return np.arange(len(values), dtype=float), [str(v) for v in values]


def _unique(values) -> list:
    out = []
    for v in values:
        if v not in out:
            out.append(v)
    return sorted(out, key=lambda v: (0, v, "") if isinstance(v, (int, float)) else (1, 0, str(v)))


def _series(table: SweepTable, rows: list[dict]) -> list[tuple[str, str, list[tuple[str, str]]]]:
    """(file stem, title, [(column, legend)]) per quantity present in the table."""
    cols = table.columns
    out = []
    for name, label, per_count in QUANTITIES:
        if per_count:
            series = [(c, f"k = {k}") for k, c in count_columns(cols, name)]
        else:
            series = [(name, "")] if name in cols else []
        if series:
            out.append((name, label, series))
    return out


def _number(table: SweepTable, row: dict, column: str) -> float:
    v = table.value(row, column)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def _lines(table: SweepTable, rows: list[dict], param: str, title: str, series, suffix: str) -> bytes:
    values = [r[param] for r in rows]
    x, ticks = _axis(values)
    order = np.argsort(x, kind="stable")
    fig, ax = plt.subplots(figsize=(5.2, 3.4), constrained_layout=True)
    for column, legend in series:
        y = np.array([_number(table, rows[i], column) for i in order])
        ax.plot(x[order], y, "o-", ms=3.5, lw=1.4, label=legend or None)
    failed = [i for i in order if rows[i]["status"] != "done"]
    if failed:
        ax.plot(x[failed], np.zeros(len(failed)), "x", color="#d62728", ms=8, mew=2, label="failed",
                transform=ax.get_xaxis_transform())
    if all(float(_number(table, r, c)).is_integer() for r in rows for c, _ in series
           if not math.isnan(_number(table, r, c))):
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    finite = [v for c, _ in series for r in rows if not math.isnan(v := _number(table, r, c))]
    if finite and min(finite) == max(finite):  # a constant: one unit either side, not a zoom on nothing
        ax.set_ylim(min(finite) - 1, max(finite) + 1)
    if ticks:
        ax.set_xticks(x, ticks)
    ax.set_xlabel(param)
    ax.set_title(title + suffix, fontsize=10)
    ax.grid(alpha=0.3)
    if any(legend for _, legend in series) or failed:
        ax.legend(fontsize=7)
    return png(fig)


def _heat_maps(table: SweepTable, rows: list[dict], px: str, py: str, title: str, series, suffix: str) -> bytes:
    xs, ys = _unique(r[px] for r in rows), _unique(r[py] for r in rows)
    fig, axes = plt.subplots(1, len(series), figsize=(4.3 * len(series) + 0.3, 3.6), squeeze=False,
                             constrained_layout=True)
    for ax, (column, legend) in zip(axes[0], series):
        z = np.full((len(ys), len(xs)), np.nan)
        failed = []
        for r in rows:
            i, j = ys.index(r[py]), xs.index(r[px])
            z[i, j] = _number(table, r, column)
            if r["status"] != "done":
                failed.append((j, i))
        ax.set_facecolor("#c8c8c8")
        im = ax.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", cmap="viridis",
                       extent=(-0.5, len(xs) - 0.5, -0.5, len(ys) - 0.5))
        if failed:
            ax.plot(*zip(*failed), "x", color="#d62728", ms=9, mew=2)
        if len(xs) * len(ys) <= 64:
            for i in range(len(ys)):
                for j in range(len(xs)):
                    if not math.isnan(z[i, j]):
                        ax.text(j, i, f"{z[i, j]:.3g}", ha="center", va="center", fontsize=6, color="w")
        ax.set_xticks(range(len(xs)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xs], fontsize=7,
                      rotation=45 if len(xs) > 6 else 0)
        ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v) for v in ys], fontsize=7)
        ax.set_xlabel(px)
        ax.set_ylabel(py)
        ax.set_title(legend or title, fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.85)
    if any(legend for _, legend in series):
        fig.suptitle(title + suffix, fontsize=10)
    elif suffix:
        axes[0][0].set_title(title + suffix, fontsize=9)
    return png(fig)


def sweep_figures(table: SweepTable, folder: str | Path) -> list[tuple[str, Path]]:
    """Write the figures of ``table`` into ``folder``; returns [(caption, path)]."""
    folder = Path(folder)
    values = {p: _unique(r[p] for r in table.rows) for p in table.params}
    params = [p for p in table.params if len(values[p]) > 1]          # the swept axes
    constant = "".join(f", {p} = {values[p][0]}" for p in table.params if len(values[p]) == 1)
    for old in folder.glob("*.png"):  # figures of an earlier grid
        old.unlink()
    if not params:
        return []
    rest = params[2:]
    out = []
    for combo in itertools.product(*(values[p] for p in rest)):
        fixed = dict(zip(rest, combo))
        rows = [r for r in table.rows if all(r[p] == v for p, v in fixed.items())]
        if not rows:
            continue
        suffix = "".join(f", {p} = {v}" for p, v in fixed.items()) + constant
        stem_suffix = "".join(f"_{p}={v}" for p, v in fixed.items())
        for stem, title, series in _series(table, rows):
            if len(params) == 1:
                data = _lines(table, rows, params[0], title, series, suffix)
            else:
                data = _heat_maps(table, rows, params[0], params[1], title, series, suffix)
            path = folder / f"{stem}{stem_suffix}.png"
            atomic_write_bytes(path, data)
            out.append((title + suffix, path))
    return out
