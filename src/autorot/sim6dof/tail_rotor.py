"""Tail rotor: rigid-hub blade-element disc with uniform dynamic inflow (compiled), spec B.5.

"Modelled like the main rotor but rigid hub and no VRS correction": the same NACA 0012 table,
blade-element loads at ``n_r`` radial x ``n_psi`` azimuth stations (each station stands for
``N_TR / n_psi`` blades, i.e. the loads are averaged over a revolution -- at ~1300 rpm a revolution
takes 8 main-rotor time steps, so resolving individual tail-rotor blades would only alias), and a
one-state Pitt-Peters uniform inflow ``rho A R M11 v_dot = T - 2 rho A V v`` with the momentum mass
flow ``V = sqrt(V_ip^2 + (V_n + v)^2)`` (no VRS correction, as in the paper).

Geometry: thrust axis ``n = +y_body`` (the thrust pushes the tail to starboard, against the torque
reaction of the counter-clockwise main rotor); the rotor turns about +n, so the top blade moves aft.
Blade azimuth stations ``e_r = cos(psi) z_b + sin(psi) x_b``, tangential ``e_t = n x e_r``.
The rigid disc's 1/rev hub moments are not transmitted (the S-58 tail rotor is articulated); the
thrust, the in-plane force and the shaft torque are.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .airfoil import cl_cd_scalar

__all__ = ["tail_rotor_loads"]


@njit(cache=True)
def tail_rotor_loads(
    v_hub,
    omega_tr,
    pedal,
    v_tr,
    rho,
    a_sound,
    radius,
    chord,
    n_blades,
    twist,
    tip_loss,
    tr_r,
    tr_dr,
    tr_cos,
    tr_sin,
    fstep,
    tcl,
    tcd,
    cp,
    v_floor,
):
    """Tail-rotor loads and inflow derivative.

    Parameters
    ----------
    v_hub : (3,) velocity of the tail-rotor hub relative to the air, body axes, m/s.
    omega_tr : tail-rotor speed, rad/s.
    pedal : tail-rotor collective pitch at 0.75 R_TR, rad (positive: thrust to starboard).
    v_tr : uniform induced velocity (state), m/s, positive against the thrust.
    tr_r, tr_dr : radial stations and widths, m.  tr_cos, tr_sin : azimuth stations.

    Returns
    -------
    force : (3,) body axes, N, at the tail-rotor hub.
    thrust : N along +y_body.  torque : absorbed shaft torque, N m.  v_dot : m/s^2.
    """
    force = np.zeros(3)
    vn_hub = v_hub[1]
    torque = 0.0
    n_psi = tr_cos.shape[0]
    scale = n_blades / n_psi
    half_rho_c = 0.5 * rho * chord
    for i in range(n_psi):
        c = tr_cos[i]
        s = tr_sin[i]
        # e_r = (s, 0, c), e_t = n x e_r = (c, 0, -s)
        vt_hub = v_hub[0] * c - v_hub[2] * s
        vr_hub = v_hub[0] * s + v_hub[2] * c
        for j in range(tr_r.shape[0]):
            r = tr_r[j]
            ut = vt_hub + omega_tr * r
            up = vn_hub + v_tr
            ur = -vr_hub
            un2 = ut * ut + up * up
            un = math.sqrt(un2)
            theta = pedal + twist * (r / radius - 0.75)
            alpha = theta - math.atan2(up, ut)
            cl, cd = cl_cd_scalar(alpha, un / a_sound, fstep, tcl, tcd, cp)
            q = half_rho_c * tr_dr[j]
            lf = 1.0 if r <= tip_loss * radius else 0.0
            dl = q * cl * un * lf
            um = math.sqrt(un2 + ur * ur)
            dd = q * cd * um
            # components along (e_t, n, e_r); the air moves at (-ut, -up, ur) relative to the element
            ft = -dl * up - dd * ut
            fn = dl * ut - dd * up
            fr = dd * ur
            force[0] += scale * (ft * c + fr * s)
            force[1] += scale * fn
            force[2] += scale * (-ft * s + fr * c)
            torque -= scale * r * ft
    thrust = force[1]
    area = math.pi * radius * radius
    vn = vn_hub + v_tr
    vip2 = v_hub[0] * v_hub[0] + v_hub[2] * v_hub[2]
    vmf = math.sqrt(vip2 + vn * vn)
    if vmf < v_floor:
        vmf = v_floor
    m11 = 128.0 / (75.0 * math.pi)
    v_dot = (thrust / (rho * area) - 2.0 * vmf * v_tr) / (radius * m11)
    return force, thrust, torque, v_dot
