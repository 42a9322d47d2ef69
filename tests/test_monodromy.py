"""The start system: monodromy finished by the trace test (analyser/numerics/monodromy.py), its
record and disk cache (analyser/numerics/homotopy.py), and the root-count bounds."""

import json

import numpy as np
import pytest
import sympy as sp

from analyser.numerics.homotopy import Homotopy
from analyser.numerics.lifting import lift_joints
from analyser.numerics.monodromy import trace_test
from analyser.numerics.rootcount import bezout_number, mixed_volume
from analyser.numerics.tolerances import TRACE


def _start(hom):
    """The start solutions and their parameters (q0, e = 0) in the family H(z; q, e)."""
    st = hom.start_system
    return st.solutions, np.concatenate([st.q, st.e])


@pytest.mark.parametrize("name, count", [("rpr3", 6), ("rpr2", 2)])
def test_the_trace_test_certifies_the_start_solutions(name, count, request):
    kin = request.getfixturevalue(name)
    st = kin.start_system().start_system
    assert st.root_count == count and len(st.solutions) == count
    assert st.certified and st.trace_residual <= TRACE and st.witnesses > 0
    assert st.moved  # moved to (q0, 0): e = 0 there
    assert np.abs(st.e).max() == 0
    assert kin.start_system().residual(st.solutions, st.q).max() < 1e-9


@pytest.mark.parametrize("name", ["rpr3", "rpr2"])
def test_a_truncated_start_set_fails_the_trace_test(name, request):
    hom = request.getfixturevalue(name).start_system()
    S, c_star = _start(hom)
    full = trace_test(hom.family, S, c_star, hom._sample, np.random.default_rng(1), 5, 200, f"{name}_t")
    assert full.passed
    for drop in range(len(S)):
        cut = trace_test(hom.family, np.delete(S, drop, axis=0), c_star, hom._sample, np.random.default_rng(1),
                         5, 200, f"{name}_t")
        assert not cut.passed and cut.residual > 1e3 * TRACE


def test_the_record_says_how_the_start_system_was_found(rpr3):
    st = rpr3.start_system().start_system
    record = st.record()
    assert record["seed"] == st.seed and record["loops"] > 0 and record["paths"] > record["loops"]
    assert record["certified"] is True and record["root_count"] == 6
    assert record["bezout"] == 16 and record["mixed_volume"] == 16
    text = repr(st)
    assert "6 solutions, certified by the trace test" in text and "Bezout number 16" in text
    assert f"random seed: {st.seed}" in text
    json.dumps(record)  # JSON-serialisable


def test_the_cache_is_keyed_by_the_seed_and_an_uncertified_entry_is_found_again(rpr2):
    hom = rpr2.start_system()
    path = hom._cache_path()
    assert path.exists() and f"seed{hom.seed}" in path.name
    other = Homotopy(rpr2.robot, rpr2.symbolic, seed=hom.seed + 1)
    assert other._cache_path() != path and other.start_system.seed == hom.seed + 1
    # an entry whose trace test failed is not trusted: replaced by a certified one
    with np.load(path) as data:
        record = json.loads(str(data["record"]))
        arrays = {k: data[k] for k in ("q", "e", "z")}
    record["certified"] = False
    np.savez(path, **arrays, record=json.dumps(record))
    again = Homotopy(rpr2.robot, rpr2.symbolic, seed=hom.seed)
    assert again.start_system.certified
    with np.load(path) as data:
        assert json.loads(str(data["record"]))["certified"] is True


def test_the_seed_comes_from_the_caller(rpr2):
    from analyser import solve_dkm
    a = solve_dkm(rpr2, [5.0, 7.0], seed=11)
    b = solve_dkm(rpr2, [5.0, 7.0])
    np.testing.assert_allclose(a.poses, b.poses, atol=1e-10)
    assert rpr2.start_system(11).start_system.seed == 11


def test_root_count_bounds():
    x, y, z = sp.symbols("x y z")
    assert bezout_number([x**2 + y**2 - 1, x**3 - y], [x, y]) == 6
    # a line meets a circle twice; x y = 1, x + y = 3: mixed volume 2 (Bezout 2)
    assert mixed_volume([x**2 + y**2 - 1, x - y], [x, y]) == 2
    assert mixed_volume([x * y - 1, x + y - 3], [x, y]) == 2
    # sparse: x^3 y = 1, x y^3 = 2 has 8 solutions in C*^2, fewer than Bezout's 16
    assert bezout_number([x**3 * y - 1, x * y**3 - 2], [x, y]) == 16
    assert mixed_volume([x**3 * y - 1, x * y**3 - 2], [x, y]) == 8


def test_joints_inside_cos_and_sin_are_lifted_to_free_pairs(rpr3):
    """lift_joints: (cos q, sin q) of a revolute joint become free parameters (C, S); the lifted
    system equals the original one on the circle C^2 + S^2 = 1; no lift where no joint needs it
    or where a joint enters otherwise too."""
    x, y, q1, q2 = sp.symbols("x y q1 q2")
    system = [(x - 3 * sp.cos(q1)) ** 2 + (y - 3 * sp.sin(q1)) ** 2 - 4, x * sp.cos(q1 + q2) + y * sp.sin(q2) - 1,
              sp.cos(2 * q1) * x - y]
    lift = lift_joints(system, (q1, q2))
    assert lift.pairs == (True, True) and len(lift.parameters) == 4   # cos(q1 + q2), cos(2 q1) expanded
    assert lift_joints(system[:1], (q1, q2)).pairs == (True, False)   # q2 enters no trigonometric function
    rng = np.random.default_rng(3)
    z = rng.normal(size=(5, 2)) + 1j * rng.normal(size=(5, 2))
    q = rng.normal(size=(5, 2)) + 1j * rng.normal(size=(5, 2))
    original = sp.lambdify([x, y, q1, q2], system, "numpy")(*z.T, *q.T)
    lifted = sp.lambdify([x, y, *lift.parameters], lift.system, "numpy")(*z.T, *lift(q).T)
    np.testing.assert_allclose(np.array(lifted, dtype=complex), np.array(original, dtype=complex), rtol=1e-12)
    assert lift_joints(rpr3.symbolic.polynomial.system, rpr3.robot.joints) is None     # prismatic joints
    assert lift_joints([x - q1 * sp.cos(q1)], (q1,)) is None                           # also outside cos
    assert lift_joints([x - sp.cos(q1) - sp.exp(q1)], (q1,)) is None                   # inside exp too
