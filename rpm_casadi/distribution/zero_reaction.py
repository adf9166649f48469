"""The zero-reaction split and the load on the reconfigurable joint (CasADi SX).

In the four base coordinates q4 the four actuators are not redundant:
``F = J4^-T tau4`` is the unique split with which the mechanism follows the motion
even without the mode constraint, so the reconfigurable joint (the upper U joint
of limb 3) carries no load. Any other F that satisfies the mode's equations
``J^T F = tau`` leaves a residual in q4 that the joint must supply:

    M4 qdd4 + h4 = J4^T F + grad(g) mu,   g(q4) = sin(phi) sin(theta - d4) = 0,

so ``mu = grad(g) . (tau4 - J4^T F) / |grad(g)|^2`` [N m]. grad(g) shrinks as
sin(theta - d4) in 1R2T and sin(phi) in 2R1T near the switch configuration, where
it vanishes: there mu is reported infinite unless the residual is zero. A residual
below 1e-10 relative to tau4 counts as zero (no load).
"""

from __future__ import annotations

import casadi as ca

__all__ = ["zero_reaction_sx", "reaction_sx", "EPS_GRAD"]

#: |grad g| below this counts as the switch configuration (the joint's constraint is singular).
EPS_GRAD = 1e-12


def zero_reaction_sx(J4: ca.SX, tau4: ca.SX) -> ca.SX:
    """``F = J4^-T tau4``: J4 (4, 4), tau4 (4,) -> F (4,)."""
    return ca.solve(J4.T, tau4)


def reaction_sx(F: ca.SX, J4: ca.SX, tau4: ca.SX, grad_g: ca.SX) -> ca.SX:
    """Multiplier mu of the reconfigurable joint's constraint for forces F [N m]."""
    r = tau4 - ca.mtimes(J4.T, F)
    g2 = ca.dot(grad_g, grad_g)
    # A residual at round-off level is no load (also near the switch, where 1/|grad g| would amplify it).
    unloaded = ca.norm_2(r) <= 1e-10 * (1 + ca.norm_2(tau4))
    loaded = ca.if_else(ca.sqrt(g2) > EPS_GRAD, ca.dot(grad_g, r) / ca.if_else(g2 > 0, g2, 1.0), ca.inf)
    return ca.if_else(unloaded, 0.0, loaded)
