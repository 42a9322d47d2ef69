"""Interval enclosures are sound: every sampled point of a box evaluates inside the enclosure
(property tests with hypothesis), for elementary functions, acos, asin, atan2, Piecewise and exact
constants on both backends (compiled C and numpy), and for the robots' g, det A and det B,
natural and centred."""

import functools
import itertools
import math

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import example, given, settings
from hypothesis import strategies as st

from analyser import load_robot
from analyser.model.symbolic import SymbolicModel
from analyser.numerics.enclosure import IntervalFunction

x, y = sp.symbols("x y", real=True)   # as the robots declare theirs

# continuous where real: the centred form applies (atan2 only inside cos, sin: its 2 pi jump is invisible)
ELEMENTARY = [x * y - x, (x - 1) ** 2 * y, sp.sin(x) * sp.cos(y), sp.sqrt(x**2 + 1) - y**3,
              sp.exp(x / 3) - sp.cos(2 * x + y), x**-2 + y, 1 / (y + 5), sp.sin(3 * x) ** 2,
              sp.acos(x / 8), sp.asin(y / 3 - 0.5) * x, sp.acos(x * y / 12) - sp.asin(x / 9),
              sp.cos(sp.atan2(y, x - 2)) * x, sp.sin(2 * sp.atan2(y - 1, 3 - x) + sp.acos(x / 9)),
              sp.Abs(x - y) * y, sp.Max(x, y**2 - 3), sp.Min(x, y, sp.Rational(1, 2)),
              sp.sqrt(3) * x - sp.pi / 3, sp.sqrt(2) / 2 * x * y + sp.E, x**0.5 + sp.Rational(1, 3) * y,
              (x + 2) ** sp.Rational(3, 2) - y**2.0, 2 ** (y / 3), sp.acos(sp.Rational(1, 3)) * y + sp.exp(2),
              sp.tan(x / 3), sp.cosh(y) - sp.sinh(x / 2) + sp.tanh(x * y)]
# may jump (branch cuts, switches): natural form only
JUMPS = [sp.atan2(y, x), sp.atan2(x - 1, y + 0.5), sp.atan2(-y, -x) + sp.sqrt(3),
         sp.Piecewise((x**2, x > 1), (y - x, y < 0), (sp.cos(y), True)),
         sp.Piecewise((sp.sqrt(3) + y, (x >= 0) & (y > 0)), (2 - x, ~(x > -2) | sp.Eq(y, 1)), (x * y, True)),
         sp.Piecewise((sp.acos(x / 5), sp.Abs(x) < 5), (sp.pi / 2, True)),
         sp.Piecewise((x, x > 0), (y, y > 0)),   # NaN where no condition holds
         sp.sign(x - y) + sp.Heaviside(y),
         # an angle wrapped about m = 1 (`expression_facts.untangled` writes its sine and cosine algebraically)
         1 + sp.atan2(sp.sin(sp.atan2(y, x) + sp.acos(x / 9) - 1), sp.cos(sp.atan2(y, x) + sp.acos(x / 9) - 1))]
# one function holding both: each output keeps or drops the centred form on its own
MIXED = [e for pair in zip(ELEMENTARY, JUMPS) for e in pair] + ELEMENTARY[len(JUMPS):]
EXPRESSIONS = {"elementary": ELEMENTARY, "jumps": JUMPS, "mixed": MIXED}

boxes = st.tuples(st.floats(-7, 7), st.floats(-4, 4), st.floats(0, 3), st.floats(0, 3))


def _real(v):
    """An mpmath value as a real number, NaN where it is not real or undefined (None: a Piecewise
    without a branch there): no enclosure is claimed there."""
    if v is None:
        return mpmath.nan
    v = mpmath.mpmathify(v)
    return v if isinstance(v, mpmath.mpf) else v.real if v.imag == 0 else mpmath.nan


@functools.lru_cache(maxsize=None)
def _mpmath_function(exprs, symbols):
    return sp.lambdify([symbols], list(exprs), "mpmath")


