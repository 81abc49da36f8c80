"""The 3-DOF model as CasADi SX expressions, built from the same shared equations as the numpy/numba model.

The implicit inflow becomes two algebraic variables with residual equations, as a direct method needs them:
``tau`` (signed nu_h, m/s) with the thrust balance of :func:`autorot.model.rotor.thrust_balance_residual`, and
``f_mom`` (the momentum-theory root) with :func:`autorot.model.rotor.momentum_residual`. The blended inflow ratio
and the state derivatives are then the shared functions evaluated on symbols; nothing is re-typed here.

The mass and the steady wind (:data:`ENVIRONMENT`) can be symbols too, so that one built solver serves every
mass and wind of a Monte-Carlo sweep: the parameter vector is the model's, with those entries replaced.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..model import ModelParams, Param
from ..model.longitudinal import derivatives_given_inflow, induced_velocity_inputs
from ..model.rotor import blended_inflow_ratio, momentum_residual, thrust_balance_residual

__all__ = ["ENVIRONMENT", "casadi_dynamics", "environment_values", "symbolic_parameters"]

#: The model parameters a built direct solver takes per solve, in this order: the mass and the steady wind.
ENVIRONMENT = (Param.MASS, Param.WIND_X, Param.WIND_Z)

try:  # numpy ufuncs on CasADi symbols return CasADi symbols (the shared equations call np.sqrt etc.)
    ca.GlobalOptions.setNumpyMode(1)
except AttributeError:  # older CasADi: legacy behaviour is the same for symbols
    pass


def environment_values(params: ModelParams) -> np.ndarray:
    """The :data:`ENVIRONMENT` entries of ``params`` (kg, m/s, m/s): the values of the symbols."""
    return np.array([params.vector[i] for i in ENVIRONMENT])


def symbolic_parameters(params: ModelParams, env: ca.SX | None = None) -> list:
    """``params.vector`` as Python floats (so that float * SX stays SX), with the :data:`ENVIRONMENT` entries
    replaced by the symbols ``env`` (3,) when given."""
    p = params.vector.tolist()
    if env is not None:
        for k, i in enumerate(ENVIRONMENT):
            p[i] = env[k]
    return p


def casadi_dynamics(params: ModelParams, *, environment: bool = False) -> ca.Function:
    """``f(x[6], u[2], z[2]) -> (xdot[6], residual[2])`` with z = (tau, f_mom); residual = 0 on the model.

    ``environment=True`` adds a fourth input ``env[3]``, the :data:`ENVIRONMENT` values (mass kg, wind_x and
    wind_z m/s), which then replace those of ``params``.
    """
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 2)
    z = ca.SX.sym("z", 2)
    env = ca.SX.sym("env", len(ENVIRONMENT)) if environment else None
    p = symbolic_parameters(params, env)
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
    inputs, names = ([x, u, z, env], ["x", "u", "z", "env"]) if env is not None else ([x, u, z], ["x", "u", "z"])
    return ca.Function("autorot_3dof", inputs, [xdot, residual], names, ["xdot", "residual"])
