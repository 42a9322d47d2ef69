"""The 2^n-tree against a brute-force dense grid: the same classification, the same face
adjacency (periodic seams included), point location, volumes, and grid compression."""

import itertools

import numpy as np
import pytest

from analyser import load_robot
from analyser.sets.tree import Tree, build_tree, tree_from_grid
from analyser.sets.workspace import build_workspace


def ball_classifier(centre, radius):
    """A classifier deciding cells wholly inside or outside a ball: an isotone test."""
    centre = np.asarray(centre)

    def classify(lo, hi, level, final):
        near = np.clip(centre, lo, hi)
        far = np.where(np.abs(lo - centre) > np.abs(hi - centre), lo, hi)
        dmin = np.linalg.norm(near - centre, axis=1)
        dmax = np.linalg.norm(far - centre, axis=1)
        cls = np.where(dmax < radius, 1, np.where(dmin > radius, 0, 2)).astype(np.int8)
        return {"cls": cls}, cls != 2

    return classify


def dense_cells(tree: Tree) -> np.ndarray:
    """The leaf of every cell of the dense grid at the tree's depth, as an n-D array."""
    D, n = tree.depth, tree.n
    owner = np.full((1 << D,) * n, -1, dtype=np.int64)
    for k in range(len(tree)):
        s = 1 << (D - tree.level[k])
        sl = tuple(slice(c * s, (c + 1) * s) for c in tree.coords[k])
        owner[sl] = k
    return owner


def dense_adjacency(owner: np.ndarray, periodic, with_axes=False) -> set:
    """Pairs of leaves whose cells touch (i < j), with the axis of the face if ``with_axes``."""
    pairs = set()
    for axis, per in enumerate(periodic):
        a = owner
        b = np.roll(owner, -1, axis=axis)
        if not per:  # drop the wrap-around face
            sl = [slice(None)] * owner.ndim
            sl[axis] = slice(0, owner.shape[axis] - 1)
            a, b = a[tuple(sl)], b[tuple(sl)]
        diff = a != b
        for u, v in zip(a[diff], b[diff]):
            pairs.add((min(u, v), max(u, v)) + ((axis,) if with_axes else ()))
    return pairs


def assert_adjacency(tree, owner, periodic):
    """The tree's adjacency is the dense grid's, each pair once, i < j, with its face's axis."""
    i, j, ax = tree.adjacency()
    assert (i < j).all() and len(set(zip(i.tolist(), j.tolist()))) == len(i)
    assert set(zip(i.tolist(), j.tolist(), ax.tolist())) == dense_adjacency(owner, periodic, with_axes=True)


def dense_classes(lo, hi, periodic, classify, depth) -> np.ndarray:
    n = len(lo)
    idx = np.array(list(itertools.product(range(1 << depth), repeat=n)))
    w = (np.asarray(hi) - np.asarray(lo)) / (1 << depth)
    labels, _ = classify(lo + idx * w, lo + (idx + 1) * w, depth, True)
    return labels["cls"].reshape((1 << depth,) * n)


@pytest.mark.parametrize("n, periodic, depth", [(2, (False, True), 5), (3, (False, False, True), 4),
                                                (3, (True, False, False), 4), (2, (True, True), 1), (2, (True, False), 2)])
def test_tree_equals_the_dense_grid(n, periodic, depth):
    """Depths 1 and 2: leaves two cells wide along a periodic axis, whose two faces meet one leaf."""
    lo, hi = np.zeros(n), np.array([2.0, 1.0, 1.5][:n])
    classify = ball_classifier(np.array([0.3, 0.05, 0.7][:n]), 0.45)   # crosses the seams at 0
    tree, labels = build_tree(lo, hi, periodic, classify, depth)
    owner = dense_cells(tree)
    assert (owner >= 0).all()
    np.testing.assert_array_equal(labels["cls"][owner], dense_classes(lo, hi, periodic, classify, depth))
    assert_adjacency(tree, owner, periodic)
    assert depth <= 2 or len(tree) < (1 << depth) ** n


def test_workspace_tree_equals_the_dense_grid():
    """rpr3's workspace classifier at depth 4 (natural enclosures: an isotone test), phi periodic."""
    from analyser import compile_robot
    robot = load_robot("rpr3")
    ws = build_workspace(compile_robot(robot), depth=4, min_depth=0, mean_value=False)
    owner = dense_cells(ws.tree)
    # the dense grid classified cell by cell with the same enclosures
    dense = build_workspace(compile_robot(robot), depth=4, min_depth=4, mean_value=False)
    dense_owner = dense_cells(dense.tree)
    np.testing.assert_array_equal(ws.cls[owner], dense.cls[dense_owner])
    assert_adjacency(ws.tree, owner, (False, False, True))
    i, j, _ = ws.tree.adjacency()
    seam = [(a, b) for a, b in zip(i, j) if {ws.tree.coords[a, 2] * 2 ** (4 - ws.tree.level[a]),
                                              ws.tree.coords[b, 2] * 2 ** (4 - ws.tree.level[b])} >= {0}
            and abs(ws.tree.centres([a])[0, 2] - ws.tree.centres([b])[0, 2]) > np.pi]
    assert seam, "no adjacency across the phi = +-pi seam"


