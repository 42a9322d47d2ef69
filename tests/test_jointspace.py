"""The two-level joint grid against a dense reference: the same domains (components of the box
minus the band, by scipy.ndimage on the full fine grid), the same cell labels, volumes that add
up, and points located in the right domain."""

import numpy as np
import pytest
from scipy import ndimage

from analyser.sets.jointspace import build_domains
from analyser.sets.tree import morton


def _band_of_shells(n, fine, radii, width):
    """Fine cells within ``width`` of spheres of the given radii about the box's centre (unit box)."""
    res = 1 << fine
    c = (np.stack(np.meshgrid(*[np.arange(res)] * n, indexing="ij"), -1) + 0.5) / res
    r = np.linalg.norm(c - 0.5, axis=-1)
    band = np.zeros(r.shape, dtype=bool)
    for R in radii:
        band |= np.abs(r - R) < width
    return band


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("n, fine", [(2, 7), (3, 6)])
def test_domains_equal_the_dense_components(n, fine, compiled, monkeypatch):
    """With the blocks labelled and relabelled in C and by numpy (ndimage, gathers: no compiler)."""
    import analyser.sets.jointspace as jointspace_module

    relabelled = []
    if not compiled:
        monkeypatch.setattr(jointspace_module, "band_blocks", lambda *a: None)
        monkeypatch.setattr(jointspace_module, "relabel", lambda *a: False)
    else:
        c_relabel = jointspace_module.relabel

        def spy(a, lut):
            relabelled.append(c_relabel(a, lut))
            return relabelled[-1]
        monkeypatch.setattr(jointspace_module, "relabel", spy)
    band = _band_of_shells(n, fine, radii=(0.17, 0.3, 0.41), width=0.012 if n == 3 else 0.006)
    # a sliver between two close shells, and a gap that joins two shells' sides
    coords = np.argwhere(band)
    keys = np.sort(morton(coords, fine))
    js = build_domains(keys, np.zeros(n), np.ones(n), fine)
    ref, count = ndimage.label(~band, structure=ndimage.generate_binary_structure(n, 1))
    assert js.n_domains == count
    # every fine cell: the same partition (ids may differ)
    res = 1 << fine
    centres = (np.stack(np.meshgrid(*[np.arange(res)] * n, indexing="ij"), -1).reshape(-1, n) + 0.5) / res
    got = js.locate(centres)
    want = ref.ravel() - 1
    assert ((got < 0) == (want < 0)).all()
    pairs = np.unique(np.stack([got[want >= 0], want[want >= 0]], axis=1), axis=0)
    assert len(pairs) == count                                       # a bijection of the labels
    cell = 1.0 / res ** n
    assert np.isclose(js.clean_volumes.sum() + js.band_volume(), 1.0)
    np.testing.assert_allclose(np.sort(js.clean_volumes), np.sort(np.bincount(want[want >= 0]) * cell))
    assert js.clean_volumes.sum() < js.territory_volumes.sum() <= 1.0 + 1e-12
    from analyser.sets.volumes_c import library
    if compiled and library() is not None:
        assert relabelled == [True, True]            # the coarse and the fine labels, in place in C


