"""The sign of det over interval matrices (`analyser.numerics.regularity`), against sampling,
and the analysis with it in place of the symbolic determinant."""

import numpy as np
import pytest
import sympy as sp

from analyser import Options, analyse, load_robot
from analyser.numerics import kinematics as kinematics_module
from analyser.numerics.enclosure import IntervalFunction
from analyser.numerics.regularity import interval_cofactors, mean_value_sign, regular_sign


@pytest.mark.parametrize("n", [2, 3, 4])
def test_a_decided_sign_holds_for_every_matrix_in_the_interval_matrix(n):
    rng = np.random.default_rng(n)
    N = 4000
    centre = rng.normal(size=(N, n, n))
    radius = np.abs(rng.normal(size=(N, n, n))) * rng.choice([1e-3, 0.05, 0.3], size=(N, 1, 1))
    s = regular_sign(centre - radius, centre + radius)
    decided = np.flatnonzero(s != 0)
    assert 0.2 * N < decided.size < N      # most narrow ones decided, not every wide one
    for _ in range(30):                     # vertices and inner points of the decided ones
        t = rng.choice([-1.0, 1.0, 0.3, -0.7], size=(decided.size, n, n))
        det = np.linalg.det(centre[decided] + t * radius[decided])
        assert np.all(np.sign(det) == s[decided])


def test_point_matrices_get_their_determinants_sign_and_singular_ones_none():
    rng = np.random.default_rng(0)
    M = rng.normal(size=(500, 3, 3))
    assert np.array_equal(regular_sign(M, M), np.sign(np.linalg.det(M)).astype(np.int8))
    singular = M.copy()
    singular[:, 2] = singular[:, 0] + singular[:, 1]
    assert np.all(regular_sign(singular - 1e-9, singular + 1e-9) == 0)
    wide = np.zeros((1, 2, 2)), np.ones((1, 2, 2))   # holds [[1, 1], [1, 1]] and [[1, 0], [0, 1]]
    assert regular_sign(*wide)[0] == 0
    nan = np.full((1, 2, 2), np.nan)
    assert regular_sign(nan, nan)[0] == 0


def _matrix_function(n):
    """A smooth n x n matrix of (x, y, t) whose entries vary together: a rotation by t scaled by
    2 + x, plus y times a fixed matrix; det changes sign only where y is large."""
    x, y, t = sp.symbols("x y t")
    rng = np.random.default_rng(n)
    R = sp.eye(n)
    R[0, 0], R[0, 1], R[1, 0], R[1, 1] = sp.cos(t), -sp.sin(t), sp.sin(t), sp.cos(t)
    M = (2 + x) * R + y * sp.Matrix(rng.integers(-3, 4, size=(n, n)).tolist())
    f = sp.lambdify((x, y, t), M, "numpy")
    return list(M), (x, y, t), lambda P: np.linalg.det(np.stack([np.array(f(*p), dtype=float) for p in P]))


@pytest.mark.parametrize("n", [2, 3, 4])
def test_the_mean_value_determinant_is_sound_and_decides_what_the_interval_hull_cannot(n):
    """On random boxes, a sign decided by the mean-value test holds at every sampled point and
    corner; it decides boxes where the regularity test of the interval hull does not (the
    entries' correlation kept to first order: 4 to 12 % of these boxes)."""
    entries, symbols, det = _matrix_function(n)
    f = IntervalFunction(entries, symbols, mean_value=True)
    rng = np.random.default_rng(10 + n)
    N = 300
    c = rng.uniform([-1, -0.6, -3], [1, 0.6, 3], size=(N, 3))
    w = rng.uniform(0.02, 0.1, size=(N, 3))
    lo, hi = c - w, c + w
    L, H, cL, cH, gL, gH = f.derivatives(lo, hi)
    shape = (N, n, n)
    s = mean_value_sign((cL.reshape(shape), cH.reshape(shape)), (L.reshape(shape), H.reshape(shape)),
                        (gL.reshape(*shape, 3), gH.reshape(*shape, 3)), lo, hi)
    r = regular_sign(L.reshape(shape), H.reshape(shape))
    decided = np.flatnonzero(s != 0)
    assert decided.size > 0.5 * N
    for k in decided:                                   # inner points and corners
        P = lo[k] + rng.random((60, 3)) * (hi[k] - lo[k])
        corners = np.array(np.meshgrid(*zip(lo[k], hi[k]))).reshape(3, -1).T
        assert np.all(np.sign(det(np.vstack([P, corners]))) == s[k])
    assert np.all((r == 0) | (s == 0) | (r == s))
    assert np.sum((s != 0) & (r == 0)) > 0.03 * N


