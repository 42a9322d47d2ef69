"""Certified DKM solutions (analyser/numerics/certify.py): the Krawczyk test at joint vectors and
over joint-space boxes, against Table 1, the elimination oracle in tests/oracle_rpr3.py and the
closed form of rpr2; the numpy fallback against the compiled operator."""

import numpy as np
import pytest

import oracle_rpr3
from analyser import InputError, solve_dkm
from analyser.numerics.certify import certify_boxes, krawczyk_operator

TABLE_1_Q = [14.98, 15.38, 12.0]


def test_table_1_is_certified(rpr3):
    res = solve_dkm(rpr3, TABLE_1_Q, certify=True)
    assert len(res) == 6 and res.certified == (True,) * 6
    assert res.count_certified and res.why == ""
    np.testing.assert_array_equal(res.poses, solve_dkm(rpr3, TABLE_1_Q).poses)
    assert "count certified" in repr(res)


def test_random_counts_are_certified_and_equal_the_oracle(rpr3):
    q = np.random.default_rng(2026).uniform(10, 32, size=(2000, 3))
    batch = solve_dkm(rpr3, q, certify=True)
    near = np.array(["near-singular" in f for f in batch.flags])
    cc = batch.count_certified
    assert (cc | near).all()                          # every count certified but near-singular ones
    assert cc.sum() >= 1990
    oracle, ambiguous = oracle_rpr3.solve(q)
    counts = np.array([len(s) for s in oracle])
    assert (batch.counts[cc & ~ambiguous] == counts[cc & ~ambiguous]).all()
    assert batch.certified[np.isin(batch.owner, np.flatnonzero(cc))].all()
    assert all(w == "" for w, c in zip(batch.why, cc) if c) and all(w for w, c in zip(batch.why, cc) if not c)


def test_a_double_solution_is_not_certified_and_says_why(rpr2):
    res = solve_dkm(rpr2, [5.0, 5.0], certify=True)      # on the image of the singular line y = 0
    assert not res.count_certified and res.why
    clear = solve_dkm(rpr2, [5.0, 5.5], certify=True)
    assert clear.count_certified and clear.certified == (True, True)


def test_unsquared_legs_are_certified_with_the_signs_of_their_roots(rpr3_unsquared):
    res = solve_dkm(rpr3_unsquared, TABLE_1_Q, certify=True)
    assert len(res) == 6 and res.count_certified and all(res.certified)


def _complex_solutions(kin, q):
    fan = kin.start_system().fan(np.atleast_2d(q))
    assert (fan.status == 0).all()
    return fan.z[0], fan.scale[0]


def test_a_joint_box_is_certified_for_every_joint_vector_in_it(rpr3):
    q0, delta = np.array(TABLE_1_Q), 1e-4
    z, L = _complex_solutions(rpr3, q0)
    hom = rpr3.start_system()
    # the solutions move by about |dz/dq| delta over the box (finite differences): radius four times that
    eps, G0 = 1e-7, hom.system.values(z, q0)
    Gq = np.stack([(hom.system.values(z, q0 + eps * e) - G0) / eps for e in np.eye(3)], axis=2)
    Gz = np.stack([(hom.system.values(z + eps * e, q0) - G0) / eps for e in np.eye(4)], axis=2)
    radius = 4 * np.abs(np.linalg.solve(Gz, Gq)).sum(axis=2) * delta
    lo, hi = np.tile(q0 - delta, (6, 1)), np.tile(q0 + delta, (6, 1))
    cert = certify_boxes(rpr3, lo, hi, z.real, radius)
    assert cert.ok.all() and cert.real.all() and (cert.contraction < 1).all()
    # every joint vector of the box has its six solutions in these boxes
    for q in np.random.default_rng(3).uniform(q0 - delta, q0 + delta, size=(20, 3)):
        zq, _ = _complex_solutions(rpr3, q)
        inside = (np.abs(zq[:, None, :].real - z[None].real) <= radius[None]).all(axis=2)
        assert (inside.sum(axis=1) == 1).all()
    # a box far larger than the solutions' separation holds several: the test fails
    assert not certify_boxes(rpr3, lo, hi, z.real, np.full_like(radius, 50.0)).ok.any()
    # a box away from every solution holds none
    assert not certify_boxes(rpr3, lo, hi, z.real + 3 * L, radius).ok.any()


def test_complex_solutions_are_certified_not_real(rpr3):
    q = [30.0, 30.0, 30.0]                                 # 4 real solutions, 2 complex
    z, L = _complex_solutions(rpr3, q)
    real = (np.abs(z.imag) <= 1e-9 * L).all(axis=1)
    assert real.sum() == 4
    centre = np.where(real[:, None], z.real + 0j, z)
    cert = certify_boxes(rpr3, np.tile(q, (6, 1)), np.tile(q, (6, 1)), centre, 1e-8 * L)
    assert cert.ok.all()
    assert (cert.real == real).all() and (cert.nonreal == ~real).all()


def test_the_numpy_operator_agrees_with_the_compiled_one(rpr3):
    q = np.random.default_rng(4).uniform(10, 32, size=(30, 3))
    fan = rpr3.start_system().fan(q)
    z, L = fan.z.reshape(-1, 4), fan.scale.reshape(-1, 4)
    qq = np.repeat(q, 6, axis=0)
    op = krawczyk_operator(rpr3)
    assert op.backend == "c"
    args = (np.concatenate([z.real, z.imag], axis=1), np.concatenate([L, L], axis=1) * 1e-8,
            np.concatenate([qq, 0 * qq], axis=1), np.concatenate([qq, 0 * qq], axis=1))
    ok_c, lo_c, hi_c, _ = op(*args)
    saved, op._c = op._c, None
    try:
        ok_np, lo_np, hi_np, _ = op(*args)
    finally:
        op._c = saved
    assert ok_c.all() and (ok_np == ok_c).all()
    width = (hi_c - lo_c).max()
    assert np.abs(lo_np - lo_c).max() <= width and np.abs(hi_np - hi_c).max() <= width


def test_bad_boxes_are_refused(rpr3):
    q = np.array([TABLE_1_Q])
    with pytest.raises(InputError, match="q_lo and q_hi"):
        certify_boxes(rpr3, q + 1, q, np.zeros((1, 4)), np.ones((1, 4)))
    with pytest.raises(InputError, match="z_centre"):
        certify_boxes(rpr3, q, q, np.zeros((1, 3)), np.ones((1, 4)))
    with pytest.raises(InputError, match="z_radius must be >= 0"):
        certify_boxes(rpr3, q, q, np.zeros((1, 4)), -np.ones((1, 4)))
