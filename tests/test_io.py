"""Value-function files: round trip, wrong problem, corrupt and truncated files, checkpoint and resume."""

import math

import numpy as np
import pytest

from autorot.dp import Problem
from autorot.io import SolveSpec, ValueFileError, load_value, save_value, solve_to_file

TINY = SolveSpec(levels=(4, 5), r_max=3, iterations_per_level=3)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    path = tmp_path_factory.mktemp("v") / "value.npz"
    return path, solve_to_file(Problem(), path, TINY)


def test_round_trip_and_contents(solved):
    path, vf = solved
    back = load_value(path, Problem())
    assert back.complete and back.spec == TINY and back.problem_digest == Problem().digest
    assert len(back.history) == 6 and [h.level for h in back.history] == [0, 0, 0, 1, 1, 1]
    assert back.value.grid.shape == (5,) * 6
    assert all(np.array_equal(a, b) for a, b in zip(back.value.cores, vf.value.cores, strict=True))
    assert not path.with_name(path.name + ".partial.npz").exists()


def test_file_of_another_problem_is_rejected(solved):
    path, _ = solved
    with pytest.raises(ValueFileError, match="another problem"):
        load_value(path, Problem(discount=0.05))


def test_corrupt_and_truncated_files_are_clear_errors(solved, tmp_path):
    path, _ = solved
    data = path.read_bytes()
    (tmp_path / "trunc.npz").write_bytes(data[: len(data) // 2])
    (tmp_path / "junk.npz").write_bytes(b"not a zip file at all")
    for name in ("trunc.npz", "junk.npz"):
        with pytest.raises(ValueFileError, match="corrupt or truncated") as info:
            load_value(tmp_path / name)
        assert "\n" not in str(info.value) and name in str(info.value)
    with pytest.raises(FileNotFoundError):
        load_value(tmp_path / "missing.npz")


def test_interrupted_solve_resumes_from_its_checkpoint(tmp_path):
    path = tmp_path / "v.npz"
    calls = []

    def interrupt_after_four(rec):
        calls.append(rec.iteration)
        if len(calls) == 4:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        solve_to_file(Problem(), path, TINY, progress=interrupt_after_four)
    partial = path.with_name(path.name + ".partial.npz")
    ck = load_value(partial, Problem())
    assert not path.exists() and not ck.complete and len(ck.history) == 4 and ck.level == 1
    resumed = []
    vf = solve_to_file(Problem(), path, TINY, progress=lambda rec: resumed.append(rec.iteration))
    assert resumed == [5, 6]  # only the iterations the interruption had not finished
    assert vf.complete and len(vf.history) == 6 and not partial.exists()


def test_save_is_atomic_no_temporary_left(solved, tmp_path):
    _, vf = solved
    save_value(tmp_path / "a.npz", vf)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz"]


def test_spec_validation():
    with pytest.raises(ValueError, match="levels"):
        SolveSpec(levels=(40, 20))
    with pytest.raises(ValueError, match="max rank"):
        SolveSpec(r_max=0)
    with pytest.raises(ValueError, match="needs the semi-Lagrangian scheme"):
        SolveSpec(scheme="mca", estimator="double")
    assert SolveSpec(estimator="double").settings().estimator == "double"


def test_spec_validation_and_what_it_builds():
    spec = SolveSpec()
    assert spec.semi_lagrangian() is not None and spec.value_transform().kind == "log"
    assert SolveSpec(scheme="mca").semi_lagrangian() is None
    for kwargs, message in (({"scheme": "euler"}, "scheme = 'euler'"), ({"z_power": 0.5}, "z_power = 0.5"),
                            ({"transform": "sqrt"}, "kind = 'sqrt'"), ({"dt": -1.0}, "dt = -1.0")):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            SolveSpec(**kwargs)


def test_problem_grid_clusters_heights_towards_the_ground():
    from autorot.io import problem_grid

    p = Problem()
    g = problem_grid(p, 7, z_power=2.0)
    z = g.nodes[0]
    assert z[0] == p.lower[0] and z[-1] == 0.0
    np.testing.assert_allclose(z, p.lower[0] * (1 - np.linspace(0, 1, 7)) ** 2, rtol=0, atol=1e-15)
    assert np.all(np.diff(np.diff(z)) < 0)  # spacing shrinks towards the ground
    # the others uniform (lo + (hi - lo) s against linspace: round-off of the normalised box, |x| <= 21)
    np.testing.assert_allclose(g.nodes[3], np.linspace(p.lower[3], p.upper[3], 7), rtol=0, atol=1e-13)


def test_landing_grid_holds_the_safe_landing_limits_as_nodes():
    """planner.md sec. 7: nodes at v_z = 0, 2 m/s, v_x = 0, +-3 m/s, theta = +-12 deg, q = 0, +-10 deg/s."""
    from autorot.io import SolveSpec, nodes_with_breakpoints, problem_grid

    p = Problem()
    g = problem_grid(p, 13, z_power=2.0, kind="landing")
    assert g.shape == (13, 10, 10, 9, 7, 7) and g.size == 573_300
    np.testing.assert_array_equal(g.nodes[0], problem_grid(p, 13, z_power=2.0).nodes[0])
    si = p.normalize(np.ones(6))  # normalised units per SI unit
    must = {1: (-3.0, 0.0, 3.0), 2: (0.0, 2.0), 3: (-math.radians(12), math.radians(12)),
            4: (-math.radians(10), 0.0, math.radians(10)), 5: (p.model.vehicle.rotor_speed_nominal,)}  # fmt: skip
    for k, values in must.items():
        nodes = g.nodes[k]
        assert nodes[0] == pytest.approx(p.lower[k]) and nodes[-1] == pytest.approx(p.upper[k])
        assert np.all(np.diff(nodes) > 0)
        for v in values:
            assert np.min(np.abs(nodes - v * si[k])) < 1e-12, (k, v)
    # the free nodes spread evenly inside each gap between breakpoints
    np.testing.assert_allclose(nodes_with_breakpoints(0.0, 10.0, [2.0], 6), [0, 2, 4, 6, 8, 10], atol=1e-15)
    with pytest.raises(ValueError, match="cannot hold"):
        nodes_with_breakpoints(0.0, 1.0, [0.2, 0.5, 0.7], 4)
    assert SolveSpec(grid="landing").level_grid(p, 13).shape == g.shape
    with pytest.raises(ValueError, match="grid = 'fine'"):
        SolveSpec(grid="fine")


def test_flare_grid_adds_nodes_where_the_touchdown_is_decided():
    """The flare grid: the landing grid's limits and v_x 1.5, 4.5 m/s, v_z 1, 3 m/s, theta 0, +-6 deg, q +-5 deg/s,
    rotor 65, 70, 75 %; 3,011,580 nodes at N = 20, 6 of its heights in the last 10 m."""
    from autorot.io import FLARE_SPEC, problem_grid

    p = Problem()
    g = problem_grid(p, 20, z_power=2.0, kind="flare")
    assert g.shape == (20, 13, 13, 11, 9, 9) and g.size == 3_011_580
    assert FLARE_SPEC.level_grid(p, 20) == g and FLARE_SPEC.levels == (13, 20)
    si = p.normalize(np.ones(6))
    deg, om = math.radians(1.0), p.model.vehicle.rotor_speed_nominal
    must = {1: (-3.0, 0.0, 1.5, 3.0, 4.5), 2: (0.0, 1.0, 2.0, 3.0), 3: tuple(d * deg for d in (-12, -6, 0, 6, 12)),
            4: tuple(d * deg for d in (-10, -5, 0, 5, 10)), 5: (0.65 * om, 0.70 * om, 0.75 * om, om)}  # fmt: skip
    for k, values in must.items():
        assert np.all(np.diff(g.nodes[k]) > 0)
        for v in values:
            assert np.min(np.abs(g.nodes[k] - v * si[k])) < 1e-12, (k, v)
    heights = -np.asarray(g.nodes[0]) / si[0]
    assert np.count_nonzero(heights <= 10.0) == 6
    assert problem_grid(p, 13, z_power=2.0, kind="landing").shape == (13, 10, 10, 9, 7, 7)  # unchanged
    with pytest.raises(ValueError, match="expected one of uniform, landing, aim, aim-limits, flare"):
        problem_grid(p, 13, kind="fine")


def test_flare_band_grid_is_the_landing_grid_with_a_height_in_each_cell_from_3_to_31_m():
    from autorot.io import FLARE_BAND_M, problem_grid

    p = Problem()
    band, land = problem_grid(p, 13, z_power=2.0, kind="flare-band"), problem_grid(p, 13, z_power=2.0, kind="landing")
    assert band.shape == (17, 10, 10, 9, 7, 7) and band.size == 749_700
    for k in range(1, 6):
        np.testing.assert_array_equal(band.nodes[k], land.nodes[k])
    si = p.normalize(np.ones(6))[0]
    h_band, h_land = -np.asarray(band.nodes[0]) / si, -np.asarray(land.nodes[0]) / si
    assert set(np.round(h_land, 9)) <= set(np.round(h_band, 9))  # every landing-grid height kept
    added = np.array(sorted(set(np.round(h_band, 9)) - set(np.round(h_land, 9))))
    # the middles of the cells (30, 20.8), (20.8, 13.3), (13.3, 7.5), (7.5, 3.3) m, none below 3 m
    np.testing.assert_allclose(added, [5.416666667, 10.416666667, 17.083333333, 25.416666667], atol=1e-8)
    assert np.all((added > FLARE_BAND_M[0]) & (added < FLARE_BAND_M[1]))
    assert np.all(np.diff(band.nodes[0]) > 0)


def test_aim_grid_holds_the_exceedance_touchdown_cost_exactly_where_the_landing_grid_bends_it():
    """The "aim" grid has the landing grid's shape with the landing aim (v_z 1.5, v_x 2.5 m/s, theta 10 deg,
    q 8 deg/s) among its nodes instead of the limits. The exceedance cost is a sum of one-dimensional functions
    linear but for a bend at each aim, so multilinear interpolation of its node values (scipy's, a second
    implementation) is exact on the aim grid and not on the landing grid, whose limit nodes bend it there."""
    from scipy.interpolate import RegularGridInterpolator

    from autorot.io import problem_grid

    p = Problem()
    aim, land = problem_grid(p, 13, z_power=2.0, kind="aim"), problem_grid(p, 13, z_power=2.0, kind="landing")
    assert aim.shape == land.shape == (13, 10, 10, 9, 7, 7)
    np.testing.assert_array_equal(aim.nodes[0], land.nodes[0])
    si = p.normalize(np.ones(6))
    vz, vx, th, q = p.landing_aim
    for k, values in {1: (-vx, 0.0, vx), 2: (0.0, vz), 3: (-th, th), 4: (-q, 0.0, q)}.items():
        for v in values:
            assert np.min(np.abs(aim.nodes[k] - v * si[k])) < 1e-12, (k, v)
    rng = np.random.default_rng(3)
    om = p.model.vehicle.rotor_speed_nominal
    lo = p.normalize([0.0, -5.0, -5.0, math.radians(-30), math.radians(-20), 0.65 * om])
    hi = p.normalize([0.0, 5.0, 5.0, math.radians(30), math.radians(20), 1.1 * om])
    xs = lo + (hi - lo) * rng.random((4000, 6))
    exact = p.terminal_cost(xs)
    errors = {}
    for name, g in (("aim", aim), ("landing", land)):
        mesh = np.stack(np.meshgrid(*g.nodes[1:], indexing="ij"), axis=-1)
        nodes = np.concatenate([np.zeros((*mesh.shape[:-1], 1)), mesh], axis=-1)
        interp = RegularGridInterpolator(g.nodes[1:], p.terminal_cost(nodes), method="linear")
        errors[name] = np.max(np.abs(interp(xs[:, 1:]) - exact))
    assert errors["aim"] < 1e-9 * np.max(exact)
    assert errors["landing"] > 100.0  # the limit nodes charge up to a few hundred inside the aim's free band


def test_default_value_prefers_the_cache_then_a_fitting_packaged_file(solved, tmp_path, monkeypatch):
    from autorot.io import default_value

    path, vf = solved
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    messages = []
    got = default_value(Problem(), progress=messages.append, packaged=path)  # the packaged file fits
    assert got.problem_digest == Problem().digest and messages == []
    # a packaged file of another problem is refused with a message, and a fresh solve lands in the cache
    other = Problem(discount=0.02)
    got = default_value(other, progress=messages.append, packaged=path,
                        spec=SolveSpec(levels=(4,), r_max=2, iterations_per_level=1))  # fmt: skip
    assert got.problem_digest == other.digest
    assert "does not fit this problem" in messages[0] and "solving it once" in messages[1]
    assert messages[2].startswith("autorot: FT-DP on 4,096 nodes (4x4x4x4x4x4): ~")  # the estimate, before it
    assert (tmp_path / "cache" / "autorot" / f"value-{other.digest[:16]}.npz").is_file()
    again = default_value(other, progress=messages.append, packaged=path)  # now from the cache, silently
    assert again.problem_digest == other.digest and len(messages) == 4


def test_value_file_gives_the_policy_of_its_scheme(solved):
    _, vf = solved
    pol = vf.policy(Problem())
    assert pol.scheme == vf.spec.semi_lagrangian() and pol.value.transform == vf.spec.value_transform()


def test_packaged_value_function_fits_the_default_problem():
    # the file shipped in the wheel (made by `autorot solve` with its defaults, EXACT_SPEC) must be the default
    # problem's: otherwise a new user's first `autorot plan` would re-solve; re-make it when Problem() changes
    from autorot.io import EXACT_SPEC, PACKAGED_VALUE

    vf = load_value(PACKAGED_VALUE, Problem())
    assert vf.complete and vf.spec == EXACT_SPEC


def test_atomic_writes_get_the_umask_mode_not_mkstemps_0600(tmp_path):
    import os

    from autorot.io import write_text_atomic

    old = os.umask(0o022)
    try:
        path = write_text_atomic(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert (path.stat().st_mode & 0o777) == 0o644
