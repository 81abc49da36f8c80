"""The paper's 6-DOF case (sec. 5.2, Fig. 7) flown in closed loop on the 6-DOF model: what the tracker achieves.

s0 = (z −55 m, v_x 20 m/s, v_z 0, θ −0.7°, q 0, 235 rpm), engine failure at t = 0. The paper's touchdown
(TRUST model, FT-DP reference): v_xb −0.14, v_yb 0.42, v_z 1.15 m/s, φ 3.21°, θ −2.33°, Ω ≥ 75 %.

Two references:

* the FT-DP plan of the 6dof case (``autorot track --case 6dof``), pinned in ``data/ftdp_plan_6dof.npz``: the
  greedy plan of an earlier packaged value function (``autorot.io.default_value``, digest 03080eaaed7f),
  its times, states and held controls, rebuilt here with the planner's 20-knot Hermite reference (bit-identical).
  Pinned so that this test checks the tracker, not the planner: a new value function gives another plan. With
  the packaged gains, on the 6-DOF model with its ground effect (the default), it lands SAFELY: v_z 1.48, v_xb
  2.18 m/s, θ 11.3° (tail wheel first), φ 0.9°, rotor ≥ 72.0 % (without ground effect, the paper's 6-DOF model:
  v_z 1.88, v_xb 2.36 m/s, θ 11.5°, φ 1.2°, rotor ≥ 70.3 %). The margins are narrow (gains.toml gives the ±5 %
  sensitivity of each tuned number), so the test checks the landing criteria themselves, not our numbers;
* the scheduled 3-DOF reference (tracking/_reference.py), flown with the packaged gains like every other test:
  it touches down at v_z 2.18, v_xb 1.48 m/s, theta 8.9 deg, phi -1.6 deg with the rotor at 68.9 % (its
  minimum; without ground effect v_z 2.64, v_xb 1.64 m/s, theta 9.5 deg, phi -1.4 deg, 67.5 %). The forward-speed
  and attitude criteria hold; the descent rate (<= 2 m/s) and the paper's 70 % rotor floor do not, recorded as
  strict xfails with those numbers so that a retune that fixes them shows as XPASS.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from autorot.planning import Rollout, Termination, trajectory_from_rollout
from autorot.tracking.tracker import (
    PAPER_TOUCHDOWN,
    SafeLandingLimits,
    TrackerMode,
    load_gains,
    scheduled_autorotation,
    track,
)

pytestmark = pytest.mark.slow

DATA = Path(__file__).parent / "data"


def _report(result, label):
    report = {k: round(v, 2) for k, v in result.to_dict()["touchdown"].items()}
    print(f"\n{label}: 6-DOF touchdown", report, f"min rotor {result.min_rotor_pct:.1f} %", "paper", PAPER_TOUCHDOWN)


# ----------------------------------------------------------------------------------------------------------
# The FT-DP plan of the 6dof case with the packaged gains: a safe landing
# ----------------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ftdp_landing(vehicle, model, trim20):
    d = np.load(DATA / "ftdp_plan_6dof.npz", allow_pickle=False)
    r = Rollout(t=d["t"], x=d["x"], u=d["u"], termination=Termination.TOUCHDOWN, message="pinned FT-DP plan")
    return track(trajectory_from_rollout(r, n_points=20), vehicle, model=model, trim=trim20)


def test_pinned_plan_is_the_6dof_case():
    d = np.load(DATA / "ftdp_plan_6dof.npz", allow_pickle=False)
    assert d["x"][0].tolist() == pytest.approx([-55.0, 20.0, 0.0, math.radians(-0.7), 0.0, 235.0 * math.pi / 30.0])
    assert d["x"][-1][0] == pytest.approx(0.0, abs=1e-6)  # the plan ends on the ground


def test_ftdp_plan_of_the_6dof_case_lands_safely(ftdp_landing):
    td = ftdp_landing.touchdown
    assert td is not None
    _report(ftdp_landing, "6dof FT-DP plan")
    lim = SafeLandingLimits(rotor=0.70)  # this landing keeps the paper's SQP floor too (the default is 60 %)
    assert td.vz <= lim.vz  # paper eq 28: v_z <= 2 m/s
    assert abs(td.vxb) <= lim.vx  # |v_x| <= 3 m/s
    assert abs(td.theta) <= lim.theta and abs(td.phi) <= lim.phi  # |θ| <= 12°, |φ| <= 10°
    assert ftdp_landing.min_rotor_pct >= 100.0 * lim.rotor  # Ω >= 70 % throughout
    assert abs(td.vyb) < 1.0
    assert ftdp_landing.landed_safely


def test_ftdp_landing_resets_to_slow_landing_before_touchdown(ftdp_landing):
    t_reset = ftdp_landing.log.reset_time
    assert t_reset is not None and t_reset < ftdp_landing.touchdown.t
    # the tracking errors against the plan stay bounded although the near-ground envelopes leave it on purpose
    # (the plan arrives at 1 m with 6.7 m/s forward speed, the envelope asks for a flare above 10 m)
    rms = ftdp_landing.rms_tracking_error
    assert rms["height_m"] < 2.5 and rms["vz_mps"] < 3.0 and rms["vx_mps"] < 5.0 and rms["vy_mps"] < 1.0


# ----------------------------------------------------------------------------------------------------------
# The scheduled 3-DOF reference with the packaged gains
# ----------------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def landing(vehicle, model, trim20):
    traj = scheduled_autorotation()
    return track(traj, vehicle, gains=load_gains(), model=model, trim=trim20)


def test_reference_is_the_papers_case_and_lands_in_the_3dof_model(landing):
    tr = landing.trajectory
    assert tr.touchdown is not None
    assert tr.x[0].tolist() == pytest.approx([-55.0, 20.0, 0.0, math.radians(-0.7), 0.0, 235.0 * math.pi / 30.0])


def test_touchdown_meets_the_forward_speed_and_attitude_criteria(landing):
    td = landing.touchdown
    assert td is not None
    lim = SafeLandingLimits(rotor=0.70)
    _report(landing, "scheduled reference, packaged gains")
    # measured: v_xb 1.48 m/s, theta 8.9 deg, phi -1.6 deg, v_yb 0.02 m/s
    assert abs(td.vxb) <= lim.vx  # |v_x| <= 3 m/s (paper eq 28)
    assert abs(td.theta) <= lim.theta and abs(td.phi) <= lim.phi  # |theta| <= 12 deg, |phi| <= 10 deg
    assert abs(td.vyb) < 1.0


@pytest.mark.xfail(raises=AssertionError, strict=True,
                   reason="packaged gains: touchdown v_z 2.18 m/s exceeds 2 m/s (paper eq 28) and the rotor falls "
                   "to 68.9 %, below the paper's 70 % floor")  # fmt: skip
def test_touchdown_meets_the_descent_rate_and_rotor_criteria(landing):
    td = landing.touchdown
    assert td is not None
    lim = SafeLandingLimits(rotor=0.70)  # the paper's SQP floor, stricter than the default 60 %
    assert td.vz <= lim.vz  # paper eq 28: v_z <= 2 m/s
    assert landing.min_rotor_pct >= 100.0 * lim.rotor  # Omega >= 70 % throughout


def test_tracking_errors_are_small(landing):
    rms = landing.rms_tracking_error
    # against the planned path (tracking mode, before the reset): height within ~1 m, velocities within
    # ~1.5 m/s over a flight whose velocities change by 20 m/s (v_x) and 12 m/s (v_z); measured with the packaged
    # gains: 0.86 m, v_z 1.00, v_x 1.86, v_y 0.44 m/s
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


@pytest.mark.xfail(
    raises=AssertionError, strict=True, reason="packaged gains: touchdown v_z 2.18 m/s exceeds 2 m/s (paper eq 28)"
)
def test_lands_safely(landing):
    assert landing.landed_safely