def test_interval_cofactors_hold_the_cofactors_of_every_point_matrix():
    rng = np.random.default_rng(3)
    for n in (2, 3, 4):
        M = rng.normal(size=(200, n, n))
        lo, hi = interval_cofactors(M - 1e-3, M + 1e-3)
        adj = np.linalg.inv(M).transpose(0, 2, 1) * np.linalg.det(M)[:, None, None]   # cofactor matrix
        assert np.all((lo <= adj) & (adj <= hi))
        assert np.all(hi - lo < 0.1)


def test_derivatives_are_the_same_in_c_and_numpy():
    entries, symbols, _ = _matrix_function(3)
    c_f = IntervalFunction(entries, symbols, mean_value=True)
    np_f = IntervalFunction(entries, symbols, mean_value=True, compiled=False)
    rng = np.random.default_rng(0)
    lo = rng.uniform(-1, 1, (50, 3))
    hi = lo + rng.uniform(0, 0.3, (50, 3))
    for a, b in zip(c_f.derivatives(lo, hi), np_f.derivatives(lo, hi)):
        assert np.array_equal(a, b)
    plain = c_f(lo, hi)
    assert np.array_equal(plain[0], c_f.derivatives(lo, hi)[0])


def test_robots_with_large_jacobians_get_the_regularity_test():
    assert kinematics_module.compile_robot(load_robot("rpr3")).sign_test == "determinant"
    assert kinematics_module.compile_robot(load_robot("prr3")).sign_test == "regularity"


def test_the_analysis_finds_the_same_inventory_with_the_regularity_test(monkeypatch):
    """The 2-PRR (a small det A, so the symbolic determinant by default) analysed with the
    regularity test instead: the same aspects, domains by DKM count and basic regions."""
    robot = load_robot("prr2").in_mode(1)
    plain = analyse(robot, Options(depth=6), progress=False)
    kin = kinematics_module.Kinematics(robot)
    kin.__dict__["sign_test"] = "regularity"
    monkeypatch.setitem(kinematics_module._COMPILED, robot.fingerprint(), kin)
    other = analyse(robot, Options(depth=6), progress=False)
    assert other.workspace.tree is not plain.workspace.tree

    def inventory(a):
        return (len(a.aspects.aspects), sorted(d.solutions for d in a.domains.joint_domains), len(a.domains.regions))

    assert inventory(other) == inventory(plain)
    assert abs(other.workspace.volume() - plain.workspace.volume()) < 0.01 * plain.workspace.volume()
    assert other.problems() == [] and other.checks["count_mismatch"] == 0


def test_det_a_alone_is_the_same_sign_and_leaves_det_b_undecided():
    """What the pieces of S ask for: SignEnclosure(..., det_b=False) gives every other output as
    the full call does, det B as (-inf, inf)."""
    from analyser import compile_robot

    kin = compile_robot(load_robot("fivebar"))
    enc = kin.enclosure(centred=True)
    assert kin.sign_test == "regularity"
    rng = np.random.default_rng(3)
    lo = rng.uniform(-9, 9, (2000, 2))
    hi = lo + rng.uniform(0.01, 0.5, (2000, 2))
    L, H = enc(lo, hi)
    La, Ha = enc(lo, hi, det_b=False)
    n = 2
    keep = [k for k in range(L.shape[1]) if k != n + 1]
    assert np.array_equal(L[:, keep], La[:, keep]) and np.array_equal(H[:, keep], Ha[:, keep])
    assert np.all(La[:, n + 1] == -np.inf) and np.all(Ha[:, n + 1] == np.inf)
    assert np.any(np.isfinite(L[:, n + 1]) | np.isfinite(H[:, n + 1]))   # the full call does decide det B


def test_the_sign_enclosure_in_chunks_is_the_same(monkeypatch):
    """Boxes taken CHUNK at a time (memory) give the same enclosures as in one call."""
    from analyser import compile_robot
    from analyser.numerics import regularity

    kin = compile_robot(load_robot("fivebar"))
    enc = kin.enclosure(centred=True)
    rng = np.random.default_rng(5)
    lo = rng.uniform(-9, 9, (1000, 2))
    hi = lo + rng.uniform(0.01, 0.5, (1000, 2))
    L, H = enc(lo, hi)
    monkeypatch.setattr(regularity, "CHUNK", 96)
    L2, H2 = enc(lo, hi)
    assert np.array_equal(L, L2) and np.array_equal(H, H2)


