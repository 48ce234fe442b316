"""The ``ranging`` model end to end: Examples 1 and 2 (spec 04 §9), RT-12/13/14, outputs, errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from etcsim import cli
from etcsim.analysis.figures import kept_figures
from etcsim.errors import FilterDivergence
from etcsim.observability.filters import RangeLTVKF
from etcsim.runner import simulate as run
from tests.conftest import SCENARIOS, scenario
from tests.figure_contents import panels


@pytest.fixture(scope="module")
def example1():
    return {seed: run(scenario("ranging_example1", seed=seed)) for seed in (0, 1)}


@pytest.fixture(scope="module")
def example2():
    return {seed: run(scenario("ranging_example2", seed=seed)) for seed in (0, 1)}


def test_example1_meets_the_issue_bounds_and_rt12(example1):
    """Seed 0 within the issue's bounds (EKF 1.0 m, KF-LTV 1.2 m); seeds 0-1 within RT-12."""
    m = example1[0].summary["metrics"]
    assert m["pos_err_tail_mean_ekf"] <= 1.0
    assert m["pos_err_tail_mean_kf_ltv"] <= 1.2
    for result in example1.values():
        m = result.summary["metrics"]
        for name in ("ekf", "kf_ltv"):
            assert m[f"pos_err_tail_mean_{name}"] < 3.0
            assert m[f"vel_err_tail_mean_{name}"] < 0.1


def test_example1_prior_errors_and_counts(example1):
    """RT-12: before the first update the errors are 67.08 m and 0.361 m/s; 4001 samples."""
    m = example1[0].summary["metrics"]
    assert m["prior_pos_err"] == pytest.approx(np.hypot(30.0, 60.0), rel=1e-12)
    assert m["prior_vel_err"] == pytest.approx(np.hypot(0.2, 0.3), rel=1e-12)
    assert m["updates"] == 4001 and m["dropped_late"] == 0
    assert (m["gramian_rank"], m["gramian_cols"], m["verdict"]) == (7, 7, "observable")
    assert m["gramian_lam_min"] == pytest.approx(3.92e-3, rel=0.05)
    assert not [k for k in m if k.startswith("pos_err_") and "tail_mean" not in k]


def test_example2_meets_the_issue_bounds_and_rt13(example2):
    """Seed 0 within the issue's bounds (EKF 1.2 m, KF-LTV 2.0 m); seeds 0-1 within RT-13."""
    m = example2[0].summary["metrics"]
    assert m["pos_err_tail_mean_ekf"] <= 1.2
    assert m["pos_err_tail_mean_kf_ltv"] <= 2.0
    for result in example2.values():
        m = result.summary["metrics"]
        for name in ("ekf", "kf_ltv"):
            assert m[f"pos_err_tail_mean_{name}"] < 3.0
            assert m[f"current_err_tail_mean_{name}"] < 0.05
    assert (m["gramian_rank"], m["gramian_cols"], m["verdict"]) == (9, 9, "observable")
    assert m["gramian_lam_min"] == pytest.approx(3.0e-5, rel=0.05)


def _col(table, name):
    return table.column(name).to_numpy(zero_copy_only=False)


def test_the_tail_mean_is_the_mean_of_the_records_in_the_tail(example1):
    """An independent recomputation from records.parquet over t in [300, 400]."""
    result = example1[1]
    t, hook = _col(result.records, "t"), _col(result.records, "hook")
    tail = (hook != "start") & (t >= 300.0 - 1e-9)
    assert tail.sum() == 1001
    m = result.summary["metrics"]
    expected = _col(result.records, "pos_err_kf_ltv")[tail].mean()
    assert m["pos_err_tail_mean_kf_ltv"] == pytest.approx(expected, rel=1e-12)
    innovation = np.abs(_col(result.records, "innovation_ekf")).max()
    assert m["innovation_abs_max_ekf"] == pytest.approx(innovation, rel=1e-15)


