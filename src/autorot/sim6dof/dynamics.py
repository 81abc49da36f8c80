"""The compiled right-hand side ``x_dot = f(x, u)`` of the 6-DOF model and its RK4 integrator.

One evaluation: joint transforms and body velocities of the tree; blade-element loads of every blade
(:mod:`~autorot.sim6dof.blades`) with the Pitt-Peters inflow; tail rotor, fuselage and tails;
gravity on every body; bias forces (RNEA) and joint-space inertia (CRBA); then ``H q_ddot = tau - C``
solved with the accelerations of the constrained coordinates prescribed to zero (governed rotor,
held fuselage) according to the :class:`~autorot.sim6dof.state.Mode`. The fixed-step RK4 scheme
(one control value per step, zero-order hold) renormalises the quaternion after each step.

``m`` is the tuple :meth:`HelicopterModel.args() <autorot.sim6dof.helicopter.HelicopterModel.args>`.

Why compiled (design.md rule 11, measured by ``benchmarks/sim6dof.py``): run interpreted
(``NUMBA_DISABLE_JIT=1``) one evaluation takes ~2.5 ms -- ~1400 Python-level calls, the per-element
airfoil look-ups, the blade loops and the sequential tree recursions (RNEA/CRBA over 10 bodies cannot
be vectorised across bodies) -- i.e. ~27 s for 10 s of flight; the budget is 5 s / 11 280 evaluations
= 0.44 ms per evaluation, below the cost of the ~600 small numpy calls of the tree algorithms alone.
Compiled, one evaluation takes ~60 us (10 s of flight in ~0.6 s).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .airframe import airframe_loads
from .blades import blade_loads
from .helicopter import Param
from .inflow import ground_effect_inflow, inflow_derivative, mass_flow
from .multibody import (
    cholesky_solve,
    crba,
    rnea_bias,
    rotation_about,
    tree_kinetic_energy,
    tree_momentum,
    tree_transforms,
    tree_velocities,
)
from .rigid_body import quat_derivative, quat_normalize, quat_to_dcm
from .state import Mode, Output, State
from .tail_rotor import tail_rotor_loads

__all__ = ["rhs", "rk4_step", "integrate", "mechanics"]

_ENGINE_OFF = int(Mode.ENGINE_OFF)
_ENGINE_ON = int(Mode.ENGINE_ON)
_BODY_FIXED = int(Mode.BODY_FIXED)
_NOUT = int(Output.SIZE)
_B0 = int(State.BLADES)


@njit(cache=True)
def _joint_vectors(x, nb):
    nj = 1 + 2 * nb
    qj = np.empty(nj)
    qdj = np.empty(nj)
    qj[0] = x[State.PSI]
    qdj[0] = x[State.OMEGA]
    for k in range(nb):
        qj[1 + 2 * k] = x[_B0 + k]
        qj[2 + 2 * k] = x[_B0 + nb + k]
        qdj[1 + 2 * k] = x[_B0 + 2 * nb + k]
        qdj[2 + 2 * k] = x[_B0 + 3 * nb + k]
    return qj, qdj


@njit(cache=True)
def _solve_free(h, b, free):
    """Solve ``h q = b`` for the coordinates with ``free`` set; the others are held at zero."""
    n = h.shape[0]
    idx = np.empty(n, dtype=np.int64)
    nf = 0
    for i in range(n):
        if free[i]:
            idx[nf] = i
            nf += 1
    hr = np.empty((nf, nf))
    br = np.empty(nf)
    for a in range(nf):
        br[a] = b[idx[a]]
        for c in range(nf):
            hr[a, c] = h[idx[a], idx[c]]
    y = cholesky_solve(hr, br)
    out = np.zeros(n)
    for a in range(nf):
        out[idx[a]] = y[a]
    return out


@njit(cache=True)
def rhs(x, u, mode, m):
    """State derivative and outputs.

    Parameters
    ----------
    x : (n,) state (:mod:`autorot.sim6dof.state`).
    u : (4,) controls, rad (:class:`~autorot.sim6dof.state.Control`).
    mode : int, a :class:`~autorot.sim6dof.state.Mode`.
    m : tuple, the model arrays.

    Returns
    -------
    x_dot : (n,)
    out : (Output.SIZE,)  diagnostic outputs (:class:`~autorot.sim6dof.state.Output`).
    """
    (P, parent, axis, xt_e, xt_r, inertia, ex, edx, elift, tr_r, tr_dr, tr_cos, tr_sin, fstep, tcl, tcd, cp) = m
    nb = int(P[Param.NB])
    nbod = parent.shape[0]
    ndof = 6 + nbod - 1
    rho = P[Param.RHO]
    radius = P[Param.R]
    aero = P[Param.AERO] != 0.0
    out = np.zeros(_NOUT)

    q = quat_normalize(x[State.Q0 : State.Q3 + 1].copy())
    c_eb = quat_to_dcm(q)
    vb = x[State.U : State.W + 1].copy()
    wb = x[State.P : State.R + 1].copy()
    v0 = np.empty(6)
    v0[:3] = wb
    v0[3:] = vb
    qj, qdj = _joint_vectors(x, nb)
    e, r = tree_transforms(qj, parent, axis, xt_e, xt_r)
    vel = tree_velocities(v0, qdj, parent, axis, e, r)
    # aerodynamics sees the velocity relative to the air: a uniform wind shifts every body's velocity by the
    # same translation (tree_velocities is linear in the base velocity); inertia and gravity use ``vel``
    wind_b = c_eb.T @ np.array([P[Param.WIND_N], P[Param.WIND_E], P[Param.WIND_D]])
    vb_air = vb - wind_b
    v0_air = v0.copy()
    v0_air[3:] = vb_air
    vel_air = tree_velocities(v0_air, qdj, parent, axis, e, r)

    fext = np.zeros((nbod, 6))
    # gravity on every body, expressed in its own coordinates
    gb = np.empty((nbod, 3))
    gz = np.zeros(3)
    gz[2] = P[Param.G]
    gb[0] = c_eb.T @ gz
    for i in range(1, nbod):
        gb[i] = e[i] @ gb[parent[i]]
    for i in range(nbod):
        mi = inertia[i, 3, 3]
        if mi > 0.0:
            com = np.array([inertia[i, 2, 4], inertia[i, 0, 5], inertia[i, 1, 3]]) / mi
            fg = mi * gb[i]
            fext[i, 0] = com[1] * fg[2] - com[2] * fg[1]
            fext[i, 1] = com[2] * fg[0] - com[0] * fg[2]
            fext[i, 2] = com[0] * fg[1] - com[1] * fg[0]
            fext[i, 3:] += fg

    psi = x[State.PSI]
    omega = x[State.OMEGA]
    th0 = u[0]
    th1c = u[1]
    th1s = u[2]
    pedal = u[3]
    vin = x[State.INFLOW_0 : State.INFLOW_C + 1].copy()
    e_j = rotation_about(axis[1], psi).T  # S -> hub coordinates
    vhub_s = e_j.T @ vel_air[1][3:]
    vx_hub = math.sqrt(vhub_s[0] ** 2 + vhub_s[1] ** 2)
    vc_hub = vhub_s[2]
    # ground effect on the uniform inflow the blades see (inflow.py): hub height above the ground z = 0
    hub_height = -(x[State.Z] + c_eb[2, 0] * xt_r[1, 0] + c_eb[2, 1] * xt_r[1, 1] + c_eb[2, 2] * xt_r[1, 2])
    v0_blade, f_g = ground_effect_inflow(vin[0], hub_height, radius, P[Param.HUB_Z0], P[Param.GROUND_EFFECT])
    thrust = 0.0
    ms = 0.0
    mc = 0.0
    qrot = 0.0
    alpha_mean = 0.0
    if aero:
        for k in range(nb):
            fl = 2 + 2 * k
            bl = 3 + 2 * k
            e_sb = e[bl] @ e[fl] @ e_j
            p_hinge = e_j.T @ r[fl]
            psi_k = psi + 2.0 * math.pi * k / nb
            fk, sk = blade_loads(
                e_sb,
                p_hinge,
                vel_air[bl],
                psi_k,
                th0,
                th1c,
                th1s,
                v0_blade,
                vin[1],
                vin[2],
                rho,
                P[Param.A_SOUND],
                radius,
                P[Param.E],
                P[Param.CHORD],
                P[Param.TWIST],
                ex,
                edx,
                elift,
                fstep,
                tcl,
                tcd,
                cp,
            )
            fext[bl] += fk
            thrust += sk[0]
            ms += sk[1]
            mc += sk[2]
            qrot += sk[3]
            alpha_mean += sk[4] / nb
    area = math.pi * radius * radius
    v1, vm, chi = mass_flow(
        vin[0], thrust, vx_hub, vc_hub, rho, area, P[Param.KAPPA], P[Param.VRS] != 0.0, P[Param.V_FLOOR]
    )
    forcing = np.array([thrust, ms / radius, mc / radius])
    vin_dot = inflow_derivative(vin, forcing, v1, vm, chi, rho, area, radius)

    # tail rotor (geared to the main rotor), fuselage, tails
    tau = np.zeros(ndof)
    r_tr = np.array([P[Param.TR_X], P[Param.TR_Y], P[Param.TR_Z]])
    omega_tr = P[Param.TR_GEAR] * omega
    tr_thrust = 0.0
    tr_torque = 0.0
    vtr_dot = 0.0
    if aero:
        v_trhub = vb_air + np.cross(wb, r_tr)
        ftr, tr_thrust, tr_torque, vtr_dot = tail_rotor_loads(
            v_trhub,
            omega_tr,
            pedal,
            x[State.INFLOW_TR],
            rho,
            P[Param.A_SOUND],
            P[Param.TR_R],
            P[Param.TR_CHORD],
            P[Param.TR_NB],
            P[Param.TR_TWIST],
            P[Param.TIP_LOSS],
            tr_r,
            tr_dr,
            tr_cos,
            tr_sin,
            fstep,
            tcl,
            tcd,
            cp,
            P[Param.V_FLOOR],
        )
        fext[0, :3] += np.cross(r_tr, ftr)
        fext[0, 1] -= tr_torque  # shaft torque reaction about the tail-rotor axis (+y)
        fext[0, 3:] += ftr
        tau[6] -= P[Param.TR_GEAR] * tr_torque  # the main rotor drives the tail rotor
        ht = np.array([P[Param.HT_X], P[Param.HT_Y], P[Param.HT_Z]])
        vt = np.array([P[Param.VT_X], P[Param.VT_Y], P[Param.VT_Z]])
        faf, maf = airframe_loads(
            vb_air,
            wb,
            rho,
            P[Param.F_AREA],
            P[Param.S_LIFT],
            P[Param.S_SIDE],
            P[Param.HT_AREA],
            P[Param.HT_SLOPE],
            ht,
            P[Param.VT_AREA],
            P[Param.VT_SLOPE],
            vt,
            P[Param.TAIL_CD0],
        )
        fext[0, :3] += maf
        fext[0, 3:] += faf

    cbias = rnea_bias(vel, qdj, parent, axis, e, r, inertia, fext)
    h = crba(parent, axis, e, r, inertia)
    lag_c = P[Param.LAG_C]
    for k in range(nb):
        tau[8 + 2 * k] -= lag_c * x[_B0 + 3 * nb + k]
    b = tau - cbias
    free = np.ones(ndof, dtype=np.bool_)
    if mode == _ENGINE_OFF:
        qdd = _solve_free(h, b, free)
    else:
        free[6] = False
        qdd_gov = _solve_free(h, b, free)
        if mode == _BODY_FIXED:
            free[:6] = False
            qdd = _solve_free(h, b, free)
        else:
            qdd = qdd_gov
        drive = 0.0
        for c in range(ndof):
            drive += h[6, c] * qdd[c]
        drive -= b[6]
        out[Output.DRIVE_TORQUE] = drive
        out[Output.DRIVE_POWER] = drive * omega
        for c in range(6):
            out[Output.FREE_PDOT + c] = qdd_gov[c]
    if mode == _ENGINE_OFF:
        for c in range(6):
            out[Output.FREE_PDOT + c] = qdd[c]

    xd = np.zeros(x.shape[0])
    xd[State.X : State.Z + 1] = c_eb @ vb
    xd[State.Q0 : State.Q3 + 1] = quat_derivative(q, wb)
    xd[State.P : State.R + 1] = qdd[0:3]
    xd[State.U : State.W + 1] = qdd[3:6]
    xd[State.PSI] = omega
    xd[State.OMEGA] = qdd[6]
    xd[State.INFLOW_0 : State.INFLOW_C + 1] = vin_dot
    xd[State.INFLOW_TR] = vtr_dot
    for k in range(nb):
        xd[_B0 + k] = x[_B0 + 2 * nb + k]
        xd[_B0 + nb + k] = x[_B0 + 3 * nb + k]
        xd[_B0 + 2 * nb + k] = qdd[7 + 2 * k]
        xd[_B0 + 3 * nb + k] = qdd[8 + 2 * k]

    out[Output.THRUST] = thrust
    out[Output.ROTOR_TORQUE] = qrot
    out[Output.ROTOR_POWER] = qrot * omega
    out[Output.TR_THRUST] = tr_thrust
    out[Output.TR_TORQUE] = tr_torque
    out[Output.TR_POWER] = tr_torque * omega_tr
    out[Output.MS] = ms
    out[Output.MC] = mc
    out[Output.V_EFF] = v1
    out[Output.CHI] = chi
    out[Output.MEAN_ALPHA] = alpha_mean
    out[Output.GROUND_EFFECT] = f_g
    return xd, out


@njit(cache=True)
def rk4_step(x, u, dt, mode, m):
    """One classical RK4 step of length ``dt`` (s) with constant controls; returns ``(x_new, out)``.

    ``out`` holds the outputs at the start of the step.
    """
    k1, out = rhs(x, u, mode, m)
    k2, _ = rhs(x + 0.5 * dt * k1, u, mode, m)
    k3, _ = rhs(x + 0.5 * dt * k2, u, mode, m)
    k4, _ = rhs(x + dt * k3, u, mode, m)
    xn = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    xn[State.Q0 : State.Q3 + 1] = quat_normalize(xn[State.Q0 : State.Q3 + 1].copy())
    return xn, out


@njit(cache=True)
def integrate(x0, u, dt, nsteps, mode, m):
    """``nsteps`` RK4 steps with constant controls; returns the final state and the step-averaged outputs.

    The average is the mean of the outputs at the start of each step (a rectangle rule over the
    interval, exact for the mean of a periodic signal sampled uniformly over whole periods).
    """
    x = x0.copy()
    acc = np.zeros(_NOUT)
    for _ in range(nsteps):
        x, out = rk4_step(x, u, dt, mode, m)
        acc += out
    return x, acc / nsteps


@njit(cache=True)
def mechanics(x, m):
    """Kinetic energy (J), gravitational potential energy (J) and the total momentum in earth axes.

    Returns ``(T, V, momentum)`` with ``momentum = (angular about the earth origin (3); linear (3))``,
    kg m^2/s and kg m/s; used by the conservation tests.
    """
    (P, parent, axis, xt_e, xt_r, inertia, ex, edx, elift, tr_r, tr_dr, tr_cos, tr_sin, fstep, tcl, tcd, cp) = m
    nb = int(P[Param.NB])
    q = quat_normalize(x[State.Q0 : State.Q3 + 1].copy())
    c_eb = quat_to_dcm(q)
    v0 = np.empty(6)
    v0[:3] = x[State.P : State.R + 1]
    v0[3:] = x[State.U : State.W + 1]
    qj, qdj = _joint_vectors(x, nb)
    e, r = tree_transforms(qj, parent, axis, xt_e, xt_r)
    vel = tree_velocities(v0, qdj, parent, axis, e, r)
    ke = tree_kinetic_energy(vel, inertia)
    hb = tree_momentum(vel, parent, e, r, inertia)
    pos = x[State.X : State.Z + 1]
    lin = c_eb @ hb[3:]
    ang = c_eb @ hb[:3] + np.cross(pos, lin)
    # potential: -sum m_i g z_i (z down), with each body's centre of mass in earth axes
    pe = 0.0
    g = P[Param.G]
    nbod = parent.shape[0]
    rot = np.empty((nbod, 3, 3))
    org = np.empty((nbod, 3))
    rot[0] = np.eye(3)
    org[0] = 0.0
    for i in range(1, nbod):
        rot[i] = rot[parent[i]] @ e[i].T
        org[i] = org[parent[i]] + rot[parent[i]] @ r[i]
    for i in range(nbod):
        mi = inertia[i, 3, 3]
        if mi > 0.0:
            com = np.array([inertia[i, 2, 4], inertia[i, 0, 5], inertia[i, 1, 3]]) / mi
            pe_z = pos[2] + (c_eb @ (org[i] + rot[i] @ com))[2]
            pe -= mi * g * pe_z
    mom = np.empty(6)
    mom[:3] = ang
    mom[3:] = lin
    return ke, pe, mom