def test_the_lifted_test_is_sound_and_decides_det_a_at_the_edge_of_gs_domain():
    """Where a leg is stretched (a radicand of g straddles 0 on the box), g's gradient is
    unbounded and the mean-value test cannot run; det A(X, q) on the box x [g(box)] decides
    there (the five-bar: boxes across its legs' edges), and every sign it gives holds at sampled
    poses where g is real."""
    from analyser import compile_robot

    robot = load_robot("fivebar")
    kin = compile_robot(robot)
    enc = kin.singular_enclosure
    assert enc.lifted is not None and kin.enclosure(centred=True).lifted is None
    n = robot.n
    rng = np.random.default_rng(7)
    (x0, x1), (y0, y1) = (robot.pose_box[s] for s in robot.pose)
    lo = rng.uniform([x0, y0], [x1, y1], (20000, 2))
    hi = lo + rng.uniform(0.02, 0.2, (20000, 2))
    L, H = enc(lo, hi, det_b=False)
    conditions = slice(n + 2, None)
    edge = np.flatnonzero((L[:, conditions] < 0).any(axis=1) & (H[:, conditions] >= 0).all(axis=1))
    assert edge.size > 100
    lo, hi, L, H = lo[edge], hi[edge], L[edge], H[edge]
    sign = np.where(L[:, n] > 0, 1, np.where(H[:, n] < 0, -1, 0))
    lifted, enc.lifted = enc.lifted, None
    try:
        L0, H0 = enc(lo, hi, det_b=False)
    finally:
        enc.lifted = lifted
    before = np.where(L0[:, n] > 0, 1, np.where(H0[:, n] < 0, -1, 0))
    assert np.all((before == 0) | (before == sign))
    assert np.sum((sign != 0) & (before == 0)) > 0.05 * edge.size
    decided = np.flatnonzero(sign != 0)
    X = lo[decided, None, :] + rng.random((decided.size, 40, n)) * (hi - lo)[decided, None, :]
    X = X.reshape(-1, n)
    owner = np.repeat(decided, 40)
    q = kin.g(X)
    real = np.isfinite(q).all(axis=1)
    assert real.mean() > 0.3
    det = kin.det_A(q[real], X[real])
    assert np.all(np.sign(det) == sign[owner[real]])


def test_the_compiled_mean_value_test_gives_the_numpy_signs():
    from analyser.numerics import regularity_c

    rng = np.random.default_rng(11)
    for n, k in [(1, 1), (2, 2), (3, 3), (3, 6), (4, 4)]:
        N = 3000

        def interval(shape, width):
            a = rng.normal(size=shape)
            return a, a + rng.random(shape) * width

        centre, entries, gradients = interval((N, n, n), 0.01), interval((N, n, n), 0.3), interval((N, n, n, k), 0.5)
        entries[0][::97] = -np.inf
        gradients[1][::89] = np.nan
        lo = rng.normal(size=(N, k))
        hi = lo + rng.random((N, k)) * 0.2
        compiled = regularity_c.mean_value_sign_c(centre, entries, gradients, lo, hi)
        if compiled is None:
            pytest.skip("no C compiler")
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(regularity_c, "_library", lambda: None)
            plain = mean_value_sign(centre, entries, gradients, lo, hi)
        assert np.array_equal(compiled, plain)
        assert 0.1 * N < np.sum(plain != 0) < N


def _thin_around_a_singular_matrix(rng, N, n):
    """Interval matrices (N, n, n) thin in one entry only (relative width 1e-13 to 1e-9), each
    holding a singular point matrix, checked in exact rational arithmetic: the entry (n-1, n-1)
    is the one that makes det vanish with the others fixed (det is affine in it)."""
    from fractions import Fraction

    M = rng.normal(size=(N, n, n))
    L, H = M.copy(), M.copy()
    for k in range(N):
        F = [[Fraction(v) for v in row] for row in M[k]]
        minor = sp.Matrix(F[:-1])[:, :-1].det() if n > 1 else 1
        F[-1][-1] = Fraction(0)
        rest = sp.Matrix(F).det()             # det = rest + minor * x, x the last entry
        x = -sp.Rational(rest) / sp.Rational(minor)
        width = abs(float(x)) * 10 ** rng.uniform(-13, -9)
        lo = float(x) - width * rng.uniform(0.01, 0.99)
        hi = lo + width
        assert sp.Rational(lo) <= x <= sp.Rational(hi)   # the singular matrix is inside
        L[k, -1, -1], H[k, -1, -1] = lo, hi
    return L, H


