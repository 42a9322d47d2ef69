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


@pytest.mark.parametrize("n, fine", [(2, 7), (3, 6)])
def test_domains_equal_the_dense_components(n, fine):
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


@pytest.mark.parametrize("n, fine", [(2, 7), (3, 6)])
def test_territories_share_each_band_cell_among_its_clean_neighbours_in_its_block(n, fine):
    """Each band cell's volume goes in equal parts to the domains of its clean face neighbours
    within its block (the two-level grid's mixed coarse cell): against a plain loop over the
    band cells of the dense grid."""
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


def test_points_outside_the_box_are_outside():
    js = build_domains(np.array([0], dtype=np.int64), np.zeros(2), np.ones(2), 5)
    assert js.locate(np.array([[-0.1, 0.5], [0.5, 1.2], [0.5, 0.5]])).tolist() == [-2, -2, 0]
