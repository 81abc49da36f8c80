"""The figures show what they promise: the limits (eq 28's touchdown limits, the box's rotor-speed floor), the
controls as the paper's Fig. 4 does, and a title that names what computed the value function."""

import numpy as np
import pytest

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def case1():
    import autorot

    return autorot.plan("1", autorot.load_value())


def _hlines(ax) -> set[float]:
    return {round(float(ln.get_ydata()[0]), 6) for ln in ax.get_lines() if len(set(ln.get_ydata())) == 1}


def test_plan_figure_has_the_limits_and_the_controls(case1, tmp_path):
    from autorot.dp import Problem
    from autorot.dp.problem import VERDICT_ROTOR_FLOOR
    from autorot.plotting import plot_plans

    fig = plot_plans([case1], tmp_path / "plan.png", labels=["case 1"])
    assert (tmp_path / "plan.png").stat().st_size > 0
    ax = fig.axes
    assert len(ax) == 6
    p = Problem()
    assert p.landing_vz_max in _hlines(ax[0])
    assert {p.landing_vx_max, -p.landing_vx_max} <= _hlines(ax[1])
    assert round(100.0 * VERDICT_ROTOR_FLOOR, 6) in _hlines(ax[3])  # the flight box's 60 % floor, not the box's 62
    # the control panels plot the plan's controls, in degrees, step by step
    for k, a in enumerate(ax[4:]):
        y = a.get_lines()[0].get_ydata()
        assert np.allclose(y[:-1], np.degrees(case1.trajectory.u[:, k]))


def test_titles_name_the_value_functions_solver(case1):
    from autorot.plotting import plot_plans

    assert "FT-DP" not in plot_plans([case1])._suptitle.get_text()
    assert "exact DP value" in plot_plans([case1], source="exact DP value")._suptitle.get_text()
