"""The paper's 6-DOF case (sec. 5.2, Fig. 7) flown with the scheduled 3-DOF reference: what the tracker achieves.

s0 = (z −55 m, v_x 20 m/s, v_z 0, θ −0.7°, q 0, 235 rpm), engine failure at t = 0. The paper's touchdown
(TRUST model, FT-DP reference): v_xb −0.14, v_yb 0.42, v_z 1.15 m/s, φ 3.21°, θ −2.33°, Ω ≥ 75 %.
With our 6-DOF model, our 3-DOF reference (tracking/_reference.py) and the tuned gains the landing meets the
descent-rate, attitude and rotor-speed criteria but NOT |v_x| ≤ 3 m/s: the aircraft touches down at ~6.6 m/s
forward speed. That shortfall is recorded as a strict xfail, so that a fix shows up as an XPASS.

The outcome is sensitive to the gains near the ground (see gains.toml, slow_landing.deceleration), so the
bounds below are those of the landing criteria and of the tracking quality, not of our particular numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autorot.tracking.tracker import PAPER_TOUCHDOWN, SafeLandingLimits, TrackerMode, scheduled_autorotation, track

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def landing(vehicle, model, trim20):
    traj = scheduled_autorotation()
    return track(traj, vehicle, model=model, trim=trim20)


def test_reference_is_the_papers_case_and_lands_in_the_3dof_model(landing):
    tr = landing.trajectory
    assert tr.touchdown is not None
    assert tr.x[0].tolist() == pytest.approx([-55.0, 20.0, 0.0, math.radians(-0.7), 0.0, 235.0 * math.pi / 30.0])


def test_touchdown_meets_the_descent_attitude_and_rotor_criteria(landing):
    td = landing.touchdown
    assert td is not None
    lim = SafeLandingLimits()
    report = {k: round(v, 2) for k, v in landing.to_dict()["touchdown"].items()}
    print("\n6-DOF touchdown", report, f"min rotor {landing.min_rotor_pct:.1f} %", "paper", PAPER_TOUCHDOWN)
    assert td.vz <= lim.vz  # paper eq 28: v_z <= 2 m/s
    assert abs(td.theta) <= lim.theta and abs(td.phi) <= lim.phi  # |θ| <= 12°, |φ| <= 10°
    assert landing.min_rotor_pct >= 100.0 * lim.rotor  # Ω >= 70 % throughout
    assert abs(td.vyb) < 1.0


def test_tracking_errors_are_small(landing):
    rms = landing.rms_tracking_error
    # against the planned path (tracking mode, before the reset): height within ~1 m, velocities within
    # ~1.5 m/s over a flight whose velocities change by 20 m/s (v_x) and 12 m/s (v_z)
    assert rms["height_m"] < 1.5
    assert rms["vz_mps"] < 2.0 and rms["vx_mps"] < 2.0 and rms["vy_mps"] < 1.0


def test_reset_to_slow_landing_happens_at_one_metre(landing):
    hist, log = landing.history, landing.log
    t_reset = log.reset_time
    assert t_reset is not None and t_reset < hist.touchdown.t
    k = int(np.flatnonzero(log.mode == TrackerMode.SLOW_LANDING)[0])
    heights = hist.height
    # the lowest wheel crossed 1.0 m within the controller step before the reset
    i_reset = int(np.searchsorted(hist.t, t_reset))
    i_prev = int(np.searchsorted(hist.t, log.t[k - 1]))
    assert heights[i_reset] <= 1.0 < heights[i_prev]


@pytest.mark.xfail(strict=True, reason="touchdown forward speed ~6.6 m/s exceeds |v_x| <= 3 m/s (paper eq 28)")
def test_lands_safely(landing):
    assert landing.landed_safely
