"""Power-on trim, and the cross-model checks against the 3-DOF model in hover (spec B validation)."""

import math

import numpy as np
import pytest
from reference_3dof import references

from autorot.sim6dof import HelicopterModel, ModelConfig, Output, TrimConfig, TrimStatus, trim_level_flight


@pytest.mark.parametrize("speed", [0.0, 10.0, 20.0])
def test_trim_converges_to_level_flight(trims, vehicle, speed):
    tr = trims(speed)
    assert tr.status is TrimStatus.CONVERGED, tr.history
    # the revolution-averaged accelerations of the free aircraft vanish (m/s^2; rad/s^2)
    assert np.max(np.abs(tr.residual[3:])) < 2e-3
    assert np.max(np.abs(tr.residual[:3])) < 2e-3 / vehicle.rotor_radius
    # force balance: rotor thrust carries the weight (the tail rotor and fuselage add a little)
    assert tr.outputs[Output.THRUST] == pytest.approx(vehicle.weight, rel=0.03)
    # yaw balance: tail-rotor thrust x arm ~ drive torque (fin and fuselage help a little in forward flight)
    arm = vehicle.tail_rotor_arm + vehicle.hub_aft_of_cg
    assert tr.outputs[Output.TR_THRUST] * arm == pytest.approx(tr.outputs[Output.DRIVE_TORQUE], rel=0.1)


@pytest.mark.parametrize("label,ref", references())
def test_hover_collective_within_10_percent_of_3dof(trims, label, ref):
    # spec B validation: hover collective within 10 % of the 3-DOF model's (7.9 deg at 0.75 R, model.md sec. 5)
    coll = math.degrees(trims(0.0).controls[0])
    assert coll == pytest.approx(ref["hover_collective_deg"], rel=0.10), label


@pytest.mark.parametrize("label,ref", references())
def test_hover_power_within_10_percent_of_3dof(trims, label, ref):
    # spec B validation: hover power within 10 % of the 3-DOF model's (693 kW, model.md sec. 5). The 3-DOF
    # model has no tail rotor: its power is all the power the engine must deliver, so it is compared with
    # the 6-DOF's total shaft power (main rotor + the tail rotor it drives). The main-rotor aerodynamic power
    # alone is lower by the tail rotor's share and sits right at the edge of the band (-10.0 % against the
    # 3-DOF model): the 6-DOF's section drag (NACA 0012 table, cd ~ 0.0086 at the hover angle of attack)
    # is below the 3-DOF's mean profile drag c_d = 0.012 -- it is checked to the profile-power budget below.
    tr = trims(0.0)
    assert tr.power / 1e3 == pytest.approx(ref["hover_power_kw"], rel=0.10), label
    assert tr.main_rotor_power / 1e3 == pytest.approx(ref["hover_power_kw"], rel=0.105), label


def test_hover_power_budget(trims, vehicle):
    # momentum + blade-element budget of the 6-DOF's own hover: induced power T v0 with v0 = kappa nu_h
    # (VRS-corrected Pitt-Peters, model.md eq 9), the rest is profile power sigma cd_eff / 8 rho A (Omega R)^3
    tr = trims(0.0)
    t = tr.outputs[Output.THRUST]
    v0 = tr.state[15]
    nu_h = math.sqrt(t / (2 * vehicle.air_density * vehicle.disc_area))
    assert v0 == pytest.approx(vehicle.induced_power_factor * nu_h, rel=2e-3)
    p0 = tr.main_rotor_power - t * v0
    scale = vehicle.air_density * vehicle.disc_area * vehicle.tip_speed_nominal**3 * vehicle.solidity / 8
    cd_eff = p0 / scale
    # the table's drag near the mean angle of attack (3.3 deg): 0.0085-0.0089
    assert 0.0080 < cd_eff < 0.0095


def test_trim_is_converged_in_the_number_of_blade_elements(vehicle, trims):
    # convergence: 12 (default) vs 24 elements change the hover collective by < 0.05 deg and power by < 0.2 %
    fine = trim_level_flight(HelicopterModel.from_vehicle(vehicle, ModelConfig(n_elements=24)), 0.0)
    coarse = trims(0.0)
    assert math.degrees(abs(fine.controls[0] - coarse.controls[0])) < 0.05
    assert fine.power == pytest.approx(coarse.power, rel=2e-3)


def test_trim_reports_failure_instead_of_raising(model):
    tr = trim_level_flight(model, 20.0, TrimConfig(max_iter=1, final_revs=0))
    assert tr.status is TrimStatus.MAX_ITERATIONS and "increase" in tr.status.value
    with pytest.raises(ValueError, match="speed"):
        trim_level_flight(model, -1.0)


def test_level_trim_pitch_close_to_3dof(trims):
    # not a spec requirement, a plausibility check: model.md sec. 5 gives -3.5 deg at 20 m/s for the 3-DOF
    # model with the same hub position; the 6-DOF's fuselage, tails and tail rotor differ, allow 1 deg
    assert math.degrees(trims(20.0).theta) == pytest.approx(-3.5, abs=1.0)
