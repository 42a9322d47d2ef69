"""The sympy functions robot files may use (acos, asin, atan2, Piecewise, Abs, Min, Max, exact
constants): compiled casadi values equal sympy's, interval enclosures take the documented values
at domain edges, branch cuts and switches on both backends, unsupported nodes are named as
written, and `domain_conditions` says where an IKM is real."""

import math

import casadi as ca
import mpmath
import numpy as np
import pytest
import sympy as sp

from analyser import Robot, RobotError, compile_robot
from analyser.numerics.enclosure import IntervalFunction
from analyser.numerics.expression_facts import centred_form_applies, domain_conditions
from analyser.numerics.translate import Complex, to_casadi, to_casadi_complex, to_casadi_magnitude

x, y = sp.symbols("x y", real=True)

FUNCTIONS = [sp.acos(x / 8), sp.asin(y / 3 - 0.5), sp.atan2(y, x), sp.atan2(x - 1, y + 0.5),
             sp.Piecewise((x**2, x > 1), (y - x, y < 0), (sp.cos(y), True)),
             sp.Piecewise((sp.sqrt(3) + y, (x >= 0) & (y > 0)), (2 - x, ~(x > -2) | sp.Eq(y, 1)), (x * y, True)),
             sp.Piecewise((x, x > 0), (y, y > 0)), sp.Abs(x - y) * y, sp.Max(x, y**2 - 3),
             sp.Min(x, y, sp.Rational(1, 2)), sp.sign(x - y) + sp.Heaviside(y), sp.sqrt(3) * x - sp.pi / 3,
             sp.sqrt(2) / 2 * x * y + sp.E, x**0.5 + sp.Rational(1, 3) * y, (x + 2) ** sp.Rational(3, 2),
             2 ** (y / 3), sp.acos(sp.Rational(1, 3)) * y, sp.tan(x / 3), sp.cosh(y) - sp.sinh(x / 2) + sp.tanh(x)]

# random points, and points on atan2's cut (y = 0, x < 0), on the switches and at the origin
_rng = np.random.default_rng(11)
POINTS = np.vstack([_rng.uniform([-9, -5], [9, 5], size=(300, 2)),
                    [[-3.0, 0.0], [-0.5, 0.0], [0.0, 0.0], [1.0, -2.0], [2.0, 1.0], [0.0, 3.0], [-2.0, 1.0]]])


def _both(exprs, symbols, **kw):
    return [IntervalFunction(exprs, symbols, compiled=c, **kw) for c in (True, False)]


def test_compiled_values_equal_lambdify():
    X, Y = ca.SX.sym("X"), ca.SX.sym("Y")
    env = {x: X, y: Y}
    f = ca.Function("f", [X, Y], [ca.vertcat(*[to_casadi(e, env) for e in FUNCTIONS])])
    got = np.array(f.map(len(POINTS))(POINTS[:, 0][None], POINTS[:, 1][None]))
    with np.errstate(all="ignore"):
        want = np.array([np.broadcast_to(np.asarray(v, dtype=float), len(POINTS))
                         for v in sp.lambdify([x, y], FUNCTIONS, "numpy")(POINTS[:, 0], POINTS[:, 1])])
    assert np.isnan(want).any() and np.isfinite(want).any()   # outside acos's domain, and no branch: NaN
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    # magnitudes (tolerances of F) are built for these nodes and bound the absolute value
    mag = ca.Function("m", [X, Y], [ca.vertcat(*[to_casadi_magnitude(e, {x: ca.fabs(X), y: ca.fabs(Y)},
                                                                    lambda n: ca.fabs(to_casadi(n, env)))
                                                 for e in FUNCTIONS])])
    m = np.array(mag.map(len(POINTS))(POINTS[:, 0][None], POINTS[:, 1][None]))
    real = ~np.isnan(want)
    assert np.all(m[real] >= np.abs(want[real]) * (1 - 1e-12))


