"""Blade-element aerodynamics of one rigid, twisted main-rotor blade (compiled).

Frames (spec model.md sec. 1, extended): the shaft frame S has x aft, y to starboard, z up along the
shaft; the rotor turns counter-clockwise seen from above (about +z_S), so blade k sits at azimuth
``psi_k = psi + 2 pi k / N_b`` from the tail and advances on the starboard side. The blade frame B has
its origin at the (coincident) flap and lag hinge, x along the feathering axis (span), y in the
direction of rotation, z normal to the blade; flap up and lag back are positive.

Per element (``N >= 10`` along the span, equal-area annuli) the air velocity relative to the element,
in blade axes, is ``U = v_air - (v_B + omega_B x r)`` with ``v_air`` the Pitt-Peters induced velocity
(:mod:`autorot.sim6dof.inflow`) along -z_S. The velocity normal to the span gives::

    U_T = -U_y (tangential, > 0 in normal flow),  U_P = -U_z (through the disc, > 0 down),
    alpha = theta - atan2(U_P, U_T)  in (-pi, pi]            (reverse flow: U_T < 0, |alpha| > 90 deg)

The lift (table ``cl(alpha, M)``, M from the normal velocity) acts normal to the normal velocity; the
drag acts along the **total** relative velocity with the total dynamic pressure, which is the yawed-
flow (radial-flow) drag of Johnson, *Helicopter Theory*, sec. 5.4 (independence principle for lift,
radial drag kept). Tip loss: elements outboard of ``B R`` carry drag but no lift (Johnson sec. 2.6.2);
no small-angle or disc-averaging assumption anywhere (every angle is an exact trigonometric one).

Blade pitch, with theta_0 the collective at 0.75 R (spec model.md sec. 1)::

    theta(r, psi_k) = theta_0 + theta_tw (r/R - 3/4) + theta_1c cos(psi_k) + theta_1s sin(psi_k)

measured about the feathering axis from a chord direction parallel to the shaft-normal plane, so that
flap and lag add no kinematic pitch (a feathering angle measured in the lagged-and-flapped blade frame
would add about ``beta * zeta``, 0.4 deg in hover, through the geometry of coincident hinges).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .airfoil import cl_cd_scalar

__all__ = ["element_layout", "blade_loads"]


def element_layout(radius: float, hinge: float, root: float, tip_loss: float, n: int):
    """Spanwise stations of the blade elements.

    Equal-area annuli from the root cut-out to ``B R`` (lifting) plus one drag-only element from
    ``B R`` to the tip (when ``B < 1``); equal areas put the stations where the loads are.

    Parameters
    ----------
    radius, hinge, root : float
        Rotor radius R, hinge offset e and root cut-out (radius from the shaft), m.
    tip_loss : float
        B, fraction of R that carries lift.
    n : int
        Number of elements (>= 10).

    Returns
    -------
    x, dx, lift : numpy.ndarray, shape (n,)
        Element mid-station (from the hinge, m), width (m) and lift factor (1 or 0).
    """
    if n < 10:
        raise ValueError(f"n_elements = {n}: the spec asks for at least 10 blade elements")
    if not hinge < root < tip_loss * radius <= radius:
        raise ValueError("need hinge offset < root cut-out < B R <= R")
    n_lift = n if tip_loss >= 1.0 else n - 1
    rb = np.sqrt(root**2 + (np.arange(n_lift + 1) / n_lift) * ((tip_loss * radius) ** 2 - root**2))
    if n_lift < n:
        rb = np.append(rb, radius)
    rmid = np.sqrt(0.5 * (rb[:-1] ** 2 + rb[1:] ** 2))
    lift = np.ones(n)
    lift[n_lift:] = 0.0
    return rmid - hinge, np.diff(rb), lift


@njit(cache=True)
def blade_loads(
    e_sb,
    p_hinge,
    v_b,
    psi_k,
    theta0,
    theta1c,
    theta1s,
    v0,
    vs,
    vc,
    rho,
    a_sound,
    radius,
    hinge,
    chord,
    twist,
    ex,
    edx,
    elift,
    fstep,
    tcl,
    tcd,
    cp,
):
    """Aerodynamic loads of one blade.

    Parameters
    ----------
    e_sb : (3, 3) rotation of coordinates, shaft frame S -> blade frame B.
    p_hinge : (3,) hinge position in S, m.
    v_b : (6,) spatial velocity of the blade (angular; linear at the hinge), B coordinates.
    psi_k : azimuth of the blade from the tail, rad.
    theta0, theta1c, theta1s : collective (at 0.75 R) and cyclic pitch, rad.
    v0, vs, vc : Pitt-Peters induced velocities, m/s.
    ex, edx, elift : element stations from the hinge (m), widths (m), lift factors.
    fstep, tcl, tcd, cp : airfoil table (see :mod:`autorot.sim6dof.airfoil`).

    Returns
    -------
    fext : (6,) spatial force on the blade at the hinge, B coordinates (N m; N).
    sums : (5,) thrust along +z_S (N), M_s = sum F_z y_S, M_c = sum F_z x_S (N m), absorbed torque
        Q about z_S (N m), and the lift-weighted mean angle of attack (rad, diagnostic).
    """
    fext = np.zeros(6)
    sums = np.zeros(5)
    wy, wz = v_b[1], v_b[2]
    ux, uy, uz = v_b[3], v_b[4], v_b[5]
    cpsi = math.cos(psi_k)
    spsi = math.sin(psi_k)
    # pitch reference: the chord at zero pitch lies along z_S x (feathering axis), i.e. parallel to the
    # shaft-normal plane; gamma is the angle from y_B to that reference about x_B (zero unless the
    # blade is both coned and lagged), so theta is free of kinematic pitch-flap-lag coupling (delta_3
    # = 0, as in the 3-DOF model) -- otherwise lag back with coning would add ~beta*zeta of pitch
    tx = -e_sb[0, 1]
    ty = e_sb[0, 0]
    ref_y = e_sb[1, 0] * tx + e_sb[1, 1] * ty
    ref_z = e_sb[2, 0] * tx + e_sb[2, 1] * ty
    gamma = math.atan2(ref_z, ref_y)
    pitch_cyc = theta0 + theta1c * cpsi + theta1s * spsi + gamma
    half_rho_c = 0.5 * rho * chord
    lift_sum = 0.0
    alpha_sum = 0.0
    for j in range(ex.shape[0]):
        x = ex[j]
        # element position in S (B x axis expressed in S is row 0 of e_sb)
        px = p_hinge[0] + x * e_sb[0, 0]
        py = p_hinge[1] + x * e_sb[0, 1]
        lam = v0 + vs * py / radius + vc * px / radius
        # air velocity: -lam along z_S, in B coordinates = -lam * (column 2 of e_sb)
        ax = -lam * e_sb[0, 2]
        ay = -lam * e_sb[1, 2]
        az = -lam * e_sb[2, 2]
        # element velocity: v + omega x (x, 0, 0)
        uxr = ax - ux
        uyr = ay - (uy + wz * x)
        uzr = az - (uz - wy * x)
        ut = -uyr
        up = -uzr
        un2 = ut * ut + up * up
        un = math.sqrt(un2)
        theta = pitch_cyc + twist * ((hinge + x) / radius - 0.75)
        alpha = theta - math.atan2(up, ut)
        cl, cd = cl_cd_scalar(alpha, un / a_sound, fstep, tcl, tcd, cp)
        q = half_rho_c * edx[j]
        dl = q * cl * un * elift[j]
        um = math.sqrt(un2 + uxr * uxr)
        dd = q * cd * um
        fx = dd * uxr
        fy = dl * uzr + dd * uyr
        fz = -dl * uyr + dd * uzr
        fext[1] += -x * fz
        fext[2] += x * fy
        fext[3] += fx
        fext[4] += fy
        fext[5] += fz
        # force in S: F_S = e_sb^T F_B
        fsx = e_sb[0, 0] * fx + e_sb[1, 0] * fy + e_sb[2, 0] * fz
        fsy = e_sb[0, 1] * fx + e_sb[1, 1] * fy + e_sb[2, 1] * fz
        fsz = e_sb[0, 2] * fx + e_sb[1, 2] * fy + e_sb[2, 2] * fz
        sums[0] += fsz
        sums[1] += fsz * py
        sums[2] += fsz * px
        sums[3] -= px * fsy - py * fsx
        w = abs(dl)
        lift_sum += w
        alpha_sum += w * alpha
    if lift_sum > 0.0:
        sums[4] = alpha_sum / lift_sum
    return fext, sums