def _samples(exprs, symbols, lo, hi, count=120, seed=0):
    """Values at random points, at the corners and on the axes through 0 inside the box, in 40-digit
    arithmetic (a float evaluation has rounding errors of its own), rounded down and up to floats;
    NaN where an expression is not real. (120 random points, not 300: the same boxes, 2.5 times
    fewer 40-digit evaluations, which were most of the property test's time.)"""
    f = _mpmath_function(tuple(exprs), tuple(symbols))
    rng = np.random.default_rng(seed)
    inner = lo + rng.random((count, len(lo))) * (hi - lo)
    on_axes = [np.where(np.arange(len(lo)) == i, 0.0, inner[:20]) for i in range(len(lo)) if lo[i] <= 0 <= hi[i]]
    pts = np.vstack([inner, *itertools.product(*zip(lo, hi)), *on_axes])
    with mpmath.workdps(40):
        vals = [[_real(v) for v in f([mpmath.mpf(float(c)) for c in p])] for p in pts]
        nearest = np.array([[float(v) for v in row] for row in vals])
        # where the nearest float lies above (below) the 40-digit value, the one below (above) it
        side = np.array([[0 if mpmath.isnan(v) else (mpmath.mpf(float(v)) > v) - (mpmath.mpf(float(v)) < v)
                          for v in row] for row in vals])
    down = np.where(side > 0, np.nextafter(nearest, -np.inf), nearest)
    up = np.where(side < 0, np.nextafter(nearest, np.inf), nearest)
    return down, up


_FUNCTIONS: dict = {}


def _function(name, mean_value, compiled):
    """The IntervalFunction of ELEMENTARY, JUMPS or both interleaved, built once per test session."""
    key = (name, mean_value, compiled)
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = IntervalFunction(EXPRESSIONS[name], [x, y], mean_value=mean_value, compiled=compiled)
    return _FUNCTIONS[key]


@settings(max_examples=30, deadline=None)
@given(boxes)
@example((-3.0, -0.5, 1.0, 1.0))   # x < 0, y straddles 0: atan2's branch cut crosses the box
@example((-3.0, -1.0, 1.0, 1.0))   # y in [-1, 0]: the cut on the box's upper edge
@example((-3.0, -0.0, 1.0, 1.0))   # y in [-0, 1]: the cut on the lower edge, -0.0 included
@example((-1.0, -1.0, 2.0, 2.0))   # the origin inside
@example((1.0, 1.0, 1.0, 1.0))     # the four quadrants
@example((-3.0, 1.0, 1.0, 1.0))
@example((-3.0, -3.0, 1.0, 1.0))
@example((1.0, -3.0, 1.0, 1.0))
@example((0.5, 0.5, 0.0, 0.0))     # a point box
def test_elementary_functions_are_enclosed(box):
    cx, cy, wx, wy = box
    raw = np.array([cx, cy]), np.array([cx + wx, cy + wy])
    shifted = (np.array([0.1, cy]), np.array([0.2 + wx, cy + wy])) if cx <= 0 <= cx + wx else raw
    # sampled once per box: the elementary and the jumps together on the box that avoids x = 0
    # (x**-2 is unbounded there: the enclosure says so), the jumps alone on the box as drawn
    union = ELEMENTARY + JUMPS
    both = _samples(union, [x, y], *shifted)
    samples = {"elementary": tuple(v[:, :len(ELEMENTARY)] for v in both),
               "jumps": _samples(JUMPS, [x, y], *raw),
               "mixed": tuple(v[:, [union.index(e) for e in MIXED]] for v in both)}
    for name, exprs in EXPRESSIONS.items():
        lo, hi = raw if name == "jumps" else shifted
        down, up = samples[name]
        real = ~np.isnan(down)
        for mean_value in (False, True):
            enclosures = []
            for compiled in (True, False):
                f = _function(name, mean_value, compiled)
                assert f.backend == ("c" if compiled else "numpy")
                # the centred form is dropped for the outputs whose values may jump, kept for the others
                assert f.centred == tuple(mean_value and e not in JUMPS for e in exprs)
                L, H = f(lo[None], hi[None])
                assert np.all(~real | ((up >= L[0]) & (down <= H[0]))), (name, mean_value, compiled)
                enclosures.append((L, H))
            (lc, hc), (ln, hn) = enclosures
            scale = 1 + np.nan_to_num(np.maximum(np.abs(ln), np.abs(hn)), posinf=0)
            np.testing.assert_allclose(lc, ln, rtol=1e-13, atol=1e-13 * scale.max())
            np.testing.assert_allclose(hc, hn, rtol=1e-13, atol=1e-13 * scale.max())


