"""Fuselage, horizontal and vertical tails (compiled), and the landing-gear contact points (spec B.6, B.7).

* Fuselage: drag ``D = q f`` along the relative wind (f = 3.55 m^2, paper Table 1), lift
  ``L = q S_La sin(a) cos(a)`` normal to it in the x-z plane and side force ``Y = -q S_Yb sin(b) cos(b)``
  -- linear in the angles for small angles (the spec's "linear lift and drag coefficients"), bounded
  and zero edge-on at 90 deg, so that a vertical descent (alpha_F = 90 deg) gives pure drag. Applied
  at the CG; no fuselage moments and no rotor-wake interference (not in the spec).
* Tails: flat plates at their own points, local velocity ``v + omega x r`` (so they damp pitch and
  yaw). Normal-force law ``C_N = a sin(a) / (1 + (a/2 - 1)|sin(a)|)``: slope ``a`` at small angles
  (S_H = 1.15 m^2, a_H = 3.73 /rad, paper Table 1), the flat-plate value ``C_N = 2`` at 90 deg
  (Hoerner, *Fluid-Dynamic Drag*, ch. 3), smooth and bounded in between; ``C_L = C_N cos(a)``,
  ``C_D = C_D0 + C_N sin(a)``. No incidence and no downwash (as the 3-DOF model, model.md sec. 2).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["plate_coefficients", "airframe_loads", "gear_points"]


@njit(cache=True)
def plate_coefficients(alpha: float, slope: float, cd0: float) -> tuple[float, float]:
    """Flat-plate ``(C_L, C_D)`` at angle of attack ``alpha`` (rad) for a small-angle slope (1/rad)."""
    s = math.sin(alpha)
    cn = slope * s / (1.0 + (0.5 * slope - 1.0) * abs(s))
    return cn * math.cos(alpha), cd0 + cn * s


@njit(cache=True)
def _plate(vx, vn, q_area, slope, cd0):
    """Force (along the chord-wise axis, along the plate normal) for relative flow (vx, vn)."""
    v2 = vx * vx + vn * vn
    if v2 < 1e-12:
        return 0.0, 0.0
    v = math.sqrt(v2)
    alpha = math.atan2(vn, vx)
    cl, cd = plate_coefficients(alpha, slope, cd0)
    q = q_area * v2
    # drag along -velocity, lift normal to it ("up" = -normal when alpha > 0)
    fx = q * (-cd * vx + cl * vn) / v
    fn = q * (-cd * vn - cl * vx) / v
    return fx, fn


@njit(cache=True)
def airframe_loads(vb, wb, rho, f_area, s_lift, s_side, ht_area, ht_slope, ht_pos, vt_area, vt_slope, vt_pos, cd0_tail):
    """Aerodynamic force and moment about the body origin (CG), body axes (N, N m).

    Parameters
    ----------
    vb, wb : (3,) body velocity relative to the air (m/s) and body rates (rad/s).
    f_area : fuselage flat-plate drag area, m^2.  s_lift, s_side : lift / side-force area slopes, m^2/rad.
    ht_pos, vt_pos : (3,) tail positions in body axes, m.
    """
    force = np.zeros(3)
    moment = np.zeros(3)
    u, v, w = vb[0], vb[1], vb[2]
    v2 = u * u + v * v + w * w
    if v2 > 1e-12:
        vm = math.sqrt(v2)
        q = 0.5 * rho * v2
        force[0] -= q * f_area * u / vm
        force[1] -= q * f_area * v / vm
        force[2] -= q * f_area * w / vm
        uw = math.sqrt(u * u + w * w)
        if uw > 1e-9:
            sa = w / uw
            ca = u / uw
            lift = q * s_lift * sa * ca
            force[0] += lift * sa  # lift direction (w, 0, -u)/|(u, w)|
            force[2] -= lift * ca
        sb = v / vm
        cb = math.sqrt(max(0.0, 1.0 - sb * sb))
        force[1] -= q * s_side * sb * cb
    for k in range(2):
        pos = ht_pos if k == 0 else vt_pos
        # local velocity v + omega x r
        lx = u + wb[1] * pos[2] - wb[2] * pos[1]
        ly = v + wb[2] * pos[0] - wb[0] * pos[2]
        lz = w + wb[0] * pos[1] - wb[1] * pos[0]
        f = np.zeros(3)
        if k == 0:
            # horizontal tail: chord along x, normal along z (alpha = atan2(w, u))
            fx, fn = _plate(lx, lz, 0.5 * rho * ht_area, ht_slope, cd0_tail)
            f[0] = fx
            f[2] = fn
        else:
            fx, fn = _plate(lx, ly, 0.5 * rho * vt_area, vt_slope, cd0_tail)
            f[0] = fx
            f[1] = fn
        force += f
        moment[0] += pos[1] * f[2] - pos[2] * f[1]
        moment[1] += pos[2] * f[0] - pos[0] * f[2]
        moment[2] += pos[0] * f[1] - pos[1] * f[0]
    return force, moment


def gear_points(vehicle) -> np.ndarray:
    """Wheel contact points in body axes (m): two main wheels and the tail wheel, shape (3, 3).

    The main wheels are :attr:`Vehicle.gear_main_below_cg <autorot.vehicle.Vehicle.gear_main_below_cg>` below
    the CG (so the hub is z0 = 4.36 m above the ground, paper Table 1, when they touch with the fuselage level).
    """
    zm = vehicle.gear_main_below_cg
    xm = vehicle.gear_main_fwd_of_cg
    ym = vehicle.gear_main_half_track
    return np.array([[xm, ym, zm], [xm, -ym, zm], [-vehicle.gear_tail_aft_of_cg, 0.0, vehicle.gear_tail_below_cg]])
