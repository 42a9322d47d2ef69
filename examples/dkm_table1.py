"""All direct-kinematic solutions of the paper's Table 1, and a sweep over one geometry parameter.

    python examples/dkm_table1.py
"""

import numpy as np

from analyser import compile_robot, load_robot, solve_dkm

q = [14.98, 15.38, 12.0]
print(solve_dkm(compile_robot(load_robot("rpr3")), q))

# How many assembly modes does Table 1's joint vector have as the platform side B1B2 changes?
for l2 in np.linspace(15.0, 19.0, 9):
    kin = compile_robot(load_robot("rpr3", b1b2=float(l2)))
    print(f"B1B2 = {l2:5.2f}: {len(solve_dkm(kin, q))} real solutions")