def test_signals_carry_truth_estimates_and_covariance_diagonals(example1):
    """Columns per filter; the held estimate at a sample instant is that sample's posterior."""
    signals, records = example1[0].signals, example1[0].records
    names = set(signals.column_names)
    assert {"p_1", "q_2", "v_1", "q_ekf_1", "v_kf_ltv_2", "P_ekf_4", "P_kf_ltv_7"} <= names
    k = int(np.flatnonzero(np.isclose(_col(signals, "t"), 250.0))[0])
    j = int(np.flatnonzero(np.isclose(_col(records, "t"), 250.0))[0])
    error = np.hypot(*(_col(signals, f"q_ekf_{d}")[k] - _col(signals, f"q_{d}")[k] for d in (1, 2)))
    assert error == pytest.approx(_col(records, "pos_err_ekf")[j], rel=1e-9)


def test_seeds_reproduce_and_differ(example1):
    """The same seed gives the same numbers; another seed other noise."""
    again = run(scenario("ranging_example1", "horizon=20", "ranging.tail=10", seed=1))
    innovation = _col(again.records, "innovation_ekf")
    assert np.array_equal(
        innovation, _col(example1[1].records, "innovation_ekf")[: innovation.size]
    )
    assert not np.array_equal(
        innovation, _col(example1[0].records, "innovation_ekf")[: innovation.size]
    )


def test_negative_control_shows_the_twin():
    """RT-14: started at the twin with exact increments the innovation stays below 1e-6 m, and
    the tail error is the distance between twin and truth, ||(0, 0, 0.8 t - 100)||."""
    result = run(scenario("ranging_nav_twin"))
    m = result.summary["metrics"]
    assert m["innovation_abs_max_ekf"] < 1e-6
    t = np.arange(2000, 3001) * 0.1
    assert m["pos_err_tail_mean_ekf"] == pytest.approx(np.mean(np.abs(0.8 * t - 100.0)), rel=1e-9)
    assert m["current_err_tail_mean_ekf"] == pytest.approx(0.8, rel=1e-9)
    assert m["verdict"] == "unobservable"


def test_negative_control_with_held_velocity_samples():
    """RT-14, second bullet: with the held u_m the innovation stays below 1e-2 m (ZOH only)."""
    result = run(scenario("ranging_nav_twin", "ranging.increments=velocity", "horizon=100"))
    assert result.summary["metrics"]["innovation_abs_max_ekf"] < 1e-2


