"""The 3-DOF model as CasADi SX expressions, built from the same shared equations as the numpy/numba model.

The implicit inflow becomes two algebraic variables with residual equations, as a direct method needs them:
``tau`` (signed nu_h, m/s) with the thrust balance of :func:`autorot.model.rotor.thrust_balance_residual`, and
``f_mom`` (the momentum-theory root) with :func:`autorot.model.rotor.momentum_residual`. The blended inflow ratio
and the state derivatives are then the shared functions evaluated on symbols; nothing is re-typed here.
"""

from __future__ import annotations

import casadi as ca

from ..model import ModelParams, Param
from ..model.longitudinal import derivatives_given_inflow, induced_velocity_inputs
from ..model.rotor import blended_inflow_ratio, momentum_residual, thrust_balance_residual

__all__ = ["casadi_dynamics"]

try:  # numpy ufuncs on CasADi symbols return CasADi symbols (the shared equations call np.sqrt etc.)
    ca.GlobalOptions.setNumpyMode(1)
except AttributeError:  # older CasADi: legacy behaviour is the same for symbols
    pass


def casadi_dynamics(params: ModelParams) -> ca.Function:
    """``f(x[6], u[2], z[2]) -> (xdot[6], residual[2])`` with z = (tau, f_mom); residual = 0 on the model."""
    p = params.vector.tolist()  # Python floats, so that float * SX stays SX
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 2)
    z = ca.SX.sym("z", 2)
    tau, f_mom = z[0], z[1]
    uu, ww, omega_r, kappa_fg = induced_velocity_inputs(x[0], x[1], x[2], x[3], x[5], p)
    vc = -ww / tau
    vx = ca.fabs(uu) / ca.fabs(tau)
    f_i = blended_inflow_ratio(f_mom, vc, vx, p[Param.BLEND_WIDTH])
    residual = ca.vertcat(
        thrust_balance_residual(tau, f_i, uu, ww, u[0], u[1], omega_r, kappa_fg, p),
        momentum_residual(f_mom, vc, vx),
    )
    xdot = ca.vertcat(*derivatives_given_inflow(x[0], x[1], x[2], x[3], x[4], x[5], u[0], u[1], tau * f_i, p))
    return ca.Function("autorot_3dof", [x, u, z], [xdot, residual], ["x", "u", "z"], ["xdot", "residual"])