def test_each_output_keeps_its_own_form():
    """An output of a function that holds jumps too gets the enclosure it gets alone (centred or
    natural), in C and in numpy: the centred form is decided per output, not per function."""
    lo = np.array([[0.3, -2.0], [1.0, 0.5], [2.5, -1.0], [-3.0, 1.5]])
    hi = lo + np.array([[0.2, 0.1], [0.05, 0.3], [0.5, 0.5], [0.01, 0.02]])
    order = [ELEMENTARY.index(e) if e in ELEMENTARY else len(ELEMENTARY) + JUMPS.index(e) for e in MIXED]
    for compiled in (True, False):
        L, H = _function("mixed", True, compiled)(lo, hi)
        alone = [_function(name, True, compiled)(lo, hi) for name in ("elementary", "jumps")]
        np.testing.assert_allclose(L, np.hstack([a[0] for a in alone])[:, order], rtol=1e-13)
        np.testing.assert_allclose(H, np.hstack([a[1] for a in alone])[:, order], rtol=1e-13)
    natural = _function("elementary", False, True)(lo, hi)
    assert np.any(alone[0][1] - alone[0][0] < 0.9 * (natural[1] - natural[0]))   # the centred form helps


def test_trigonometric_extrema_and_even_powers():
    f = IntervalFunction([sp.sin(x), sp.cos(x), x**2, (x - 3) ** 4], [x])
    L, H = f(np.array([[1.0], [-0.5], [3.5]]), np.array([[2.0], [0.5], [10.0]]))
    assert H[0, 0] >= 1.0 and L[0, 0] <= math.sin(1.0)           # sin peaks at pi/2 inside [1, 2]
    assert H[1, 1] >= 1.0 and L[1, 1] <= math.cos(0.5)           # cos peaks at 0 inside [-0.5, 0.5]
    assert L[1, 2] == 0.0 and H[1, 2] >= 0.25                     # x^2 over [-0.5, 0.5]
    assert L[2, 0] == -1.0 and H[2, 0] == 1.0                     # a box wider than a period
    assert L[0, 2] <= 1.0 <= 4.0 <= H[0, 2] and H[0, 2] < 4.0001  # tight where monotone


@pytest.mark.parametrize("name", ["rpr2", "rpr3"])
@settings(max_examples=25, deadline=None)
@given(st.data())
def test_robot_expressions_are_enclosed(name, data):
    robot = load_robot(name)
    sym = SymbolicModel(robot)
    g, det_A, det_B = sym.g, sym.det_A, sym.det_B
    exprs = [*g, det_A, det_B]
    bounds = np.array(robot.pose_bounds)
    u = np.array([data.draw(st.floats(0, 1)) for _ in range(robot.n)])
    size = 2.0 ** -data.draw(st.integers(1, 8))
    lo = bounds[:, 0] + u * (1 - size) * (bounds[:, 1] - bounds[:, 0])
    hi = lo + size * (bounds[:, 1] - bounds[:, 0])
    down, up = _samples(exprs, robot.pose, lo, hi, count=100)
    for mean_value in (False, True):
        L, H = IntervalFunction(exprs, robot.pose, mean_value=mean_value)(lo[None], hi[None])
        assert np.all(up >= L[0]) and np.all(down <= H[0])


def test_centred_form_is_tighter_on_small_boxes():
    robot = load_robot("rpr3")
    det_A = SymbolicModel(robot).det_A
    rng = np.random.default_rng(3)
    c = rng.uniform([-20, -20, -3], [20, 20, 3], size=(500, 3))
    w = np.array([64, 64, 2 * np.pi]) / 256
    nat = IntervalFunction([det_A], robot.pose)(c - w / 2, c + w / 2)
    mv = IntervalFunction([det_A], robot.pose, mean_value=True)(c - w / 2, c + w / 2)
    assert np.all(mv[0] >= nat[0]) and np.all(mv[1] <= nat[1])
    assert np.median((mv[1] - mv[0]) / (nat[1] - nat[0])) < 0.7


