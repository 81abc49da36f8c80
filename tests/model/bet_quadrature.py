"""Independent blade-element quadrature of the rotor integrals (Johnson, Helicopter Theory, ch. 5).

Section loads per unit span, non-dimensionalised by rho (Omega R)^2 c R: with U_T = r + mu sin(psi),
U_P = lam + r dbeta/dpsi + mu beta cos(psi), beta = beta0 + beta1c cos(psi), theta = theta_root + tw r +
theta1s sin(psi):  F_z = (a/2)(theta U_T^2 - U_P U_T) (lift), F_x = (a/2)(theta U_P U_T - U_P^2) (induced drag),
F_r = -beta F_z (radial). Rotor coefficients are sigma times the azimuth average of the span integrals over
[0, B] of F_z, F_x sin(psi) + F_r cos(psi) and r F_x. The integrands are polynomials of degree <= 4 in r and
trigonometric polynomials of degree <= 4 in psi, so 8 Gauss points in r and 16 azimuths are exact.
"""

import numpy as np


def bet_coefficients(theta0, theta1s, mu, lam, beta0, beta1c, *, sigma, a, twist, b):
    """Return (C_T, C_Hi, C_Qi, flap_work) by quadrature; flap_work = sigma avg int r dbeta/dpsi F_z."""
    xg, wg = np.polynomial.legendre.leggauss(8)
    r = 0.5 * b * (xg + 1.0)
    wr = 0.5 * b * wg
    psi = np.arange(16) * 2.0 * np.pi / 16
    r, psi = np.meshgrid(r, psi, indexing="ij")
    theta = (theta0 - 0.75 * twist) + twist * r + theta1s * np.sin(psi)
    beta = beta0 + beta1c * np.cos(psi)
    dbeta = -beta1c * np.sin(psi)
    ut = r + mu * np.sin(psi)
    up = lam + r * dbeta + mu * beta * np.cos(psi)
    fz = 0.5 * a * (theta * ut**2 - up * ut)
    fx = 0.5 * a * (theta * up * ut - up**2)
    fr = -beta * fz

    def avg(f):
        return sigma * np.sum(wr[:, None] * f) / psi.shape[1]

    return avg(fz), avg(fx * np.sin(psi) + fr * np.cos(psi)), avg(r * fx), avg(r * dbeta * fz)
