"""Ground effect on the rotor's induced velocity: the one definition both rotor models use.

Cheeseman & Bennett, "The effect of the ground on a helicopter rotor in forward flight", ARC R&M 3021
(1955), model the ground by an image rotor (a source of the rotor's own strength) a distance ``2 h`` below
the disc; in hover it lowers the induced velocity at the disc by ``delta_v = v_i (R/(4h))^2``, so that at the
same thrust

    v_IGE / v_OGE = f_G = 1 - (R/(4h))^2                      (spec model.md eq 12)

and, with the induced velocity held, the thrust at equal power rises by ``T/T_inf = 1/f_G`` (their result).
``h`` is the height of the hub above the ground. The expression is singular at ``h = R/4``; the guard keeps
``h`` at or above ``min_height`` (the hub height with the wheels on the ground, z0 = 4.36 m for the S-58: the
rotor never gets nearer, and ``f_G(z0) = 0.761``), so ``f_G`` is finite and continuous everywhere.

A leaf utility: numpy ufuncs and arithmetic only (``register_jitable``), so the same code evaluates numpy
arrays, scalars in numba-compiled kernels and CasADi symbols.

Examples
--------
>>> round(float(cheeseman_bennett_factor(8.53, 8.53, 4.36)), 4)    # h = R
0.9375
>>> round(float(cheeseman_bennett_factor(8.53, 1.0, 4.36)), 4)     # below z0: held at f_G(z0)
0.7608
>>> float(cheeseman_bennett_factor(8.53, 100.0, 4.36, 0.0))         # switched off
1.0
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

__all__ = ["cheeseman_bennett_factor"]


@register_jitable
def cheeseman_bennett_factor(radius, height, min_height, on=1.0):
    """f_G = 1 - on (R/(4 h))^2 with h = max(height, min_height) (Cheeseman & Bennett 1955; model.md eq 12).

    Parameters
    ----------
    radius : float or array_like
        Rotor radius R, m.
    height : float or array_like
        Height of the rotor hub above the ground, m.
    min_height : float
        Lowest hub height the formula is evaluated at, m (> R/4; the on-ground hub height z0).
    on : float
        1.0 applies the correction, 0.0 gives f_G = 1 exactly (no ground effect).

    Returns
    -------
    float or ndarray
        The factor on the induced velocity at fixed thrust, 1, in ``[1 - (R/(4 min_height))^2, 1]``.
    """
    h = np.maximum(height, min_height)
    return 1.0 - on * (radius / (4.0 * h)) ** 2