def test_locate_and_volumes():
    rng = np.random.default_rng(0)
    tree, _ = build_tree([0, -1, 0], [1, 1, 2 * np.pi], (False, False, True),
                         ball_classifier([0.5, 0.0, 0.1], 0.6), 5)
    assert np.isclose(tree.volumes().sum(), 2 * 2 * np.pi)
    p = rng.uniform([0, -1, -10], [1, 1, 10], size=(5000, 3))
    leaf = tree.locate(p)
    assert (leaf >= 0).all()
    lo, hi = tree.bounds(leaf)
    wrapped = p.copy()
    wrapped[:, 2] %= 2 * np.pi
    assert np.all((wrapped >= lo - 1e-12) & (wrapped <= hi + 1e-12))
    assert (tree.locate(np.array([[2.0, 0.0, 0.0], [0.5, -1.5, 0.0]])) == -1).all()


def test_tree_from_grid_round_trip():
    rng = np.random.default_rng(1)
    grid = np.zeros((16, 16, 16), dtype=np.int8)
    grid[4:8, 0:8, 8:16] = 1
    grid[tuple(rng.integers(0, 16, size=(3, 20)))] = 2
    tree, label = tree_from_grid([0, 0, 0], [1, 1, 1], (False,) * 3, grid)
    np.testing.assert_array_equal(label[dense_cells(tree)], grid)
    assert len(tree) < grid.size / 4
    assert np.isclose(tree.volumes().sum(), 1.0)


@pytest.mark.parametrize("n, D", [(1, 6), (2, 5), (3, 4), (4, 3)])
def test_tree_from_grid_in_c_equals_numpy(monkeypatch, n, D):
    """The compiled compression gives the numpy one's leaves, order and labels (blocky grids with
    random specks, the all-uniform grid, and a grid of distinct cells)."""
    import analyser.sets.tree as tree_module
    from analyser.sets.volumes_c import library
    if library() is None:
        pytest.skip("no C compiler")
    rng = np.random.default_rng(n)
    side = 1 << D
    blocky = np.kron(rng.integers(-1, 3, size=(2,) * n), np.ones((side // 2,) * n, dtype=np.int64))
    blocky[tuple(rng.integers(0, side, size=(n, 5)))] = 7
    grids = [blocky.astype(np.int32), np.full((side,) * n, 3, dtype=np.int16),
             np.arange(side ** n, dtype=np.int32).reshape((side,) * n)]
    for grid in grids:
        periodic = (True,) + (False,) * (n - 1)
        fast, lab_fast = tree_from_grid(np.zeros(n), np.ones(n), periodic, grid)
        with monkeypatch.context() as m:
            m.setattr(tree_module, "compress_grid", lambda g: None)
            slow, lab_slow = tree_from_grid(np.zeros(n), np.ones(n), periodic, grid)
        np.testing.assert_array_equal(fast.level, slow.level)
        np.testing.assert_array_equal(fast.coords, slow.coords)
        np.testing.assert_array_equal(lab_fast, lab_slow)
        assert lab_fast.dtype == grid.dtype and fast.periodic == slow.periodic
        np.testing.assert_array_equal(lab_fast[dense_cells(fast)], grid)


def test_compress_grid_more_leaves_than_its_first_guess():
    """A grid of distinct cells has a leaf per cell: more than the first buffer holds (a second pass)."""
    from analyser.sets.volumes_c import compress_grid
    grid = np.arange(1 << 18, dtype=np.int32).reshape(512, 512)
    out = compress_grid(grid)
    if out is None:
        pytest.skip("no C compiler")
    level, coords, label = out
    assert len(level) == grid.size and (level == 9).all()
    np.testing.assert_array_equal(label, grid[coords[:, 0], coords[:, 1]])


def test_save_and_reload():
    tree, _ = build_tree([0, 0], [1, 1], (False, True), ball_classifier([0.5, 0.5], 0.3), 4)
    again = Tree.from_arrays(tree.arrays("t_"), "t_")
    np.testing.assert_array_equal(again.coords, tree.coords)
    np.testing.assert_array_equal(again.level, tree.level)
    assert again.periodic == tree.periodic


def test_leaf_graph_as_networkx():
    from analyser.sets.graph import leaf_graph
    tree, labels = build_tree([0, 0], [1, 1], (False, True), ball_classifier([0.5, 0.1], 0.3), 4)
    G = leaf_graph(tree, cls=labels["cls"])
    i, j, _ = tree.adjacency()
    assert G.number_of_nodes() == len(tree) and G.number_of_edges() == len(i)
    assert {d["cls"] for _, d in G.nodes(data=True)} == set(labels["cls"].tolist())
    assert abs(sum(d["volume"] for _, d in G.nodes(data=True)) - 1.0) < 1e-12


def test_adjacency_within_a_subset():
    tree, labels = build_tree([0, 0, 0], [1, 1, 1], (True, False, False), ball_classifier([0.1, 0.5, 0.5], 0.35), 5)
    members = labels["cls"] != 0
    i, j, _ = tree.adjacency()
    full = {(a, b) for a, b in zip(i.tolist(), j.tolist()) if members[a] and members[b]}
    si, sj, _ = tree.adjacency_within(members)
    assert set(zip(si.tolist(), sj.tolist())) == full
