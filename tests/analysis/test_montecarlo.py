"""Monte-Carlo machinery: reproducible draws, executors (serial, process pool, Dask) agree, netCDF round trip,
configuration hash, Wilson interval against published values, the closed-loop glue on the 6-DOF model."""

import dataclasses
import json
import math
import warnings

import numpy as np
import pytest

from autorot.analysis import montecarlo as mc
from autorot.model import State as State3

# the landability bound with a small budget (one guess, 300 IPOPT iterations): the easy entries land with the
# first guess in 110-180 iterations; the hover entry is refused within the budget
FAST_CHECK = mc.LandabilityCheck(max_iterations=300, max_guesses=1)


def toy_flight(run: mc.RunConfig) -> mc.RunOutcome:
    """A cheap, deterministic stand-in flight (the tests are about the machinery): touchdown values made from
    the draw, safe when the made-up descent rate is below 2 m/s."""
    vz = 1.0 + 0.2 * abs(run.wind.gust[2]) + run.delay + 5.0 * (run.mass_factor - 1.0)
    vx = run.wind.steady[0] + 0.1 * run.speed
    cause = "safe" if vz <= 2.0 and abs(vx) <= 3.0 else ("vz" if vz > 2.0 else "vx")
    return mc.RunOutcome(index=run.index, landed_safely=cause == "safe", cause=cause, touchdown_t=run.height / 5.0,
                         vxb=vx, vyb=run.wind.steady[1], vz=vz, phi=0.01 * run.index, theta=run.q,
                         rotor_fraction=run.rotor_fraction, min_rotor_fraction=run.rotor_fraction)  # fmt: skip


def _numbers(result: mc.SweepResult) -> list[tuple]:
    """Everything but the wall times (which no executor reproduces); NaN as a marker (NaN != NaN)."""
    rows = [dataclasses.astuple(dataclasses.replace(o, wall_time=0.0)) for o in result.outcomes]
    return [tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in r) for r in rows]


def test_draws_depend_only_on_seed_and_index():
    cfg = mc.SweepConfig(runs=50, seed=3)
    assert mc.draw_run(cfg, 17) == mc.draw_run(dataclasses.replace(cfg, runs=18), 17)  # other runs don't matter
    assert mc.draw_run(cfg, 17) != mc.draw_run(dataclasses.replace(cfg, seed=4), 17)
    runs = [mc.draw_run(cfg, i) for i in range(cfg.runs)]
    mass = np.array([r.mass_factor for r in runs])
    delay = np.array([r.delay for r in runs])
    assert np.all((0.9 <= mass) & (mass <= 1.1)) and np.all((0.0 <= delay) & (delay <= 1.5))
    wind = np.array([np.hypot(*r.wind.steady[:2]) for r in runs])
    assert np.all(wind <= 5.0) and all(r.wind.steady[2] == 0.0 for r in runs)
    # a gust in about half of the runs (binomial(50, 0.5): 25 +- 3.5; 11 sigma bounds only catch a broken draw)
    gusts = sum(any(g != 0.0 for g in r.wind.gust) for r in runs)
    assert 10 <= gusts <= 40