@pytest.mark.parametrize("n, fine", [(2, 7), (3, 6)])
def test_the_sheets_graph_built_before_a_join_is_the_joined_ones_relabelled(n, fine):
    """The clean coarse cells' tree and adjacency, built before domains are joined and relabelled
    after (as the analysis does beside the necks), equal those built after the join, where thin
    domains (no clean coarse cell) get their fine cells too."""
    from analyser.sets.jointspace import JointSpace
    from analyser.sets.sheets import _node_tree, clean_cells

    band = _band_of_shells(n, fine, radii=(0.17, 0.3, 0.41), width=0.012 if n == 3 else 0.006)
    rng = np.random.default_rng(n)
    corner = (slice(0, 1 << (fine - 2)),) * n                     # a speckled corner: thin domains
    band[corner] |= rng.random(band[corner].shape) < 0.6
    keys = np.sort(morton(np.argwhere(band), fine))
    js = build_domains(keys, np.zeros(n), np.ones(n), fine)
    lut = rng.integers(0, max(2, js.n_domains // 2), js.n_domains)      # random joins, many to one
    lut = np.unique(lut, return_inverse=True)[1]
    table = np.concatenate([lut, [-1]]).astype(np.int32)
    joined = JointSpace(lo=js.lo, hi=js.hi, coarse=js.coarse, fine=js.fine, coarse_domain=table[js.coarse_domain],
                        blocks=js.blocks, block_domain=table[js.block_domain], counts=np.zeros(lut.max() + 1, int),
                        count_disagreements=np.zeros(lut.max() + 1, int), periodic=js.periodic)
    nodes, dom = clean_cells(js)
    before = (nodes, np.where(dom >= 0, lut[np.maximum(dom, 0)], dom))
    kept = np.arange(joined.n_domains)
    has_coarse = np.isin(kept, before[1])
    for domains in (kept[has_coarse], kept):               # without, then with thin domains
        got, want = _node_tree(joined, domains, clean=before), _node_tree(joined, domains)
        np.testing.assert_array_equal(got[0].level, want[0].level)
        np.testing.assert_array_equal(got[0].coords, want[0].coords)
        np.testing.assert_array_equal(got[1], want[1])
        for a, b in zip(got[0].adjacency(), want[0].adjacency()):
            np.testing.assert_array_equal(a, b)
    assert not has_coarse.all()                            # thin domains were there


@pytest.mark.parametrize("n, fine", [(1, 9), (2, 6), (3, 5), (4, 4)])
def test_blocks_labelled_in_c_as_by_ndimage(n, fine, monkeypatch):
    """The mixed blocks and their clean cells' components, from random bands (a few cells to most
    of the box): the same arrays, numbering included, in C as by ndimage over the stacked blocks."""
    import analyser.sets.jointspace as jointspace_module

    rng = np.random.default_rng(n)
    for density in (0.002, 0.05, 0.4, 0.9):
        cells = np.flatnonzero(rng.random(1 << (n * fine)) < density)
        s_lev = min(jointspace_module.block_levels(n), fine)
        c_path = jointspace_module._labelled_blocks(cells, n, fine - s_lev, fine)
        with monkeypatch.context() as m:
            m.setattr(jointspace_module, "band_blocks", lambda *a: None)
            numpy_path = jointspace_module._labelled_blocks(cells, n, fine - s_lev, fine)
        np.testing.assert_array_equal(c_path[0], numpy_path[0])
        np.testing.assert_array_equal(c_path[1], numpy_path[1])
        assert c_path[2] == numpy_path[2] and c_path[1].max(initial=0) == c_path[2]


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("n, fine", [(2, 7), (3, 6)])
def test_territories_share_each_band_cell_among_its_clean_neighbours_in_its_block(n, fine, compiled, monkeypatch):
    """Each band cell's volume goes in equal parts to the domains of its clean face neighbours
    within its block (the two-level grid's mixed coarse cell): against a plain loop over the
    band cells of the dense grid, with the C counting and with numpy's (no compiler)."""
    import analyser.sets.jointspace as jointspace_module

    if not compiled:
        monkeypatch.setattr(jointspace_module, "band_shares", lambda *a: None)
        monkeypatch.setattr(jointspace_module, "count_labels", lambda *a: None)
    band = _band_of_shells(n, fine, radii=(0.17, 0.3, 0.41), width=0.012 if n == 3 else 0.006)
    js = build_domains(np.sort(morton(np.argwhere(band), fine)), np.zeros(n), np.ones(n), fine)
    res, s = 1 << fine, js.sub
    centres = (np.stack(np.meshgrid(*[np.arange(res)] * n, indexing="ij"), -1).reshape(-1, n) + 0.5) / res
    label = js.locate(centres).reshape((res,) * n)
    want = np.zeros(js.n_domains)
    for cell in np.argwhere(band):
        near = []
        for axis in range(n):
            for step in (-1, 1):
                other = cell.copy()
                other[axis] += step
                if other[axis] // s == cell[axis] // s and 0 <= other[axis] < res and label[tuple(other)] >= 0:
                    near.append(label[tuple(other)])
        for d in near:
            want[d] += 1 / len(near)
    np.testing.assert_allclose(js.territory_volumes, js.clean_volumes + want / res ** n, rtol=1e-12, atol=1e-15)
    clean = np.bincount(label[label >= 0], minlength=js.n_domains) / res ** n
    np.testing.assert_allclose(js.clean_volumes, clean, rtol=1e-12)


def test_points_outside_the_box_are_outside():
    js = build_domains(np.array([0], dtype=np.int64), np.zeros(2), np.ones(2), 5)
    assert js.locate(np.array([[-0.1, 0.5], [0.5, 1.2], [0.5, 0.5]])).tolist() == [-2, -2, 0]


def test_the_label_pyramid_holds_the_one_domain_of_each_cells_coarse_cells():
    """Level L of the pyramid: the domain of a cell whose coarse cells are all clean and of one
    domain, else -1 (against the coarse grid's blocks taken directly)."""
    from analyser.sets.raster_c import label_pyramid

    band = _band_of_shells(3, 6, radii=(0.17, 0.3, 0.41), width=0.012)
    js = build_domains(np.sort(morton(np.argwhere(band), 6)), np.zeros(3), np.ones(3), 6)
    labels, offsets = label_pyramid(js)
    C = js.coarse
    grid = js.coarse_domain.reshape((1 << C,) * 3)
    for L in range(C + 1):
        k = 1 << (C - L)
        blocks = grid.reshape(1 << L, k, 1 << L, k, 1 << L, k).transpose(0, 2, 4, 1, 3, 5).reshape((1 << L,) * 3 + (-1,))
        one = (blocks.min(axis=-1) == blocks.max(axis=-1))
        want = np.where(one, blocks[..., 0], -1)
        got = labels[offsets[L]:offsets[L] + (1 << (3 * L))].reshape((1 << L,) * 3)
        assert np.array_equal(got, want), L


def test_zonotope_domains_in_c_and_numpy_agree():
    """The domain holding each zonotope image: the C descent and the numpy pairs give the same."""
    from analyser.sets.raster_c import domains_numpy, library, zonotope_domains

    if library() is None:
        pytest.skip("no C compiler")
    band = _band_of_shells(3, 6, radii=(0.17, 0.3, 0.41), width=0.012)
    js = build_domains(np.sort(morton(np.argwhere(band), 6)), np.zeros(3), np.ones(3), 6)
    rng = np.random.default_rng(1)
    P = 3000
    z = rng.uniform(-0.05, 1.05, (P, 3))
    G = rng.normal(size=(P, 3, 3)) * rng.choice([0.002, 0.01, 0.05], size=(P, 1, 1))
    r = np.abs(rng.normal(size=(P, 3))) * 0.002
    c, ref = zonotope_domains(z, G, r, js), domains_numpy(z, G, r, js)
    assert np.array_equal(c, ref)
    assert {-2, -1} < set(c.tolist()) and (c >= 0).sum() > 0.3 * P
