"""Tolerances of the continuation of DKM solutions, named once.

A continuation step has converged when its last Newton step is below LAST_STEP_TOL relative
to 1 + |X| (the pose's own scale) and below CONTRACTION times its first: Newton then
contracts quadratically, and the pose is within about LAST_STEP_TOL^2 (relative) of the
solution. They are relative to the pose, so they do not depend on how F is written.
"""

LAST_STEP_TOL = 1e-7
CONTRACTION = 0.1