def test_config_hash_changes_with_every_field():
    base = mc.SweepConfig()
    assert base.digest == mc.SweepConfig().digest
    changed = {"runs": 201, "seed": 1, "vehicle": "other.toml", "height_m": 55.5, "height_sd_m": 4.0,
               "speed_mps": 21.0, "speed_sd_mps": 1.0, "vz_sd_mps": 0.4, "q_sd_degps": 2.0, "rotor_sd_pct": 2.0,
               "wind_max_mps": 6.0, "gust_probability": 0.4, "gust_max_mps": 4.0, "gust_start_s": (0.0, 7.0),
               "gust_duration_s": (1.0, 5.0), "mass_pct": 5.0, "delay_s": (0.0, 1.0), "extra_time_s": 4.0}  # fmt: skip
    assert set(changed) == {f.name for f in dataclasses.fields(mc.SweepConfig)}
    digests = {mc.SweepConfig(**{k: v}).digest for k, v in changed.items()}
    assert len(digests) == len(changed) and base.digest not in digests


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [({"runs": 0}, "runs = 0"), ({"mass_pct": -1.0}, "mass_pct = -1.0"), ({"delay_s": (1.0, 0.5)}, "delay_s"),
     ({"gust_probability": 1.5}, "gust_probability = 1.5")],
)  # fmt: skip
def test_bad_config_names_the_value(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        mc.SweepConfig(**kwargs)


def test_wilson_interval_published_values():
    # Newcombe (1998), Statistics in Medicine 17: 857-872, Table I, method 3 (Wilson score, no continuity
    # correction), printed to 4 decimals: hence the 6e-5 tolerance
    for (k, n), (lo, hi) in {(81, 263): (0.2553, 0.3662), (15, 148): (0.0624, 0.1605), (0, 20): (0.0, 0.1611),
                             (1, 29): (0.0061, 0.1718)}.items():  # fmt: skip
        a, b = mc.wilson_interval(k, n)
        assert a == pytest.approx(lo, abs=6e-5) and b == pytest.approx(hi, abs=6e-5)
    # hand-computed: k = n = 4, p = 1: centre = (1 + z^2/8)/(1 + z^2/4), half = z/(1 + z^2/4) * z/8
    z2 = mc.Z95**2
    lo4 = (1 + z2 / 8) / (1 + z2 / 4) - mc.Z95 / (1 + z2 / 4) * mc.Z95 / 8
    assert mc.wilson_interval(4, 4) == pytest.approx((lo4, 1.0), rel=1e-14)
    with pytest.raises(ValueError, match="successes = 5, n = 4"):
        mc.wilson_interval(5, 4)


def test_serial_process_pool_and_dask_agree():
    from distributed import Client, LocalCluster

    cfg = mc.SweepConfig(runs=6, seed=11)
    serial = mc.run_sweep(cfg, toy_flight)
    with mc.sweep_executor(workers=2) as pool:
        pooled = mc.run_sweep(cfg, toy_flight, executor=pool)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # tornado/distributed internals on start-up
        cluster = LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None)
    try:
        with Client(cluster) as client:
            dasked = mc.run_sweep(cfg, toy_flight, executor=client.get_executor())
    finally:
        cluster.close()
    assert _numbers(serial) == _numbers(pooled) == _numbers(dasked)
    assert [o.index for o in serial.outcomes] == list(range(6))
    s = serial.summary()
    assert s.runs == 6 and s.safe == sum(o.landed_safely for o in serial.outcomes)
    assert sum(s.failures.values()) == 6 - s.safe and s.ci95 == mc.wilson_interval(s.safe, 6)


def threaded_flight(run: mc.RunConfig) -> mc.RunOutcome:
    """toy_flight after a batch of the planner's greedy step on numba's threads (a constant value function)."""
    from autorot.dp import Problem
    from autorot.dp.semilag import SemiLagrangian
    from autorot.ft import FunctionTrain, Grid
    from autorot.planning._fast_policy import PARALLEL_MIN_STATES, CompiledSLPolicy

    p = Problem()
    v = FunctionTrain.constant(Grid(nodes=[np.linspace(a, b, 3) for a, b in zip(p.lower, p.upper, strict=True)]), 1.0)
    x = np.tile(0.5 * (np.asarray(p.lower) + np.asarray(p.upper)), (PARALLEL_MIN_STATES, 1))
    CompiledSLPolicy(p, v, SemiLagrangian()).bellman(x)
    return toy_flight(run)


def test_process_pool_workers_survive_the_parents_threaded_kernel():
    """A forked worker of a process that ran numba's threaded kernel dies in its first threaded call; the pools
    start their workers by "spawn" (mc.worker_context)."""
    cfg = mc.SweepConfig(runs=2, seed=3)
    serial = mc.run_sweep(cfg, threaded_flight)  # the parent runs the threaded kernel first
    with mc.sweep_executor(workers=2) as pool:
        pooled = mc.run_sweep(cfg, threaded_flight, executor=pool)
    assert _numbers(serial) == _numbers(pooled)


def test_netcdf_round_trip_and_hash(tmp_path):
    cfg = mc.SweepConfig(runs=5, seed=2)
    res = mc.run_sweep(cfg, toy_flight)
    path = res.write(tmp_path / "s.nc")
    assert [p.name for p in tmp_path.iterdir()] == ["s.nc"]  # no temporary left behind
    ds = mc.load_sweep(path)
    assert ds.attrs["config_hash"] == cfg.digest and ds.attrs["format"] == mc.SWEEP_FORMAT
    assert list(ds["run"].values) == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(ds["touchdown_vz_mps"].values, [o.vz for o in res.outcomes])
    np.testing.assert_array_equal(ds["delay_s"].values, [r.delay for r in res.runs])
    assert [bool(b) for b in ds["landed_safely"].values] == [o.landed_safely for o in res.outcomes]
    assert [str(c) for c in ds["cause"].values] == [o.cause for o in res.outcomes]
    assert ds.attrs["safe_rate"] == res.summary().safe_rate
    # a file whose configuration was edited no longer matches its hash
    ds.attrs["config"] = ds.attrs["config"].replace('"seed": 2', '"seed": 3')
    ds.to_netcdf(tmp_path / "bad.nc", engine="scipy")
    with pytest.raises(ValueError, match="does not match its hash"):
        mc.load_sweep(tmp_path / "bad.nc")
    (tmp_path / "junk.nc").write_text("not netcdf")
    with pytest.raises(ValueError, match="not a readable netCDF"):
        mc.load_sweep(tmp_path / "junk.nc")