@pytest.mark.parametrize("n", [2, 3, 5])
def test_no_sign_is_claimed_for_thin_interval_matrices_that_hold_a_singular_one(n):
    """The regularity test's norm bounded in interval arithmetic and det Mc's sign from its
    enclosure: a sign claimed on [L, H] holding a singular matrix would be false. (With the norm
    in rounded arithmetic and a margin of 1e-6, 2 x 2 ones got a sign: 10 in 20,000, among them
    the one below, found by review; for n = 3, 1 in 6,000.)"""
    from analyser.numerics import regularity_c

    a, b, c, d = 1.130766550574612, 0.7905659900302324, 1.3787359813067943, 0.9639317466077795
    found = np.array([[[a, b], [c, 0.9639317465645079]]]), np.array([[[a, b], [c, d]]])
    L, H = _thin_around_a_singular_matrix(np.random.default_rng(n), 1500, n)
    if n == 2:
        L, H = np.concatenate([found[0], L]), np.concatenate([found[1], H])
    assert np.all(regular_sign(L, H) == 0)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(regularity_c, "_library", lambda: None)
        assert np.all(regular_sign(L, H) == 0)
    off = H.copy()   # the same matrices moved off the singular one: decided, with det's sign
    off[:, -1, -1] += 0.05 * np.abs(off[:, -1, -1]) + 0.05
    s = regular_sign(off, off)
    assert np.mean(s != 0) > 0.95 and np.all((s == 0) | (s == np.sign(np.linalg.det(off))))


def test_the_compiled_regularity_test_gives_the_numpy_signs():
    """`regular_sign` compiled and in numpy (the Laplace expansion in both, operation for
    operation): the same signs on interval matrices of every width, with infinite and NaN
    entries, near-singular centres among them; and for n > 4, LAPACK's path still decides."""
    from analyser.numerics import regularity_c

    rng = np.random.default_rng(12)
    for n in (1, 2, 3, 4):
        N = 4000
        centre = rng.normal(size=(N, n, n))
        if n > 1:
            centre[::7, 0] = centre[::7, 1] * (1 + 1e-9)   # near-singular
        else:
            centre[::7] *= 1e-12   # near 0
        radius = rng.random((N, n, n)) * np.geomspace(1e-6, 1, N)[:, None, None]
        L, H = centre - radius, centre + radius
        L[::101, 0, 0] = -np.inf
        H[::103, -1, -1] = np.nan
        compiled = regularity_c.regular_sign_c(L, H)
        if compiled is None:
            pytest.skip("no C compiler")
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(regularity_c, "_library", lambda: None)
            plain = regular_sign(L, H)
        assert np.array_equal(compiled, plain)
        assert 0.1 * N < np.sum(plain != 0) < 0.99 * N
    M = rng.normal(size=(200, 5, 5)) + 5 * np.eye(5)
    assert np.array_equal(regular_sign(M - 1e-9, M + 1e-9), np.sign(np.linalg.det(M)).astype(np.int8))


def test_the_compiled_sign_enclosure_gives_the_numpy_enclosures():
    """`SignEnclosure` with both tests compiled on its outputs as they are (`matrix_signs_c`) and
    with them in numpy on gathered entries: the same enclosures, det B included, on the 3-PRR's
    and the 3-RPS's pose boxes of two sizes."""
    from analyser import compile_robot
    from analyser.numerics import regularity_c

    for name, mode in (("prr3", 2), ("rps3", 0)):
        kin = compile_robot(load_robot(name).in_mode(mode))
        enc = kin.singular_enclosure
        lo0, hi0 = np.array(kin.robot.pose_bounds).T
        rng = np.random.default_rng(4)
        c = rng.uniform(lo0, hi0, size=(6000, kin.robot.n))
        w = (hi0 - lo0) * np.where(np.arange(6000) % 2, 2.0 ** -5, 2.0 ** -8)[:, None]
        compiled = enc(c - w, c + w)
        if regularity_c._library() is None:
            pytest.skip("no C compiler")
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(regularity_c, "_library", lambda: None)
            plain = enc(c - w, c + w)
        assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(compiled, plain))
        n = kin.robot.n
        decided = (compiled[0][:, n] > 0) | (compiled[1][:, n] < 0)
        assert 0.2 < decided.mean() < 0.98