def test_a_filter_losing_definiteness_stops_the_run(monkeypatch, tmp_path, capsys):
    """One line naming agent, instant and filter, exit 1, and no run folder."""
    monkeypatch.setattr(
        RangeLTVKF, "_process_noise", lambda self, dt: -1e3 * dt * np.eye(len(self.a))
    )
    out = tmp_path / "run"
    path = str(SCENARIOS / "ranging_example1.yaml")
    short = ["--set", "horizon=1", "--set", "ranging.tail=1"]
    assert cli.main(["run", path, "--out", str(out), *short]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: filter 'kf_ltv' of agent 1 failed at t=0.1 s:")
    assert "positive definite" in err and len(err.splitlines()) == 1
    assert not out.exists()
    with pytest.raises(FilterDivergence):
        run(scenario("ranging_example1", "horizon=1", "ranging.tail=1"))


def test_info_prints_the_observability_report(capsys):
    """etcsim info: rank, lam_min, cond, verdict and theorem, as text and as JSON."""
    path = str(SCENARIOS / "ranging_example1.yaml")
    assert cli.main(["info", path, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert {"rank", "cols", "lam_min", "cond", "verdict", "theorem"} <= report.keys()
    assert (report["rank"], report["cols"], report["verdict"]) == (7, 7, "observable")
    assert cli.main(["info", path]) == 0
    text = capsys.readouterr().out
    assert "verdict" in text and "observable" in text and "theorem" in text


@pytest.mark.parametrize(
    ("name", "curves", "zlabel", "second"),
    [
        (
            "ranging_example1",
            ["tracker", "target", "EKF estimate", "KF-LTV estimate"],
            "",
            "||v - v_hat|| [m/s]",
        ),
        (
            "ranging_example2",
            ["vehicle", "EKF estimate", "KF-LTV estimate", "beacon"],
            "z [m]",
            "||v_c - v_c_hat|| [m/s]",
        ),
    ],
    ids=["target-2d", "navigation-3d"],
)
def test_plot_writes_the_chapter_figures(tmp_path, name, curves, zlabel, second):
    """Figs. 4.5-4.6 (target, planar) and 4.7-4.8 (navigation, 3-D): the paths of the truth
    and both filters, and each filter's error norms, on the 0.1 s grid over 20 s (201 points)."""
    out = tmp_path / name
    args = ["run", str(SCENARIOS / f"{name}.yaml"), "--out", str(out), "--plot"]
    with kept_figures() as kept:
        assert cli.main([*args, "--set", "horizon=20", "--set", "ranging.tail=10"]) == 0
    figs = {path.name: panels(fig) for path, fig in kept.items()}
    assert sorted(p.name for p in (out / "figures").iterdir()) == sorted(figs)
    assert sorted(figs) == ["errors.png", "trajectories.png"]
    (paths,) = figs["trajectories.png"]
    assert (paths.xlabel, paths.ylabel, paths.zlabel) == ("x [m]", "y [m]", zlabel)
    assert paths.legend == tuple(curves)
    assert paths.labelled == {c: 1 if c == "beacon" else 201 for c in curves}
    position, velocity = figs["errors.png"]
    assert (position.ylabel, velocity.ylabel) == ("||position error|| [m]", second)
    for panel in (position, velocity):
        assert panel.lines == (("EKF", 201), ("KF-LTV", 201))


def test_navigation_displacement_starts_at_zero(capsys):
    """lambda(t) = int_0^t u (4.65): a displacement not at 0 at t = 0 is refused."""
    path = SCENARIOS / "ranging_example2.yaml"
    shifted = "ranging.displacement.components=['1 + 50*sin(0.2*t)', '0', '0.3*t']"
    assert cli.main(["validate", str(path), "--set", shifted]) == 2
    err = capsys.readouterr().err
    assert "ranging.displacement: expected lambda(0) = 0, found [1.0, 0.0, 0.0]" in err


def test_navigation_needs_its_keys(capsys):
    path = SCENARIOS / "ranging_example2.yaml"
    assert cli.main(["validate", str(path), "--set", "ranging.beacon=null"]) == 2
    assert "ranging.beacon: missing; problem navigation needs it" in capsys.readouterr().err


def test_the_acceptance_tool_runs_on_one_seed(tmp_path):
    """tools/acceptance/ranging.py, run as the script it is (its folder on the path, as for
    every acceptance script): etcsim sweep of seed 0 of each example, and RT-11."""
    path = SCENARIOS.parent / "tools" / "acceptance" / "ranging.py"
    argv = [sys.executable, str(path), "--seeds", "1", "--workers", "1", "--out", str(tmp_path)]
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    out = done.stdout
    assert "ranging_example2 (1 seeds)" in out and "RT-11 batch least squares (20 seeds)" in out
    assert out.rstrip().endswith("all checks hold")


def test_a_tail_holding_only_the_sample_at_the_horizon_gives_finite_metrics(capsys):
    """T_s = 50 s over 150 s: the tail [149, 150] s holds the sample at 150 s and is accepted,
    with finite tail means and no warning; over 149 s the last sample is at 100 s, refused."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = run(
            scenario("ranging_example1", "horizon=150", "ranging.period=50", "ranging.tail=1")
        )
    metrics = result.summary["metrics"]
    assert all(np.isfinite(metrics[f"pos_err_tail_mean_{name}"]) for name in ("ekf", "kf_ltv"))
    argv = ["validate", str(SCENARIOS / "ranging_example1.yaml"), "--set", "horizon=149"]
    assert cli.main([*argv, "--set", "ranging.period=50", "--set", "ranging.tail=1"]) == 2
    err = capsys.readouterr().err
    assert "ranging.tail: expected a range sample in the last 1 s, found the last at t = 100" in err