def test_progress_bar_goes_to_the_given_stream():
    import io

    buf = io.StringIO()
    mc.run_sweep(mc.SweepConfig(runs=3), toy_flight, progress=True, progress_file=buf)
    assert "3/3" in buf.getvalue()


def test_failure_causes_in_order():
    lim = mc.SafeLandingLimits()
    td = mc.track.__globals__["TouchdownState"](t=5.0, vxb=4.0, vyb=0.0, vz=3.0, phi=0.0, theta=0.0,
                                                rotor_fraction=0.9)  # fmt: skip
    assert mc.classify(lim, None, 0.9) == "no_touchdown"
    assert mc.classify(lim, td, 0.5) == "rotor"  # checked before the touchdown limits
    assert mc.classify(lim, td, 0.9) == "vz"  # vz before vx
    assert mc.classify(lim, dataclasses.replace(td, vz=1.0, vxb=0.5), 0.9) == "safe"
    with pytest.raises(ValueError, match="cause = 'bogus'"):
        mc.RunOutcome(index=0, landed_safely=False, cause="bogus")


def test_wind_field_one_minus_cosine():
    w = mc.WindField(steady=(1.0, 2.0, 0.0), gust=(0.0, 0.0, 3.0), gust_start=2.0, gust_duration=4.0)
    assert list(w(0.0)) == [1.0, 2.0, 0.0] and list(w(7.0)) == [1.0, 2.0, 0.0]
    assert w(4.0)[2] == pytest.approx(3.0, abs=1e-15)  # the peak at mid-gust
    assert w(3.0)[2] == pytest.approx(1.5, abs=1e-15)  # (1 - cos(pi/2)) / 2 = 1/2 at a quarter
    assert w.shifted(1.0)(3.0)[2] == pytest.approx(3.0, abs=1e-15)


def expected_cause(out) -> str:
    """The first failed criterion of paper eq 28, |phi| <= 10 deg and the 60 % rotor floor, in CAUSES order,
    from the numbers the outcome records (written out here, not mc.classify)."""
    checks = (
        ("rotor", out.min_rotor_fraction < 0.60),
        ("vz", out.vz > 2.0),
        ("vx", abs(out.vxb) > 3.0),
        ("theta", abs(out.theta) > math.radians(12.0)),
        ("phi", abs(out.phi) > math.radians(10.0)),
    )
    for cause, failed in checks:
        if failed:
            return cause
    return "safe"


def test_closed_loop_flight_glue(vehicle, model):
    """One real run (6-DOF trim, 0.3 s frozen delay in wind, scheduled plan, ADRC tracking) is self-consistent."""
    from autorot.sim6dof import initial_state, trim_level_flight
    from autorot.tracking.tracker import measure

    trim = trim_level_flight(model, 20.0)
    x = initial_state(model, trim, 50.0)
    x3 = mc.three_dof_state(x, model)
    # the trimmed entry in still air: level flight at 20 m/s north, trim attitude, nominal rotor speed
    assert x3[0] == pytest.approx(-measure(x, model.gear).track_height, abs=1e-12)
    assert x3[1] == pytest.approx(20.0, abs=1e-9) and abs(x3[2]) < 1e-9  # trim is solved to round-off
    assert x3[3] == pytest.approx(trim.theta, abs=1e-12) and abs(x3[4]) < 1e-12
    # mean blade speed: the lag rates of the 4 blades oscillate once per rev in trim and their mean is ~2e-6
    # of Omega at a given azimuth (not zero), so 1e-5
    assert x3[5] == pytest.approx(vehicle.rotor_speed_nominal, rel=1e-5)
    run = dataclasses.replace(mc.draw_run(mc.SweepConfig(runs=1, seed=5), 0), delay=0.3, speed=20.0, height=50.0)
    out = mc.ClosedLoopFlight(planner=mc.ScheduledPlanner())(run)
    # measured: a touchdown 7.0 s after the failure at v_z 4.2 m/s with the rotor at 57 % (cause "rotor")
    assert out.index == 0 and out.message.startswith("touchdown") and out.plan_termination == "touchdown"
    assert out.touchdown_t > 0.3 and math.isfinite(out.vz)
    assert out.cause == expected_cause(out) and out.landed_safely == (out.cause == "safe")
    assert out.min_rotor_fraction <= out.rotor_fraction


