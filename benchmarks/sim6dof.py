"""Benchmark of the 6-DOF blade-element simulator: wall time for 10 s of simulated flight on one core.

Measured in one run:

* ``trim``         -- power-on level trim at the chosen speed (Newton/Broyden on revolution averages);
* ``flight``       -- 10 s of engine-off flight from that trim, frozen controls, RK4 with 5 deg of azimuth
                      per step (3.55 ms at 235 rpm, 2 820 steps, 11 280 right-hand-side evaluations);
* ``rhs``          -- one right-hand-side evaluation (15-DOF multibody, 4 x 12 blade elements, 6 x 8
                      tail-rotor stations, Pitt-Peters + VRS inflow, airframe), compiled;
* ``interpreted``  -- the same right-hand side and RK4 step with numba's JIT disabled
                      (``NUMBA_DISABLE_JIT=1``, i.e. the numpy code as written, in a subprocess) -- the
                      "before" of design.md rule 11; the "after" is the compiled figure.

The process is pinned to one core (``sched_setaffinity``) and BLAS threads are set to 1. Targets (issue 5):
10 s of flight in <= 5 s wall on one core. Writes ``benchmarks/results/sim6dof.json``.

With ``--validation`` it also prints (and stores under ``"validation"``) every validation number of the
model next to its reference: airfoil key values, Pitt-Peters steady states, flap response vs model.md
eq 15, conservation with no forces, hover collective/power and rotor decay vs the 3-DOF model (spec
table, model.md sec. 5, and ``autorot.model``), a level-trim table, and the 0-40 m/s power-off runs.

Usage::

    .venv/bin/python benchmarks/sim6dof.py                 # 20 m/s, 3 repeats
    .venv/bin/python benchmarks/sim6dof.py --speed 0 --repeats 5
    .venv/bin/python benchmarks/sim6dof.py --validation    # + the validation table (~40 s)
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402

from autorot import load_vehicle  # noqa: E402
from autorot.sim6dof import FrozenControls, HelicopterModel, Mode, Simulator, initial_state, trim_level_flight  # noqa: E402
from autorot.sim6dof.dynamics import rhs, rk4_step  # noqa: E402
from autorot.sim6dof.simulator import vehicle_hash  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "sim6dof.json"

_INTERPRETED = r"""
import json, sys, time
import numpy as np
from autorot import load_vehicle
from autorot.sim6dof import HelicopterModel, trim_level_flight
from autorot.sim6dof.dynamics import rhs, rk4_step
from autorot.sim6dof.state import State
v = load_vehicle()
model = HelicopterModel.from_vehicle(v)
m = model.args()
x = np.zeros(model.layout.size); x[State.Q0] = 1.0; x[State.OMEGA] = v.rotor_speed_nominal
x[State.INFLOW_0] = 10.0; x[model.layout.beta] = 0.05
u = np.array([0.12, 0.0, 0.0, 0.15])
n = int(sys.argv[1])
t0 = time.perf_counter()
for _ in range(n):
    rhs(x, u, 0, m)
