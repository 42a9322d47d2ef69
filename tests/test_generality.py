"""Nothing in analyser knows the 3-RPR: a 4-DOF robot made of two independent two-legged planar
robots has 2 x 2 = 4 DKM solutions, 4 aspects (the signs of y1 and y2), one basic region
per aspect over one joint-space domain, and 4 uniqueness domains."""

import textwrap

import numpy as np

from analyser import compile_robot, load_robot, solve_dkm
from analyser import Options, analyse

TWIN = textwrap.dedent('''
    import sympy as sp
    from analyser import Robot

    def make(d=10.0):
        x1, y1, x2, y2 = sp.symbols("x1 y1 x2 y2")
        r = sp.symbols("r1 r2 r3 r4")
        legs = [x1**2 + y1**2, (x1 - d)**2 + y1**2, x2**2 + y2**2, (x2 - d)**2 + y2**2]
        return Robot(name="twin", pose=(x1, y1, x2, y2), joints=r,
                     equations=tuple(l - q**2 for l, q in zip(legs, r)),
                     joint_limits=((4, 12),) * 4,
                     pose_box={x1: (-12, 22), y1: (-12, 12), x2: (-12, 22), y2: (-12, 12)})
''')


def test_four_dof_robot(tmp_path):
    path = tmp_path / "twin.py"
    path.write_text(TWIN)
    robot = load_robot(path)
    kin = compile_robot(robot)
    res = solve_dkm(kin, [8.0, 7.0, 6.0, 9.0])
    assert len(res) == 4 and sorted(np.sign(res.det_A)) == [-1, -1, 1, 1]
    a = analyse(robot, Options(depth=3, check_samples=500), progress=False)
    assert len(a.aspects.aspects) == 4
    d = a.domains
    assert len(d.regions) == 4 and sorted(r.aspect for r in d.regions) == [0, 1, 2, 3]
    with_solutions = [j for j in d.joint_domains if j.solutions]
    assert [(j.solutions, j.solutions_per_aspect, j.regions_per_aspect) for j in with_solutions] == \
        [(4, (1, 1, 1, 1), (1, 1, 1, 1))]
    assert len(d.uniqueness_domains) == 4
    c = a.checks
    assert c["count_mismatch"] == c["wrong_domain"] == c["two_in_one_region"] == 0
    assert c["two_in_one_uniqueness_domain"] == c["w_q_disagreement"] == 0