def test_constants_are_values_in_every_translation():
    """sqrt(3), pi, E, acos(1/3), I as constants: not 'not analytic' in the complex walk."""
    X, Y = ca.SX.sym("X"), ca.SX.sym("Y")
    e = sp.sqrt(3) * x + sp.pi / 3 + sp.sqrt(2) / 2 * sp.I + sp.acos(sp.Rational(1, 3)) * x**2 + sp.E
    z = to_casadi_complex(e, {x: Complex(X, Y)})
    value = complex(e.subs(x, sp.Float(0.7) + sp.Float(0.2) * sp.I).evalf())
    got = ca.Function("z", [X, Y], [z.re, z.im])(0.7, 0.2)
    assert abs(complex(float(got[0]), float(got[1])) - value) < 1e-12
    assert float(ca.Function("r", [X], [to_casadi(sp.sqrt(3) * x + x**0.5, {x: X})])(4.0)) == pytest.approx(
        4 * math.sqrt(3) + 2)
    with pytest.raises(RobotError, match="analytic"):
        to_casadi_complex(sp.sqrt(x) + 1, {x: Complex(X, Y)})


@pytest.mark.parametrize("expr, part", [
    ((x + y) ** sp.Rational(1, 3) + (x + y) ** 2, "(x + y)**(1/3)"),
    (sp.floor(x * y) + (x * y) ** 2, "floor"),
    (sp.sqrt(-3) * x + y, "imaginary unit"),
    (x**y + 1, "x**y"),
])
def test_unsupported_nodes_are_named_as_written(expr, part):
    with pytest.raises(RobotError) as err:
        IntervalFunction([x + y, expr], [x, y], compiled=False)
    msg = str(err.value)
    assert part in msg and f"(in {expr})" in msg and "x0" not in msg


def test_acos_asin_and_sqrt_clamp_their_arguments():
    """Beyond the real domain the argument is clamped (the caller treats that part apart)."""
    for f in _both([sp.acos(x), sp.asin(x), sp.sqrt(x), (x - 1) ** sp.Rational(3, 2)], [x]):
        L, H = f(np.array([[0.5], [-5.0], [-3.0]]), np.array([[3.0], [-2.0], [-1.0]]))
        assert L[0, 0] == 0.0 and 0 <= H[0, 0] - math.acos(0.5) < 1e-14       # acos over [0.5, 3]
        assert 0 <= math.asin(0.5) - L[0, 1] < 1e-14 and 0 <= H[0, 1] - math.pi / 2 < 1e-14
        assert 0 <= math.pi - L[1, 0] < 1e-14 <= H[1, 0] - math.pi + 1e-14    # acos over [-5, -2]: pi
        assert L[1, 1] <= -math.pi / 2 <= H[1, 1] < -math.pi / 2 + 1e-14
        assert np.all(np.abs([L[2, 2:], H[2, 2:]]) < 1e-300)   # sqrt of a negative box: 0


def test_atan2_over_quadrants_and_its_branch_cut():
    lo = np.array([[-2.0, -0.1], [-2.0, -0.1], [-2.0, -0.0], [-1.0, -1.0], [1.0, 1.0], [-2.0, -2.0]])
    hi = np.array([[-1.0, 0.1], [-1.0, 0.0], [-1.0, 0.1], [1.0, 1.0], [2.0, 2.0], [-1.0, -1.0]])
    for f in _both([sp.atan2(y, x)], [x, y]):
        L, H = f(lo, hi)
        for i in (0, 1):   # the cut inside the box, on its upper edge: [-pi, pi]
            assert L[i, 0] <= -math.pi and H[i, 0] >= math.pi and max(-math.pi - L[i, 0], H[i, 0] - math.pi) < 1e-14
        assert H[2, 0] >= math.pi and L[2, 0] == pytest.approx(math.atan2(0.1, -1.0))  # on its lower edge, y >= -0
        assert L[3, 0] <= -math.pi and H[3, 0] >= math.pi                              # the origin inside
        assert L[4, 0] == pytest.approx(math.atan2(1, 2)) and H[4, 0] == pytest.approx(math.atan2(2, 1))
        assert L[5, 0] == pytest.approx(math.atan2(-1, -2)) and H[5, 0] == pytest.approx(math.atan2(-2, -1))
        assert np.all(L[4:, 0] <= [math.atan2(1, 2), math.atan2(-1, -2)])     # rounded outward
        assert np.all(H[4:, 0] >= [math.atan2(2, 1), math.atan2(-2, -1)])