def test_compiled_and_numpy_enclosures_agree():
    robot = load_robot("rpr3")
    sym = SymbolicModel(robot)
    g, det_A, det_B = sym.g, sym.det_A, sym.det_B
    rng = np.random.default_rng(5)
    c = rng.uniform([-30, -30, -3], [30, 30, 3], size=(3000, 3))
    w = np.array([64, 64, 2 * np.pi]) / 2.0 ** rng.integers(2, 9, size=(3000, 1))
    for mean_value in (False, True):
        fc = IntervalFunction([*g, det_A, det_B], robot.pose, mean_value=mean_value)
        fn = IntervalFunction([*g, det_A, det_B], robot.pose, mean_value=mean_value, compiled=False)
        assert fc.backend == "c" and fn.backend == "numpy"
        (lc, hc), (ln, hn) = fc(c - w / 2, c + w / 2), fn(c - w / 2, c + w / 2)
        scale = 1 + np.maximum(np.abs(hn), np.abs(ln))
        np.testing.assert_allclose(lc, ln, rtol=0, atol=1e-12 * scale.max())
        np.testing.assert_allclose(hc, hn, rtol=0, atol=1e-12 * scale.max())


@pytest.mark.parametrize("compiled", [True, False])
def test_a_reciprocal_of_an_interval_touching_zero_is_half_unbounded(compiled):
    """Over a box with a corner at the origin, x^2 + y^2 is [0, b] (its sign survives the outward
    rounding), so 1 / (x^2 + y^2) is [1 / b, inf], and a five-bar's reach condition
    100 - 1936 / (4 (x^2 + y^2)) is certainly negative at its base joint: no leg reaches there
    (this box was kept as a singular piece with theta2 spanning the circle, a spurious band)."""
    f = IntervalFunction([1 / (x**2 + y**2), -1 / x, 100 - 1936 / (4 * (x**2 + y**2)), x * y, (x - 1) * (y - 1)],
                         [x, y], compiled=compiled)
    L, H = f(np.array([[0.0, 0.0], [-0.01, 0.0]]), np.array([[0.01, 0.01], [0.01, 0.01]]))
    assert L[0, 0] >= 1 / 2e-4 * (1 - 1e-12) and H[0, 0] == np.inf
    assert L[0, 1] == -np.inf and H[0, 1] <= -100 * (1 - 1e-12)
    assert H[0, 2] < 0
    assert L[0, 3] == 0 and L[0, 4] == pytest.approx(0.99 * 0.99) and H[0, 4] == pytest.approx(1)
    assert L[1, 0] >= 1 / 2e-4 * (1 - 1e-12) and H[1, 0] == np.inf   # x^2 + y^2 still [0, b]
    assert (L[1, 1], H[1, 1]) == (-np.inf, np.inf)   # x straddles 0: the whole line
    L, H = f(np.array([[-0.01, -0.01]]), np.array([[0.0, 0.0]]))   # x in [-0.01, 0]: -1/x in [100, inf]
    assert L[0, 1] >= 100 * (1 - 1e-12) and H[0, 1] == np.inf
    assert L[0, 3] == 0 and H[0, 2] < 0                   # a product of nonpositives stays >= 0
    g = IntervalFunction([1 / (x**3 + y**3), sp.exp(-x) * 1e-300, 1 / (x**3 * y)], [x, y], compiled=compiled)
    L, H = g(np.array([[0.0, 0.0], [800.0, 0.5]]), np.array([[0.01, 0.01], [900.0, 1.0]]))
    assert L[0, 0] > 0 and H[0, 0] == np.inf              # odd powers keep their operand's sign
    assert L[1, 1] == 0 and H[1, 1] >= 0                  # exp underflowing to 0 stays >= 0
    assert L[1, 2] > 0


def test_a_centre_where_the_expression_is_not_real_leaves_the_natural_bound():
    """sqrt(x) over [-2, 1]: the centre -0.5 gives NaN, so the centred form says nothing; the
    enclosure is the natural [0, 1] in C and in numpy alike (numpy's gave NaN)."""
    for compiled in (True, False):
        f = IntervalFunction([sp.sqrt(x) + y], [x, y], mean_value=True, compiled=compiled)
        L, H = f(np.array([[-2.0, 0.0]]), np.array([[1.0, 0.0]]))
        assert L[0, 0] == 0 and H[0, 0] == pytest.approx(1), compiled