def test_a_flights_gain_set_is_used_and_recorded(vehicle, model):
    """ClosedLoopFlight(gains=...) flies with that set (a different touchdown) and its digest goes into the
    description (the results' attributes); None is the packaged set, digest and all."""
    from autorot.tracking.tracker import load_gains

    packaged = load_gains()
    softer = dataclasses.replace(packaged, slow_landing=dataclasses.replace(packaged.slow_landing, deceleration=2.0))
    assert mc.gains_digest(None) == mc.gains_digest(packaged) != mc.gains_digest(softer)
    run = dataclasses.replace(mc.draw_run(mc.SweepConfig(runs=1, seed=5), 0), delay=0.0, speed=20.0, height=30.0)
    a = mc.ClosedLoopFlight(planner=mc.ScheduledPlanner())
    b = mc.ClosedLoopFlight(planner=mc.ScheduledPlanner(), gains=softer)
    assert a.describe()["tracker_gains"] == mc.gains_digest(None) != b.describe()["tracker_gains"]
    oa, ob = a(run), b(run)
    assert math.isfinite(oa.vz) and math.isfinite(ob.vz) and oa.vz != ob.vz


def test_feedback_flight_is_validated_described_and_flown():
    """ClosedLoopFlight(feedback=...) flies the value function itself: one run after a 0.3 s delay in wind."""
    from autorot.dp import Problem
    from autorot.io import PACKAGED_VALUE, load_value
    from autorot.tracking.feedback import FeedbackOptions

    problem = Problem()
    planner = mc.FTDPPlanner(problem=problem, value=load_value(PACKAGED_VALUE, problem).policy(problem))
    with pytest.raises(ValueError, match="needs an FTDPPlanner"):
        mc.ClosedLoopFlight(planner=mc.ScheduledPlanner(), feedback=FeedbackOptions())
    with pytest.raises(ValueError, match="replan_rate_hz None"):
        mc.ClosedLoopFlight(planner=planner, feedback=FeedbackOptions(), replan_rate_hz=10.0)
    bare = mc.FTDPPlanner(problem=problem, value=load_value(PACKAGED_VALUE, problem).values())
    with pytest.raises(ValueError, match="needs the planner's value as a ValuePolicy"):
        mc.ClosedLoopFlight(planner=bare, feedback=FeedbackOptions())
    flight = mc.ClosedLoopFlight(planner=planner, feedback=FeedbackOptions())
    d = flight.describe()
    assert d["flight"] == "closed_loop_6dof_policy_feedback" and d["feedback_height"] == "wheel"
    assert mc.ClosedLoopFlight(planner=planner).describe()["flight"] == "closed_loop_6dof_adrc"
    run = dataclasses.replace(mc.draw_run(mc.SweepConfig(runs=1, seed=5), 0), delay=0.3, speed=20.0, height=50.0)
    out = flight(run)
    # measured: a safe touchdown 7.4 s after the failure at v_z 0.7, v_xb 1.7 m/s, rotor 61 % (the flight the
    # test is named for: the value function flies itself to the ground, and safely)
    assert out.index == 0 and out.message.startswith("touchdown") and out.touchdown_t > 0.3
    assert out.cause == expected_cause(out) == "safe" and out.landed_safely
    # one policy call per 0.053 s of flight after the delay (their time is machine-dependent: not asserted)
    assert out.replans == pytest.approx((out.touchdown_t - 0.3) / 0.0532, abs=2)
    assert out.plan_time > 0.0
    assert out.min_rotor_fraction <= out.rotor_fraction
    # the state the value function took over from, 0.3 s after the failure, and its landability
    entry = np.array(out.entry_state)
    # (the 3-DOF reference point is ~0.1 m above the lowest wheel, which starts at 50 m; 0.3 s lose ~0.1 m)
    assert entry.shape == (6,) and -51.0 < entry[State3.Z] < -49.0 and 15.0 < entry[State3.VX] < 25.0
    la = FAST_CHECK(run, out)
    assert la.landable and la.status == "landable" and la.entry_state == out.entry_state
    assert la.wind_along == run.wind.steady[0] and la.mass == pytest.approx(4500.0 * run.mass_factor, rel=1e-12)


