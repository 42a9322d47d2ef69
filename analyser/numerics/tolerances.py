"""Every tolerance of the direct kinematics, named once, each relative to the equations' own scale.

Two scales, both computed from the equations at the point where they are used, so that no
tolerance depends on the units of the robot or on the form of F (squared or unsquared
leg lengths, one equation multiplied by a constant):

* the magnitude of an equation, |F_i|~ = its value with every sum taken as a sum of
  absolute values (`analyser.numerics.translate.to_casadi_magnitude`): what rounding errors
  in F_i are relative to. A residual is relative when divided by it.
* the length scale of an unknown, L_j = min_i |F_i|~ / |dF_i/dz_j|~: how far z_j moves before
  an equation changes by its own size (`analyser.numerics.tracker`). A distance between
  points is relative when each coordinate's difference is divided by it.
"""

from __future__ import annotations

__all__ = ["RESIDUAL", "IKM_MATCH", "REAL", "SINGULAR_REAL", "NEARLY_REAL", "SAME_POINT", "ROUNDING", "DISTINCT",
           "NEAR_SINGULAR_COND",
           "TRACE", "CERTIFY_RADIUS", "ON_PATH", "CORRECTED", "STEP_CONVERGED", "MAX_JUMP",
           "LAST_STEP_TOL", "CONTRACTION"]

# a real solution: max_i |F_i| / |F_i|~ after the Newton polish (rounding leaves about 1e-15)
RESIDUAL = 1e-10

# a pose X is in the working mode of an IKM branch g_i when it reproduces the joint:
# |g_i(X) - q_i| <= IKM_MATCH (hi_i - lo_i), relative to the span of the joint's limits (a
# branch is ill-conditioned where it meets another, a leg stretched: both then hold)
IKM_MATCH = 1e-6

# an endpoint is a real candidate when |Im z_j| <= REAL L_j for every unknown; for an endpoint
# whose path stalled near t = 1 (at a real double point) the bound is SINGULAR_REAL
REAL = 1e-6
SINGULAR_REAL = 1e-2

# a complex endpoint with |Im z_j| <= NEARLY_REAL L_j: a complex pair almost real, so the
# joint vector lies close to the image of the singular surface
NEARLY_REAL = 1e-3

# two points are one when |z_j - z'_j| <= SAME_POINT L_j for every unknown (paths that collide,
# poses that Newton merged, monodromy's new points)
SAME_POINT = 1e-7

# ... but two polished solutions are distinct, whatever SAME_POINT says, when some pose axis
# differs by more than DISTINCT times the sum of their first-order error bounds
# |A^-1| (|F| + ROUNDING |F|~) (the rounding of F taken as ROUNDING times its magnitude). The
# length scale L_j grows without bound where every dF_i/dz_j vanishes (rpr2 on its base line),
# so SAME_POINT L_j alone would merge two regular solutions far apart; at a double root the
# bound is as large as the distance to it, and the two stay one
ROUNDING = 1e-15
DISTINCT = 100.0

# a solution is near-singular when the condition number of A, with its rows divided by the
# equations' magnitudes and its columns multiplied by the length scales (a number without
# units), exceeds this
NEAR_SINGULAR_COND = 1e6

# the trace test passes when the trace at the pencil's midpoint misses the mean of its ends by
# at most TRACE times the sum of the points' magnitudes
TRACE = 1e-8

# the Krawczyk box around an approximate solution: radius CERTIFY_RADIUS L_j per unknown
# (widened tenfold, up to three times, while the test fails)
CERTIFY_RADIUS = 1e-9

# continuation along a joint path (`analyser.numerics.continuation.track`): the given X0 must solve
# F to ON_PATH (relative residual); a corrected point to CORRECTED; Newton stops when its step is
# below STEP_CONVERGED L_j; a step that moves a pose axis by more than MAX_JUMP L_j is halved
ON_PATH = 1e-6
CORRECTED = 1e-9
STEP_CONVERGED = 1e-12
MAX_JUMP = 0.1

# batched continuation of solutions along joint segments (`analyser.numerics.continuation.
# continue_along`): a step has converged when its last Newton step is below LAST_STEP_TOL relative
# to 1 + |X| and below CONTRACTION times its first (Newton contracts quadratically: the pose is then
# within about LAST_STEP_TOL^2 of the solution)
LAST_STEP_TOL = 1e-7
CONTRACTION = 0.1
