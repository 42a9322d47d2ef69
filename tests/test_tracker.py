"""The compiled path tracker (analyser/numerics/tracker.py, tracker_c.py) against its casadi
virtual-machine twin (tracker_vm.py), and the batched condition numbers against numpy."""

import numpy as np

from analyser.numerics.conditioning import condition_numbers
from analyser.numerics.tracker import CONSERVATIVE_TRACKER, DEFAULT_TRACKER, TrackerOptions


def test_the_compiled_loop_and_the_virtual_machine_agree(rpr3):
    hom = rpr3.start_system()
    system, st = hom.system, hom.start_system
    q = np.random.default_rng(1).uniform(10, 32, size=(40, 3))
    compiled = hom.fan(q)
    saved, system._lib = system._lib, None
    try:
        vm = hom.fan(q)
    finally:
        system._lib = saved
    np.testing.assert_array_equal(vm.status, compiled.status)
    assert vm.steps == compiled.steps
    np.testing.assert_allclose(vm.z, compiled.z, atol=1e-9 * np.abs(compiled.z).max())
    np.testing.assert_array_equal(vm.retried, compiled.retried)
    # single paths too, there and back
    z1, s1 = system.track(st.solutions, st.q, q[0], DEFAULT_TRACKER, hom.scale)
    z0, s0 = system.track(z1, q[0], st.q, CONSERVATIVE_TRACKER, hom.scale)
    assert (s1 == 0).all() and (s0 == 0).all()
    np.testing.assert_allclose(np.sort_complex(z0[:, 0]), np.sort_complex(st.solutions[:, 0]), atol=1e-8)


def test_collisions_are_tracked_again(rpr3):
    hom = rpr3.start_system()
    st = hom.start_system
    # one step over the whole segment from one start for the whole box, accepted whatever the
    # corrections: some paths jump to others; the collision is seen and tracked again
    loose = TrackerOptions(initial_step=1.0, max_step=1.0, predictor_tol=1e3, noise=1e300)
    q = np.random.default_rng(2).uniform(10, 32, size=(2000, 3))
    fan = hom.system.fan(st.solutions, st.q, q.astype(complex), loose, CONSERVATIVE_TRACKER, hom.scale, 1e-7, 1e-6)
    again = fan.retried
    assert again.any() and not fan.failed[again].any()
    careful = hom.fan(q)
    real = lambda f: ((np.abs(f.z.imag) <= 1e-6 * f.scale).all(axis=2) & (f.status == 0)).sum(axis=1)  # noqa: E731
    np.testing.assert_array_equal(real(fan)[again], real(careful)[again])


def test_condition_numbers_agree_with_numpy():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(5000, 3, 3))
    A[0] = 0
    A[1, :, 2] = A[1, :, 1]
    c = condition_numbers(A)
    d = np.linalg.cond(A[2:])
    np.testing.assert_allclose(c[2:], d, rtol=1e-8)
    assert np.isinf(c[0]) and c[1] > 1e12