def test_a_compiled_function_is_keyed_by_its_own_expressions(tmp_path, monkeypatch):
    """Callers key interval functions by the generator's version and a role only: the expressions
    themselves are hashed into the key, so that two functions given the same key but different
    expressions each run their own (a cache keyed by the key alone would load the first for both),
    the same expressions built again load the same library, and a Dummy input (a rooted
    Jacobian's) hashes by its place, the same in every process."""
    monkeypatch.setenv("ANALYSER_CACHE", str(tmp_path))
    lo, hi = np.array([[1.0, 2.0]]), np.array([[1.5, 3.0]])
    f = IntervalFunction([x * y], [x, y], key="same-role")
    g = IntervalFunction([x + y], [x, y], key="same-role")
    assert f.backend == g.backend == "c"
    np.testing.assert_allclose(np.hstack(f(lo, hi)), [[2.0, 4.5]], rtol=1e-12)
    np.testing.assert_allclose(np.hstack(g(lo, hi)), [[3.0, 4.5]], rtol=1e-12)
    libraries = sorted((tmp_path / "lib").iterdir())
    assert len(libraries) == 2
    assert IntervalFunction([x * y], [x, y], key="same-role").content_key() == f.content_key()
    assert sorted((tmp_path / "lib").iterdir()) == libraries      # loaded, not compiled again
    r1, r2 = sp.Dummy("root0", nonnegative=True), sp.Dummy("root0", nonnegative=True)
    assert IntervalFunction([x * r1], [x, r1]).content_key() == IntervalFunction([x * r2], [x, r2]).content_key()
    # two inputs of one name told apart by their places, not by their process-dependent indices
    assert IntervalFunction([x * r1], [x, r1, r2]).content_key() != IntervalFunction([x * r2], [x, r1, r2]).content_key()
    minus = IntervalFunction([x - y], [x, y], compiled=False)
    assert IntervalFunction([x - y], [y, x], compiled=False).content_key() != minus.content_key()   # the inputs' order
    a, b = sp.symbols("a b", real=True)
    assert IntervalFunction([a - b], [a, b], compiled=False).content_key() == minus.content_key()   # not their names


def test_working_modes_share_the_functions_that_coincide():
    """The 2-PRR's modes 0 and 1 differ in leg 2's branch only: F and A of (X, q), the radicands
    and the edge where leg 2 is stretched (its two branches meet) are the same functions, keyed
    alike; g with its conditions is not."""
    from analyser import compile_robot
    k0, k1 = (compile_robot(load_robot("prr2").in_mode(m)) for m in (0, 1))
    assert k0.key != k1.key
    for a, b in ((k0.lifted_f, k1.lifted_f), (k0.lifted_a, k1.lifted_a),
                 (k0.g_jacobian_enclosure().radicands, k1.g_jacobian_enclosure().radicands)):
        assert a.content_key() == b.content_key()
    same = [e0.enclosure.content_key() == e1.enclosure.content_key() for e0, e1 in zip(k0.edges, k1.edges)]
    assert sum(same) == 1, same
    assert k0.g_real.content_key() != k1.g_real.content_key()


def test_the_c_runtimes_rounding_steps_are_nextafters_and_its_min_max_are_c99s():
    """The compiled enclosures' DN and UP (one step of the bit pattern, branch-free on the sign)
    are nextafter(a, -inf) and nextafter(a, +inf) on every kind of double (zeros of both signs
    to the smallest subnormal, infinities, NaN kept, subnormals, powers of two, the largest
    finite), and FMAX, FMIN are C99's fmax and fmin (a NaN operand gives the other): checked
    against numpy on the same values, compiled from the runtime's own text."""
    import ctypes

    from analyser.numerics.ccompile import GENERATED, compile_c
    from analyser.numerics.interval_c import RUNTIME

    lib = compile_c(RUNTIME + """
void steps(const double* a, const double* b, double* out, long long n) {
  for (long long i = 0; i < n; ++i) {
    out[4 * i] = DN(a[i]); out[4 * i + 1] = UP(a[i]);
    out[4 * i + 2] = FMAX(a[i], b[i]); out[4 * i + 3] = FMIN(a[i], b[i]);
  }
}""", "test_runtime", optimise=GENERATED)
    tiny, big = 5e-324, np.finfo(float).max
    special = [0.0, -0.0, tiny, -tiny, 2.2250738585072014e-308, -2.2250738585072014e-308, 1.0, -1.0, 0.5, -2.0,
               big, -big, np.inf, -np.inf, np.nan, 3.0, -7.25, 1e300, -1e-300]
    rng = np.random.default_rng(0)
    a = np.concatenate([special, rng.standard_normal(2000) * 10.0 ** rng.integers(-300, 300, 2000)])
    b = np.concatenate([np.roll(a, 1)[:len(special)], rng.permutation(a[len(special):])])
    b[::7] = np.nan
    out = np.empty((len(a), 4))
    lib.steps.argtypes = [ctypes.c_void_p] * 3 + [ctypes.c_longlong]
    lib.steps(a.ctypes.data, b.ctypes.data, out.ctypes.data, len(a))
    with np.errstate(over="ignore"):   # (the largest finite steps up to inf)
        down, up = np.nextafter(a, -np.inf), np.nextafter(a, np.inf)
    same = lambda x, y: np.array_equal(x, y, equal_nan=True) and np.array_equal(np.signbit(x[x == 0]), np.signbit(y[y == 0]))
    assert same(out[:, 0], down) and same(out[:, 1], up), (a[out[:, 0] != down], a[out[:, 1] != up])
    assert np.isnan(out[np.isnan(a), :2]).all() and np.isfinite(a).sum() > 2000
    assert np.array_equal(out[:, 2], np.fmax(a, b), equal_nan=True)
    assert np.array_equal(out[:, 3], np.fmin(a, b), equal_nan=True)