def test_an_angle_wrapped_by_atan2_of_its_sine_and_cosine_is_narrow_across_its_own_cut():
    """m + atan2(sin(g - m), cos(g - m)), the form that keeps a branch g within stops about m, is
    continuous where g's atan2 jumps by 2 pi; its enclosure there was the whole turn (sin and cos
    of [-pi, pi]), and a five-bar so written had W cut into five aspects along those curves.
    Written with sin g and cos g algebraic (`untangled`), it is as narrow as the values."""
    from analyser.numerics.expression_facts import untangled
    g = sp.atan2(y, x) + sp.acos(x / 9)
    wrapped = 2 + sp.atan2(sp.sin(g - 2), sp.cos(g - 2))
    values = sp.lambdify([x, y], wrapped)(POINTS[:, 0], POINTS[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):   # (0 / 0 at the origin, left out below)
        rewritten = sp.lambdify([x, y], untangled(wrapped))(POINTS[:, 0], POINTS[:, 1])
    real = (np.abs(POINTS[:, 0]) <= 9) & (np.hypot(POINTS[:, 0], POINTS[:, 1]) > 0)   # (0/0 at the origin)
    np.testing.assert_allclose(rewritten[real], values[real], rtol=1e-13, atol=1e-13)
    assert untangled(sp.atan2(sp.sin(x), sp.cos(x))) == sp.atan2(sp.sin(x), sp.cos(x))   # nothing to expand
    lo, hi = np.array([[-2.0, -0.1]]), np.array([[-1.9, 0.1]])   # g's atan2 jumps inside the box
    pts = np.stack(np.meshgrid(np.linspace(-2, -1.9, 30), np.linspace(-0.1, 0.1, 30)), -1).reshape(-1, 2)
    v = sp.lambdify([x, y], wrapped)(pts[:, 0], pts[:, 1])
    for f in _both([wrapped], [x, y]):
        L, H = f(lo, hi)
        assert L[0, 0] <= v.min() and H[0, 0] >= v.max() and H[0, 0] - L[0, 0] < 0.5   # it was 2 pi


def test_piecewise_takes_decided_branches_and_the_hull_of_undecided_ones():
    p = sp.Piecewise((x + 10, x > 0), (x - 10, True))
    q = sp.Piecewise((1, sp.Eq(x, 2)), (2, sp.Ne(y, 0) & (x < 5)), (3, True))
    both = [p, q, sp.Piecewise((x**2, x > 0), (0, True)) + p]   # cse names the shared condition
    for f in _both(both, [x, y]):
        L, H = f(np.array([[1.0, 0.0], [-2.0, 1.0], [-1.0, 0.0], [0.0, 0.0], [2.0, 0.0]]),
                 np.array([[2.0, 0.0], [-1.0, 2.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]]))
        assert L[0, 0] == pytest.approx(11) and H[0, 0] == pytest.approx(12)       # x > 0 certainly
        assert L[1, 0] == pytest.approx(-12) and H[1, 0] == pytest.approx(-11)     # certainly not
        assert L[2, 0] == pytest.approx(-11) and H[2, 0] == pytest.approx(11)      # undecided: the hull
        assert L[3, 0] == pytest.approx(-10) and H[3, 0] == pytest.approx(11)      # x = 0 takes the second
        assert (L[4, 1], H[4, 1]) == (1, 1) and (L[1, 1], H[1, 1]) == (2, 2) and (L[2, 1], H[2, 1]) == (3, 3)
        assert L[0, 2] == pytest.approx(12) and H[0, 2] == pytest.approx(16)


def test_the_centred_form_is_dropped_where_values_may_jump():
    a = sp.Symbol("a")   # not declared real: sympy's derivative of Abs(a) holds re, im
    assert all(centred_form_applies([sp.cos(sp.atan2(y, x)), sp.sin(2 * sp.atan2(y, x) - sp.acos(x)), sp.Abs(x) * y,
                                 sp.Max(x, y), sp.sqrt(3) * sp.Piecewise((1, sp.pi > 3), (0, True))]))
    for e in (sp.atan2(y, x), sp.atan2(y, x) * x, sp.Piecewise((x, x > 0), (1, True)), sp.sign(x), sp.Abs(a)):
        assert centred_form_applies([x, e]) == (True, False)
    f, g = IntervalFunction([sp.atan2(y, x)], [x, y], mean_value=True), IntervalFunction(
        [sp.cos(sp.atan2(y, x)) * x], [x, y], mean_value=True)
    assert not f.mean_value and g.mean_value
    L, H = f(np.array([[-2.0, -0.1]]), np.array([[-1.9, 0.1]]))   # across the cut: all of [-pi, pi]
    assert L[0, 0] <= -math.pi and H[0, 0] >= math.pi


def _is_real(e, p):
    with mpmath.workdps(30):
        v = sp.lambdify([x, y], e, "mpmath")(mpmath.mpf(p[0]), mpmath.mpf(p[1]))
        return v is not None and (isinstance(v, mpmath.mpf) or mpmath.mpmathify(v).imag == 0)


def test_domain_conditions_say_where_expressions_are_real():
    d2 = (x - 2 * sp.sqrt(3)) ** 2 + y**2
    arg = (d2 + 24) / (10 * sp.sqrt(d2))
    fivebar = sp.atan2(y, x - 2 * sp.sqrt(3)) + sp.acos(arg)
    assert domain_conditions([sp.sqrt(x**2 + y**2), sp.sqrt(3) * x, sp.acos(sp.Rational(1, 3)) + x, 2 ** x]) == ()
    assert domain_conditions([fivebar]) == (1 - arg**2,)   # sqrt(d2): a sum of squares
    assert domain_conditions([x**0.5, sp.log(y), sp.sqrt(x) * x**sp.Rational(3, 2)]) == (x, y)
    guarded = sp.Piecewise((sp.sqrt(x), x > 0), (sp.sqrt(-x) + sp.asin(y), True))
    assert set(domain_conditions([guarded])) == {sp.Piecewise((x, x > 0), (1, True)),
                                                 sp.Piecewise((-x, x <= 0), (1, True)),
                                                 sp.Piecewise((1 - y**2, x <= 0), (1, True))}
    exprs = [fivebar, guarded, sp.sqrt(x - y**2) + sp.acos(x * y / 4), sp.asin(y / 2) ** 2 + (3 - x) ** 1.5]
    conds = domain_conditions(exprs)
    values = sp.lambdify([x, y], list(conds), "numpy")
    for p in np.random.default_rng(4).uniform([-6, -3], [6, 3], size=(300, 2)):
        c = np.array(values(*p), dtype=float)
        if np.min(np.abs(c)) > 1e-9:   # off the edges of the domain
            assert all(_is_real(e, p) for e in exprs) == bool(np.all(c >= 0)), p


def test_a_robot_with_atan2_acos_and_exact_constants():
    """A five-bar with revolute actuators, base half-width 4 sqrt(3): compiled IKM and its enclosure."""
    q1, q2 = sp.symbols("q1 q2", real=True)
    a, r, l = 4 * sp.sqrt(3), 5, 7
    eqs, ikm = [], []
    for bx, q, s in ((-a, q1, 1), (a, q2, -1)):
        eqs.append((x - bx - r * sp.cos(q)) ** 2 + (y - r * sp.sin(q)) ** 2 - l**2)
        d2 = (x - bx) ** 2 + y**2
        ikm.append(sp.atan2(y, x - bx) + s * sp.acos((d2 + r**2 - l**2) / (2 * r * sp.sqrt(d2))))
    robot = Robot(name="fivebar-functions", pose=(x, y), joints=(q1, q2), equations=tuple(eqs),
                  joint_limits=((-math.pi, math.pi),) * 2, pose_box={x: (-12.0, 12.0), y: (-12.0, 12.0)},
                  periodic={q1: 2 * math.pi, q2: 2 * math.pi}, ikm=tuple(ikm))
    kin = compile_robot(robot)
    X = np.array([[1.0, 6.0], [-2.0, 4.0], [0.5, -7.0]])
    np.testing.assert_allclose(kin.g(X), np.array(sp.lambdify([x, y], ikm, "numpy")(X[:, 0], X[:, 1])).T,
                               rtol=1e-13, atol=1e-13)
    assert len(domain_conditions(ikm)) == 2
    for f in _both(ikm, (x, y), mean_value=True):
        assert not f.mean_value   # g jumps by 2 pi across atan2's cut
        lo, hi = X - 0.05, X + 0.05
        L, H = f(lo, hi)
        pts = lo[:, None, :] + np.random.default_rng(1).random((1, 50, 2)) * (hi - lo)[:, None, :]
        vals = np.array(sp.lambdify([x, y], ikm, "numpy")(pts[..., 0], pts[..., 1]))   # (2, 3, 50)
        assert np.all(vals >= L.T[:, :, None] - 1e-12) and np.all(vals <= H.T[:, :, None] + 1e-12)