t1 = time.perf_counter()
for _ in range(max(1, n // 4)):
    x, _ = rk4_step(x, u, 0.0035, 0, m)
t2 = time.perf_counter()
print(json.dumps({"rhs_us": (t1 - t0) / n * 1e6, "step_ms": (t2 - t1) / max(1, n // 4) * 1e3}))
"""


def pin_one_core() -> str:
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        return "pinned to one core"
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return "not pinned (sched_setaffinity unavailable)"


def interpreted(n: int) -> dict:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run(
        [sys.executable, "-c", _INTERPRETED, str(n)], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=20.0, help="trim speed, m/s (default 20)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated flight, s (default 10)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--interpreted-calls", type=int, default=40, help="rhs calls timed without the JIT")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--validation", action="store_true", help="also print the validation table")
    args = ap.parse_args(argv)
    pinning = pin_one_core()
    vehicle = load_vehicle("s58")
    model = HelicopterModel.from_vehicle(vehicle)
    m = model.args()

    t0 = time.perf_counter()
    trim = trim_level_flight(model, args.speed)  # also loads (or compiles, first time) the cached machine code
    first_trim = time.perf_counter() - t0
    trims, flights, steps = [], [], 0
    sim = Simulator(model)
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        trim = trim_level_flight(model, args.speed)
        trims.append(time.perf_counter() - t0)
        x0 = initial_state(model, trim, 3000.0)
        t0 = time.perf_counter()
        hist = sim.run(x0, FrozenControls(u=tuple(float(c) for c in trim.controls)), args.duration, u0=trim.controls)
        flights.append(time.perf_counter() - t0)
        steps = hist.t.size - 1
    x = trim.state
    u = trim.controls
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        rhs(x, u, int(Mode.ENGINE_OFF), m)
    rhs_us = (time.perf_counter() - t0) / n * 1e6
    t0 = time.perf_counter()
    for _ in range(n // 4):
        rk4_step(x, u, sim.dt, int(Mode.ENGINE_OFF), m)
    step_ms = (time.perf_counter() - t0) / (n // 4) * 1e3
    slow = interpreted(args.interpreted_calls)
    best = min(flights)
    result = {
        "benchmark": "sim6dof",
        "vehicle": vehicle.name,
        "vehicle_hash": vehicle_hash(vehicle),
        "speed_mps": args.speed,
        "simulated_s": args.duration,
        "dt_s": sim.dt,
        "steps": steps,
        "rhs_evaluations": 4 * steps,
        "flight_wall_s_best": best,
        "flight_wall_s_all": flights,
        "steps_per_s": steps / best,
        "real_time_factor": args.duration / best,
        "trim_wall_s_best": min(trims),
        "trim_iterations": trim.iterations,
        "trim_evaluations": trim.evaluations,
        "first_trim_wall_s_incl_cache_load_or_compile": first_trim,
        "rhs_us_compiled": rhs_us,
        "rk4_step_ms_compiled": step_ms,
        "rhs_us_interpreted": slow["rhs_us"],
        "rk4_step_ms_interpreted": slow["step_ms"],
        "jit_speedup_rhs": slow["rhs_us"] / rhs_us,
        "interpreted_flight_wall_s_estimate": slow["step_ms"] * 1e-3 * steps,
        "target_wall_s": 5.0,
        "meets_target": best <= 5.0,
        "cpu": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": np.__version__,
        "cores": pinning,
    }
    print(f"6-DOF S-58, {args.duration:g} s engine-off flight from {args.speed:g} m/s trim, {pinning}")
    print(
        f"  flight : {best:7.3f} s wall (best of {args.repeats}), {steps} RK4 steps of {sim.dt * 1e3:.2f} ms, "
        f"{steps / best:,.0f} steps/s, {args.duration / best:.1f}x real time   [target <= 5 s]"
    )
    print(f"  trim   : {min(trims):7.3f} s wall ({trim.iterations} iterations, {trim.evaluations} evaluations)")
    print(
        f"  rhs    : {rhs_us:7.1f} us compiled, {slow['rhs_us']:9.0f} us interpreted "
        f"(x{slow['rhs_us'] / rhs_us:.0f}); RK4 step {step_ms:.3f} ms compiled"
    )
    print(f"  without the JIT the flight would take ~{slow['step_ms'] * 1e-3 * steps:.0f} s")
    if args.validation:
        result["validation"] = validation(vehicle, model)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    tmp.replace(args.out)
    print(f"  wrote {args.out}", file=sys.stderr)
    return result


def _crossing(t, frac, level):
    i = int(np.argmax(frac <= level))
    if frac[i] > level or i == 0:
        return float("nan")
    return float(t[i - 1] + (frac[i - 1] - level) / (frac[i - 1] - frac[i]) * (t[i] - t[i - 1]))


def validation(vehicle, model) -> dict:  # noqa: C901 - a flat list of measurements
    """Every validation number of the 6-DOF model next to its reference (printed and returned)."""
    import math

    from autorot.sim6dof import ControlSchedule, ModelConfig, Output, State
    from autorot.sim6dof.dynamics import mechanics
    from autorot.sim6dof.inflow import inflow_derivative, mass_flow

    rows = []

    def row(what, value, ref, unit="", note=""):
        rows.append({"quantity": what, "value": value, "reference": ref, "unit": unit, "note": note})
        dev = ""
        if isinstance(ref, int | float) and ref not in (0, 0.0) and isinstance(value, int | float):
            dev = f"{100 * (value / ref - 1):+6.1f} %"
        print(f"  {what:52s} {value!s:>12.12} {ref!s:>12.12} {unit:8s} {dev:9s} {note}")

    print(f"  {'quantity':52s} {'6-DOF':>12s} {'reference':>12s}")
    foil = model.airfoil
    a = np.radians(np.arange(0.0, 8.01, 1.0))
    row(
        "airfoil dcl/da 0-8 deg, M=0",
        round(float(np.polyfit(a, foil.coefficients(a, 0.0)[0], 1)[0]), 3),
        6.0,
        "1/rad",
        "SAND80-2114 / TN-3361 (spec B.2)",
    )
    aa = np.radians(np.arange(0.0, 30.0, 0.5))
    cl = foil.coefficients(aa, 0.0)[0]
    row("airfoil cl_max", round(float(cl.max()), 3), 1.33, "", f"at {math.degrees(aa[np.argmax(cl)]):.1f} deg (13)")
    cl_, cd_ = foil.coefficients(np.radians([0.0, 90.0, 172.0]), 0.0)
    row("airfoil cd0", round(float(cd_[0]), 4), 0.008)
    row("airfoil cd(90 deg)", round(float(cd_[1]), 3), 1.80, "", "SAND80-2114; TN-3361 (2-D): 2.02-2.08")
    row("airfoil |cl(172 deg)|", round(abs(float(cl_[2])), 3), 0.78)

    rho, area, rr = vehicle.air_density, vehicle.disc_area, vehicle.rotor_radius
    thrust = vehicle.weight
    nu_h = math.sqrt(thrust / (2 * rho * area))

    def settle(vx, vc, kappa, vrs, t_end=20.0, dt=2e-3):
        v = np.array([nu_h, 0.0, 0.0])
        f = np.array([thrust, 0.0, 0.0])
        for _ in range(round(t_end / dt)):

            def d(w):
                v1, vm, chi = mass_flow(w[0], thrust, vx, vc, rho, area, kappa, vrs, 0.5)
                return inflow_derivative(w, f, v1, vm, chi, rho, area, rr)

            k1 = d(v)
            k2 = d(v + 0.5 * dt * k1)
            k3 = d(v + 0.5 * dt * k2)
            k4 = d(v + dt * k3)
            v = v + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return v

    v = settle(0.0, 0.0, 1.0, False)
    row("Pitt-Peters hover v0 (pure)", round(float(v[0]), 6), round(nu_h, 6), "m/s", "momentum sqrt(T/2 rho A)")
    v = settle(0.0, 0.0, vehicle.induced_power_factor, True)
    row(
        "Pitt-Peters hover v0 (VRS-corrected, kappa)",
        round(float(v[0]), 6),
        round(vehicle.induced_power_factor * nu_h, 6),
        "m/s",
        "kappa nu_h (model.md eq 9)",
    )
    for vx in (20.0, 40.0):
        v = settle(vx, 0.0, 1.0, False)
        _, _, chi = mass_flow(v[0], thrust, vx, 0.0, rho, area, 1.0, False, 0.5)
        row(
            f"lambda_c/lambda_0 at {vx:g} m/s",
            round(float(v[2] / v[0]), 6),
            round(15 * math.pi / 32 * math.tan(chi / 2), 6),
            "",
            "(15 pi/32) tan(chi/2)",
        )
    v = settle(0.0, -1.5 * nu_h, 1.0, True, t_end=40.0)
    row("VRS descent 1.5 nu_h: v0/nu_h", round(float(v[0] / nu_h), 4), 1.728, "", "model.md table")

    free = HelicopterModel.from_vehicle(vehicle, ModelConfig(aerodynamics=False, gravity=False, lag_damper=False))
    mf = free.args()
    rng = np.random.default_rng(1)
    x = np.zeros(free.layout.size)
    x[State.Q0 : State.Q3 + 1] = (0.97, 0.1, -0.05, 0.2)
    x[State.Q0 : State.Q3 + 1] /= np.linalg.norm(x[State.Q0 : State.Q3 + 1])
    x[State.U : State.R + 1] = (10.0, -3.0, 2.0, 0.3, -0.2, 0.4)
    x[State.OMEGA] = 25.0
    for sl in (free.layout.beta, free.layout.zeta, free.layout.beta_dot, free.layout.zeta_dot):
        x[sl] = rng.uniform(-0.1, 0.2, free.layout.n_blades)
    ke0, _, m0 = mechanics(x, mf)
    x1 = x.copy()
    for _ in range(1000):
        x1, _ = rk4_step(x1, np.zeros(4), 1e-3, 0, mf)
    ke1, _, m1 = mechanics(x1, mf)
    row("free 15-DOF tree, 1 s: |dE|/E", f"{abs(ke1 - ke0) / ke0:.1e}", 0, "", "RK4 1 ms, no forces")
    row("free 15-DOF tree, 1 s: |d momentum|/|momentum|", f"{np.abs(m1 - m0).max() / np.abs(m0).max():.1e}", 0)

    refs = {"model.md sec. 5": {"coll": 7.9, "power": 693.0, "t90": 0.69, "t80": 1.55, "t90_20": 0.99}}
    try:
        from autorot.model import ModelParams
        from autorot.model.integrate import simulate
        from autorot.model.trim import trim_level

        p = ModelParams()
        h3 = trim_level(0.0, p)
        r3 = {"coll": math.degrees(h3.collective), "power": h3.power / 1e3}
        for key, spd in (("", 0.0), ("_20", 20.0)):
            tr3 = trim_level(spd, p)
            t, xs, _ = simulate(tr3.state, tr3.control, 0.005, 3.0, p)
            fr = xs[:, 5] / p.vehicle.rotor_speed_nominal
            r3["t90" + key] = _crossing(t, fr, 0.9)
            if not key:
                r3["t80"] = _crossing(t, fr, 0.8)
        refs["autorot.model"] = {k: round(v, 3) for k, v in r3.items()}
    except ImportError:  # pragma: no cover
        pass
    sim = Simulator(model)
    trims = {}
    for spd in (0.0, 10.0, 20.0, 30.0, 40.0):
        trims[spd] = trim_level_flight(model, spd)
    hv = trims[0.0]
    cuts = {}
    for spd in (0.0, 20.0):
        tr = trims[spd]
        cuts[spd] = sim.run(
            initial_state(model, tr, 1000.0),
            FrozenControls(u=tuple(float(c) for c in tr.controls)),
            3.5,
            u0=tr.controls,
        )
    for name, ref in refs.items():
        row(f"hover collective vs 3-DOF [{name}]", round(math.degrees(hv.controls[0]), 3), ref["coll"], "deg")
        row(
            f"hover total shaft power vs 3-DOF [{name}]",
            round(hv.power / 1e3, 1),
            ref["power"],
            "kW",
            "main + tail rotor",
        )
        row(f"hover main-rotor power vs 3-DOF [{name}]", round(hv.main_rotor_power / 1e3, 1), ref["power"], "kW")
        h = cuts[0.0]
        row(f"power cut hover: t(90 %) [{name}]", round(_crossing(h.t, h.rotor_fraction, 0.9), 3), ref["t90"], "s")
        row(f"power cut hover: t(80 %) [{name}]", round(_crossing(h.t, h.rotor_fraction, 0.8), 3), ref["t80"], "s")
        h = cuts[20.0]
        row(f"power cut 20 m/s: t(90 %) [{name}]", round(_crossing(h.t, h.rotor_fraction, 0.9), 3), ref["t90_20"], "s")
    row("hover tail-rotor power", round(hv.tail_rotor_power / 1e3, 1), "-", "kW")
    if "autorot.model" in refs:  # ground effect (Cheeseman & Bennett, model.md eq 12) against the 3-DOF model
        from autorot.model.longitudinal import loads
        from autorot.sim6dof.rigid_body import quat_to_dcm

        nu3_oge = float(loads(h3.state, h3.control, p).induced_velocity)
        for hw in (0.5, 3.0):
            ige = trim_level_flight(model, 0.0, height_m=hw)
            c = quat_to_dcm(ige.state[State.Q0 : State.Q3 + 1])
            hub = -(ige.state[State.Z] + c[2] @ np.array([-vehicle.hub_aft_of_cg, 0.0, -vehicle.hub_height_above_cg]))
            t3 = trim_level(0.0, p, height=hub - vehicle.hub_height_on_ground)
            nu3 = float(loads(t3.state, t3.control, p).induced_velocity)
            f_g = float(ige.outputs[Output.GROUND_EFFECT])
            label = f"hover in ground effect, wheels {hw:g} m up (hub {hub:.2f} m)"
            row(f"{label}: induced velocity f_G v0 vs 3-DOF", round(f_g * float(ige.state[State.INFLOW_0]), 4),
                round(nu3, 4), "m/s", f"f_G = {f_g:.4f}; out of ground effect {hv.state[State.INFLOW_0]:.4f} / "
                f"{nu3_oge:.4f}")  # fmt: skip
            row(f"{label}: main-rotor power saved vs 3-DOF", round((hv.main_rotor_power - ige.main_rotor_power) / 1e3,
                1), round((h3.power - t3.power) / 1e3, 1), "kW", f"collective {math.degrees(ige.controls[0]):.2f} deg")
    # like for like: the 3-DOF hover equations (eqs 9, 13, 17c) by quadrature with the 6-DOF's section data
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "sim6dof"))
    from reference_3dof import hover_blade_element_momentum

    bem = hover_blade_element_momentum(
        vehicle, foil.coefficients, root=vehicle.blade_root_cutout / rr, tip_loss=vehicle.tip_loss, small_angle=False
    )
    note = "3-DOF eqs, NACA 0012 table"
    row("hover collective vs 3-DOF eqs, same sections", round(math.degrees(hv.controls[0]), 3),
        round(bem["collective_deg"], 3), "deg", note)  # fmt: skip
    row("hover main-rotor power vs 3-DOF eqs, same sections", round(hv.main_rotor_power / 1e3, 1),
        round(bem["power_kw"], 1), "kW", note)  # fmt: skip
    for spd, tr in trims.items():
        xs = initial_state(model, tr, 1000.0)  # out of ground effect, as the trim (z = 0 is on the ground)
        b = []
        xx = xs.copy()
        spr = round(2 * math.pi / (vehicle.rotor_speed_nominal * tr.dt))
        psi = []
        for _ in range(spr):
            b.append(xx[model.layout.beta][0])
            psi.append(xx[State.PSI])
            xx, _ = rk4_step(xx, tr.controls, tr.dt, int(Mode.BODY_FIXED), model.args())
        b, psi = np.array(b), np.array(psi)
        tip = vehicle.tip_speed_nominal
        mu = xs[State.U] / tip
        lam = xs[State.INFLOW_0] / tip - xs[State.W] / tip
        th0, th1s = tr.controls[0], tr.controls[2]
        tw, bb, gam = vehicle.blade_twist, vehicle.tip_loss, model.lock_number
        q0 = gam / 8 * (
            (th0 - 0.75 * tw) * (1 + mu**2) * bb**4
            + 0.8 * tw * (1 + 5 / 6 * mu**2) * bb**5
            - 4 / 3 * (lam - mu * th1s) * bb**3
        ) - 1.5 * vehicle.gravity / (vehicle.rotor_speed_nominal**2 * rr)
        q1c = -8 / 3 * mu * (th0 - 0.75 * (lam - mu * th1s)) / (1 - 0.5 * mu**2) - th1s
        row(
            f"flap beta0 at {spd:g} m/s vs eq 15",
            round(math.degrees(b.mean()), 3),
            round(math.degrees(q0), 3),
            "deg",
            f"gamma = {gam:.2f} (hinge)",
        )
        row(
            f"flap beta1c at {spd:g} m/s vs eq 15",
            round(math.degrees(2 * np.mean(b * np.cos(psi))), 3),
            round(math.degrees(q1c), 3),
            "deg",
        )
        s_ = tr.summary()
        row(
            f"trim {spd:g} m/s: theta / coll / 1s / 1c / pedal / phi",
            round(s_["theta_deg"], 2),
            "-",
            "deg",
            f"{s_['collective_deg']:.2f} / {s_['cyclic_deg']:.2f} / {s_['lateral_cyclic_deg']:.2f} / "
            f"{s_['pedal_deg']:.2f} / {s_['phi_deg']:.2f}; {s_['power_kw']:.0f} kW",
        )
    sched = ControlSchedule(times=(0.0, 1.0), values=((0, 0, 0, 0), (-math.radians(6.0), 0, 0, 0)))
    for spd, tr in trims.items():
        x0 = initial_state(model, tr, 3000.0)
        for name, ctrl in (
            ("frozen", FrozenControls(u=tuple(float(c) for c in tr.controls))),
            ("collective -6 deg", lambda t, x, u, _s=sched, _u=tr.controls: _s(t, x, _u)),
        ):
            h = sim.run(x0, ctrl, 10.0, u0=tr.controls)
            fin = np.all(np.isfinite(h.x))
            d = h.state_dict(-1)
            row(
                f"10 s power-off from {spd:g} m/s, {name}: finite",
                bool(fin),
                True,
                "",
                f"min rotor {100 * h.rotor_fraction.min():.1f} %, final vz {d['vz_mps']:.1f} m/s",
            )
    return {"rows": rows, "references": refs}


if __name__ == "__main__":
    main()