def test_the_c_runtimes_sum_and_products_are_the_numpy_evaluators():
    """I_add, I_mul and I_scale of the compiled runtime (its clamps written as plain comparisons,
    its sign flags as bitwise operators) give the numpy evaluator's _add, _mul and _scale bit for
    bit, zero signs included, on intervals whose bounds are every pair of special doubles (zeros
    of both signs, subnormals, the smallest normal, the largest finite, infinities, NaN) and on
    random ones, compiled from the runtime's own text."""
    import ctypes
    import itertools

    from analyser.numerics.ccompile import GENERATED, compile_c
    from analyser.numerics.interval import _add, _mul, _scale
    from analyser.numerics.interval_c import RUNTIME

    lib = compile_c(RUNTIME + """
void ops(const double* a, const double* b, double c, double* out, long long n) {
  for (long long i = 0; i < n; ++i) {
    I x = iv(a[2 * i], a[2 * i + 1]), y = iv(b[2 * i], b[2 * i + 1]);
    I s = I_add(x, y), p = I_mul(x, y), t = I_scale(c, x);
    out[6 * i] = s.l; out[6 * i + 1] = s.h; out[6 * i + 2] = p.l; out[6 * i + 3] = p.h;
    out[6 * i + 4] = t.l; out[6 * i + 5] = t.h;
  }
}""", "test_runtime_ops", optimise=GENERATED)
    tiny, big = 5e-324, np.finfo(float).max
    special = [0.0, -0.0, tiny, -tiny, 2.2250738585072014e-308, -2.2250738585072014e-308, 1.0, -1.0, 3.7,
               -3.7, big, -big, np.inf, -np.inf, np.nan]
    bounds = np.array(list(itertools.product(special, special)))            # every (lo, hi), ordered or not
    pairs = np.array(list(itertools.product(range(len(bounds)), range(len(bounds)))))
    rng = np.random.default_rng(1)
    r = rng.standard_normal((4000, 4)) * 10.0 ** rng.integers(-8, 8, (4000, 4))
    a = np.concatenate([bounds[pairs[:, 0]], np.sort(r[:, :2], axis=1)])
    b = np.concatenate([bounds[pairs[:, 1]], np.sort(r[:, 2:], axis=1)])
    lib.ops.argtypes = [ctypes.c_void_p] * 2 + [ctypes.c_double, ctypes.c_void_p, ctypes.c_longlong]
    same = lambda x, y: np.array_equal(x, y, equal_nan=True) and np.array_equal(np.signbit(x[x == 0]), np.signbit(y[y == 0]))
    for c in (2.5, -0.75):
        out = np.empty((len(a), 6))
        lib.ops(np.ascontiguousarray(a).ctypes.data, np.ascontiguousarray(b).ctypes.data, c, out.ctypes.data, len(a))
        with np.errstate(all="ignore"):
            for k, (lo, hi) in enumerate((_add((a[:, 0], a[:, 1]), (b[:, 0], b[:, 1])),
                                          _mul((a[:, 0], a[:, 1]), (b[:, 0], b[:, 1])),
                                          _scale(c, (a[:, 0], a[:, 1])))):
                assert same(out[:, 2 * k], lo) and same(out[:, 2 * k + 1], hi), (c, k)