# ---------------------------------------------------------------- the landability bound
def entry_flight(run: mc.RunConfig) -> mc.RunOutcome:
    """A stand-in flight that hands the planner a 3-DOF entry state: even runs at the draw's height and air
    speed (easy: 50-60 m, 18-22 m/s), odd runs in hover at 30 m, inside the H-V diagram's avoid band at 0 m/s
    (docs/hv.md: 6.9 m to above 110 m by the direct method). Even runs are "lost" and odd ones "safe", so that
    both sides of the comparison with the flights show."""
    om0 = 235.0 * math.pi / 30.0
    if run.index % 2 == 0:
        x = (-run.height, run.speed + run.wind.steady[0], 0.0, math.radians(-3.7), 0.0, om0)
    else:
        x = (-30.0, 0.0, 0.0, 0.0, 0.0, om0)
    safe = run.index % 2 == 1
    return mc.RunOutcome(index=run.index, landed_safely=safe, cause="safe" if safe else "vz", entry_state=x)


def test_landability_per_draw_in_a_sweep(tmp_path):
    """Each draw's landability is checked from its entry state with its own mass and along-track wind: the easy
    entry is landable (certified on the 3-DOF model), the hover at 30 m is not; the summary counts them against
    the flights' verdicts and the results file keeps the column."""
    cfg = mc.SweepConfig(runs=2, seed=4)
    res = mc.run_sweep(cfg, entry_flight, landability=FAST_CHECK)
    easy, hover = res.landability
    assert easy.landable and easy.status == "landable" and easy.vz <= 2.0 and abs(easy.vx) <= 3.0
    assert easy.min_rotor_fraction >= 0.60 and easy.touchdown_t > 0.0
    assert not hover.landable and hover.status in ("unsafe", "not_converged")
    for r, la in zip(res.runs, res.landability, strict=True):
        assert la.wind_along == r.wind.steady[0] and la.mass == pytest.approx(4500.0 * r.mass_factor, rel=1e-12)
    la = res.summary().landability
    assert (la.landable, la.safe_of_landable, la.landable_but_lost, la.safe_not_landable) == (1, 0, (0,), 1)
    assert la.landable_ci95 == mc.wilson_interval(1, 2) and la.safe_of_landable_ci95 == mc.wilson_interval(0, 1)
    assert la.safe_of_landable_rate == 0.0 and sum(la.statuses.values()) == 2
    assert "1 of 2 runs landable" in res.summary().table() and "landable but lost: 0" in res.summary().table()
    ds = mc.load_sweep(res.write(tmp_path / "s.nc"))
    assert [bool(b) for b in ds["landable"].values] == [True, False]
    assert ds["landability_wind_along_mps"].values[0] == res.runs[0].wind.steady[0]
    assert json.loads(ds.attrs["landability_summary"])["landable_but_lost"] == [0]
    # another flight of the same draws borrows the landability; a flight with other entries cannot
    again = mc.run_sweep(cfg, entry_flight)
    assert again.landability is None and again.summary().landability is None
    assert again.with_landability(res).summary().landability == la
    with pytest.raises(ValueError, match="run 0: its entry state differs"):
        mc.run_sweep(cfg, toy_flight).with_landability(res)


def test_landability_without_an_entry_or_outside_the_bounds():
    run = mc.draw_run(mc.SweepConfig(runs=1, seed=4), 0)
    ended = mc.RunOutcome(index=0, landed_safely=False, cause="trim", message="not converged")
    la = FAST_CHECK(run, ended)
    assert (la.landable, la.status) == (False, "no_entry") and "trim" in la.message
    # a rotor at 50 % is below the floor the direct method keeps: refused before any solve, one line
    slow = mc.RunOutcome(index=0, landed_safely=False, cause="rotor",
                         entry_state=(-50.0, 20.0, 0.0, 0.0, 0.0, 0.5 * 235.0 * math.pi / 30.0))  # fmt: skip
    la = FAST_CHECK(run, slow)
    assert (la.landable, la.status) == (False, "outside") and "initial omega = 50" in la.message
    with pytest.raises(ValueError, match="rotor_floor = 1.5"):
        mc.LandabilityCheck(rotor_floor=1.5)
    with pytest.raises(ValueError, match="max_guesses = 0"):
        mc.LandabilityCheck(max_guesses=0)
    with pytest.raises(ValueError, match="landable = True with status 'unsafe'"):
        mc.Landability(index=0, landable=True, status="unsafe")
