"""The interactive 3-D view of a report: labelled sets of a 3-D tree as a decimated voxel mesh.

The tree's leaves are resampled on a regular grid of R^3 cells (the label of the leaf holding
each cell's centre); the faces between cells of different labels (or a label and nothing)
make the mesh, one face on each labelled side, so that hiding a label shows its neighbours'
faces behind it. R is the largest of (64, 48, 40, 32, 24) whose mesh stays within a face
budget (a canvas redraws ~40 000 faces at interactive rates). The page's script
(view3d.js, no library) rotates and shades them; the data is a JSON block with the faces
packed as base64 bytes: cell indices (uint8 x 3), kind = 2 * axis + (normal along +axis)
(uint8), label (uint16).
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np

from .html import esc

__all__ = ["voxel_faces", "view3d_html", "VIEW3D_JS"]

VIEW3D_JS = (Path(__file__).with_name("view3d.js")).read_text()
RESOLUTIONS = (64, 48, 40, 32, 24)
MAX_FACES = 40_000


def _grid_labels(tree, labels: np.ndarray, res: int) -> np.ndarray:
    """(res, res, res) label of the leaf holding each grid cell's centre (-1: none)."""
    axes = [tree.lo[i] + (np.arange(res) + 0.5) * (tree.hi[i] - tree.lo[i]) / res for i in range(3)]
    P = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    leaf = tree.locate(P)
    return np.where(leaf >= 0, labels[np.maximum(leaf, 0)], -1).reshape(res, res, res)


def voxel_faces(grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The boundary faces of the labelled cells of a 3-D grid (labels >= 0; -1 is empty).

    Returns (cells (F, 3) int, kind (F,) int = 2 * axis + (normal along +axis), label (F,)):
    one face per labelled cell side whose neighbour has another label or lies outside.

    Examples
    --------
    >>> g = -np.ones((3, 3, 3), int); g[1, 1, 1] = 0
    >>> len(voxel_faces(g)[0])      # one cube: six faces
    6
    """
    cells, kinds, labels = [], [], []
    for axis in range(3):
        pad = [(1, 1) if k == axis else (0, 0) for k in range(3)]
        p = np.pad(grid, pad, constant_values=-1)
        n = grid.shape[axis]
        before, after = np.take(p, np.arange(n + 1), axis=axis), np.take(p, np.arange(1, n + 2), axis=axis)
        differ = before != after
        for owner, plus, shift in ((before, 1, -1), (after, 0, 0)):
            idx = np.argwhere(differ & (owner >= 0))
            lab = owner[tuple(idx.T)]
            idx[:, axis] += shift
            cells.append(idx)
            kinds.append(np.full(len(idx), 2 * axis + plus))
            labels.append(lab)
    return np.concatenate(cells), np.concatenate(kinds), np.concatenate(labels)


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode()


def _layer(tree, labels: np.ndarray, names: dict[int, str], colours: dict[int, str], title: str,
           max_faces: int) -> dict:
    """One layer of the view: the faces of the labels in ``names`` at the finest resolution in budget."""
    ids = np.array(sorted(names), dtype=np.int64)
    compact = np.full(int(max(labels.max(initial=-1), ids.max(initial=-1))) + 2, -1, dtype=np.int64)
    compact[ids] = np.arange(len(ids))
    lab = np.where(labels >= 0, compact[np.clip(labels, 0, len(compact) - 1)], -1)
    for res in RESOLUTIONS:
        cells, kind, face_label = voxel_faces(_grid_labels(tree, lab, res))
        if len(kind) <= max_faces:
            break
    return {"title": title, "res": res, "cells": _b64(cells.astype(np.uint8)), "kind": _b64(kind.astype(np.uint8)),
            "label": _b64(face_label.astype("<u2")), "faces": int(len(kind)),
            "legend": [{"name": names[i], "colour": colours[i]} for i in ids]}


def view3d_html(tree, layers: list[tuple[str, str, np.ndarray, dict[int, str], dict[int, str]]],
                axis_names: list[str], max_faces: int = MAX_FACES) -> str:
    """The view's HTML: a canvas, a layer selector, a legend and the data (`VIEW3D_JS`, the
    script that draws it, goes at the end of the page).

    ``layers`` : (key, title, labels per leaf, {label: name}, {label: colour}), the first shown first.
    """
    data = {"axes": axis_names[:3], "bounds": [[float(tree.lo[i]), float(tree.hi[i])] for i in range(3)],
            "layers": {key: _layer(tree, np.asarray(labels), names, colours, title, max_faces)
                       for key, title, labels, names, colours in layers},
            "initial": layers[0][0]}
    faces = ", ".join(f"{v['title']}: {v['faces']:,} faces on a {v['res']}³ grid" for v in data["layers"].values())
    payload = json.dumps(data).replace("</", "<\\/")
    return ('<div class="view3d"><div><label>colour by <select id="view3d-layer"></select></label> '
            f'<span class="note">drag to rotate, wheel to zoom, untick a label to see behind it ({esc(faces)})</span></div>'
            '<div style="display:flex;gap:12px;align-items:flex-start">'
            '<canvas id="view3d-canvas" width="760" height="620" style="border:1px solid #e6e8ee;background:#fff;'
            'touch-action:none;cursor:grab"></canvas>'
            '<div id="view3d-legend" style="max-height:620px;overflow:auto;font-size:0.85em;'
            'display:flex;flex-direction:column"></div></div>'
            '<style>.swatch{display:inline-block;width:11px;height:11px;margin:0 5px;border:1px solid #889}</style>'
            f'<script type="application/json" id="view3d-data">{payload}</script></div>')
