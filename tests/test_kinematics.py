"""Compiled kinematics against sympy (the robot's own equations, differentiated symbolically)
and against central finite differences, at random poses; the compiler-free fallback against
the compiled code."""

import numpy as np
import pytest
import sympy as sp

from analyser import InputError, load_robot
from analyser.numerics.kinematics import Kinematics, wrap_pose


def _random(robot, rng, N):
    q = rng.uniform(*np.array(robot.joint_limits).T, size=(N, robot.n))
    X = rng.uniform(*np.array(robot.pose_bounds).T, size=(N, robot.n))
    return q, X


def _sympy_matrices(robot, q, X):
    F = sp.Matrix(robot.equations)
    A, B = F.jacobian(robot.pose), F.jacobian(robot.joints)
    f = sp.lambdify([robot.joints, robot.pose], [F, A, B], "numpy")
    out = [f(qi, Xi) for qi, Xi in zip(q, X)]
    return [np.array([np.array(o[k], dtype=float) for o in out]) for k in range(3)]


@pytest.mark.parametrize("name", ["rpr2", "rpr3"])
def test_F_A_B_against_sympy(name, request):
    kin = request.getfixturevalue(name)
    rng = np.random.default_rng(1)
    q, X = _random(kin.robot, rng, 50)
    F, A, B = _sympy_matrices(kin.robot, q, X)
    np.testing.assert_allclose(kin.F(q, X), F[..., 0], rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(kin.A(q, X), A, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(kin.B(q, X), B, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(kin.det_A(q, X), np.linalg.det(A), rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(kin.det_B(q, X), np.linalg.det(B), rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("name", ["rpr2", "rpr3"])
def test_A_B_against_finite_differences(name, request):
    kin = request.getfixturevalue(name)
    rng = np.random.default_rng(2)
    q, X = _random(kin.robot, rng, 200)
    n, h = kin.robot.n, 1e-6
    A, B = kin.A(q, X), kin.B(q, X)
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        dX = (kin.F(q, X + e) - kin.F(q, X - e)) / (2 * h)
        dq = (kin.F(q + e, X) - kin.F(q - e, X)) / (2 * h)
        np.testing.assert_allclose(A[:, :, j], dX, rtol=1e-6, atol=1e-5)
        np.testing.assert_allclose(B[:, :, j], dq, rtol=1e-6, atol=1e-5)


def test_ikm_solves_the_equations(rpr3):
    rng = np.random.default_rng(3)
    _, X = _random(rpr3.robot, rng, 1000)
    q = rpr3.g(X)
    assert np.abs(rpr3.F(q, X)).max() < 1e-9
    assert np.all(q > 0)


def test_ikm_by_newton_when_the_file_gives_none():
    robot = load_robot("rpr3")
    robot_without = type(robot)(**{**{f: getattr(robot, f) for f in robot.__dataclass_fields__},
                                   "name": "rpr3-no-ikm", "ikm": None,
                                   "pose_box": dict(robot.pose_box), "periodic": dict(robot.periodic)})
    kin = Kinematics(robot_without)
    X = np.array([[-5.495, -13.935, -0.047], [14.673, -3.013, 2.133]])
    np.testing.assert_allclose(kin.g(X), Kinematics(robot).g(X), rtol=1e-12)


def test_fallback_without_compiler_gives_the_same_numbers(monkeypatch, rpr3):
    monkeypatch.setenv("ANALYSER_NO_COMPILER", "1")
    vm = Kinematics(rpr3.robot)
    assert not vm.compiled and rpr3.compiled
    rng = np.random.default_rng(4)
    q, X = _random(rpr3.robot, rng, 500)
    for name in ("F", "A", "B", "det_A", "det_B"):
        np.testing.assert_allclose(getattr(vm, name)(q, X), getattr(rpr3, name)(q, X), rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(vm.g(X), rpr3.g(X), rtol=1e-14)


def test_single_point_and_bad_shapes(rpr3):
    X = np.array([-5.495, -13.935, -0.047])
    assert rpr3.g(X).shape == (3,) and np.ndim(rpr3.det_A(X)) == 0
    with pytest.raises(InputError, match="X must have 3 values per point"):
        rpr3.g([1.0, 2.0])
    with pytest.raises(InputError, match="NaN"):
        rpr3.det_A([1.0, np.nan, 0.0], X)
    with pytest.raises(InputError, match="q has 2 points and X has 3"):
        rpr3.F(np.ones((2, 3)), np.ones((3, 3)))


def test_wrap_pose():
    robot = load_robot("rpr3")
    X = wrap_pose(robot, [[1.0, 2.0, 3 * np.pi], [0.0, 0.0, -np.pi - 0.1]])
    np.testing.assert_allclose(X[:, 2], [-np.pi, np.pi - 0.1])
    np.testing.assert_allclose(X[:, :2], [[1.0, 2.0], [0.0, 0.0]])


def test_the_optimisation_flag_is_part_of_a_librarys_cache_key():
    """A library compiled with another flag is another file (generated code at GENERATED, the
    hand-written kernels at OPTIMISE), each loading and computing the same."""
    from analyser.numerics.ccompile import GENERATED, OPTIMISE, compile_c, compiler
    if compiler() is None:
        pytest.skip("no C compiler")
    source = "int three(void) { return 3; }\n"
    libs = [compile_c(source, "flag_probe", optimise=flag) for flag in (GENERATED, OPTIMISE)]
    assert GENERATED != OPTIMISE and libs[0]._name != libs[1]._name
    assert [lib.three() for lib in libs] == [3, 3]


def test_compiled_loops_share_the_cores_while_several_threads_run_them():
    """Inside `sharing_cores`, k Python threads divide the threads of the compiled loops (at
    least one each); the count is restored when a block ends, by an error too."""
    from analyser.numerics import ccompile
    full = ccompile.threads()
    with ccompile.sharing_cores():
        assert ccompile.threads() == full
        with pytest.raises(RuntimeError):
            with ccompile.sharing_cores():
                assert ccompile.threads() == max(1, full // 2)
                raise RuntimeError
        assert ccompile.threads() == full
    assert ccompile.threads() == full and ccompile._SHARING[0] == 0


def test_the_generators_version_holds_sympys_and_casadis(monkeypatch):
    """sympy (its cse) and casadi (its code generator) write the compiled code too: another version of
    either is another cache key."""
    import importlib.metadata

    from analyser.numerics import ccompile, enclosure

    before = ccompile.code_version(enclosure)
    real = importlib.metadata.version
    for package in ("sympy", "casadi"):
        monkeypatch.setattr(importlib.metadata, "version", lambda name, p=package: "0.0" if name == p else real(name))
        assert ccompile.code_version(enclosure) != before, package
    monkeypatch.setattr(importlib.metadata, "version", real)
    assert ccompile.code_version(enclosure) == before
