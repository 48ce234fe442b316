"""`observability_report` (spec 04 §8.5-§8.6): the §4.6 catalogue with verdicts and theorem ids,
RT-8 verdicts, RT-9 navigation (with the Batista equivalence of §6.3), RT-15 invariances, the
input conventions and the errors."""

import json

import numpy as np
import pytest

from etcsim.estimation import (
    EXAMPLE1_TRACKER,
    EXAMPLE2_LAMBDA,
    Cycloid,
    ExpressionPath,
    Helix,
)
from etcsim.observability import (
    column_normalize,
    model_degree,
    model_ranges,
    observability_report,
    quadrature_weights,
    regressor_nav,
)

CIRCLE = Cycloid(rx=50.0, ry=50.0, omega=0.1)
OBS, UNOBS, GAP = "observable", "unobservable", "inconclusive"
MIRROR = "mirror (§4.5)"


def path(*components):
    """An `ExpressionPath` from component expressions in t."""
    return ExpressionPath(components=components)


# §4.6: tracker path, window end, and (verdict, theorem) for A, B and C.
CATALOGUE = [
    (
        "2-D line, varying speed",
        path("3 + t + 10*sin(0.05*t)", "2*(t + 10*sin(0.05*t))"),
        100.0,
        [(UNOBS, "Thm 4.1"), (UNOBS, MIRROR), (UNOBS, MIRROR)],
    ),
    (
        "2-D [t,sin t]",
        path("t", "sin(t)"),
        100.0,
        [(OBS, "Thm 4.1"), (UNOBS, MIRROR), (UNOBS, MIRROR)],
    ),
    ("2-D circle", CIRCLE, 100.0, [(OBS, "Thm 4.1"), (OBS, "Thm 4.2"), (OBS, "Thm 4.4")]),
    (
        "2-D Example-1 [0,400]",
        EXAMPLE1_TRACKER,
        400.0,
        [(OBS, "Thm 4.1"), (OBS, "Thm 4.2"), (OBS, "Thm 4.4")],
    ),
    (
        "2-D [t^2/10,sin t]",
        path("t**2/10", "sin(t)"),
        100.0,
        [(OBS, "Thm 4.1"), (GAP, "Thm 4.2"), (UNOBS, MIRROR)],
    ),
    (
        "3-D horizontal circle",
        Helix(rx=50.0, ry=50.0, rz=0.0, w1=0.1, w2=0.1, offset=(0.0, 0.0, 5.0)),
        100.0,
        [(UNOBS, "Thm 4.1"), (UNOBS, MIRROR), (UNOBS, MIRROR)],
    ),
    (
        "3-D pure helix",
        Helix(rx=50.0, ry=50.0, rz=0.0, w1=0.1, w2=0.1, cz=0.5),
        100.0,
        [(OBS, "Thm 4.1"), (UNOBS, MIRROR), (UNOBS, MIRROR)],
    ),
    (
        "3-D helix w2=0.3",
        Helix(rx=50.0, ry=50.0, rz=10.0, w1=0.1, w2=0.3, cx=0.2, cz=0.5),
        100.0,
        [(OBS, "Thm 4.1"), (OBS, "Thm 4.2"), (OBS, "Thm 4.4")],
    ),
]
CASES = [
    pytest.param(traj, tf, model, *expected, id=f"{name}-{model}")
    for name, traj, tf, verdicts in CATALOGUE
    for model, expected in zip(["fixed", "const_velocity", "const_accel"], verdicts, strict=True)
]


@pytest.mark.parametrize(("trajectory", "tf", "model", "verdict", "theorem"), CASES)
def test_catalogue_of_section_4_6(rng, trajectory, tf, model, verdict, theorem):
    """§4.6: each path and model gets the catalogue's verdict and theorem id; an unobservable
    verdict comes with a twin whose ranges equal the truth's (1e-9 relative)."""
    report = observability_report(None, trajectory, model, window=(0.0, tf))
    assert (report.verdict, report.theorem) == (verdict, theorem)
    assert report.mode == "single" and report.n_trackers == 1
    if verdict != UNOBS:
        assert report.twin is None
        return
    t = np.linspace(0.0, tf, 2001)
    p = trajectory.position(t)
    scales = [30.0, 1.0, 0.01][: model_degree(model) + 1]  # position, velocity, acceleration
    x0 = np.concatenate([rng.normal(0, s, report.dim) for s in scales])
    r, r_twin = model_ranges(model, t, p, x0), model_ranges(model, t, p, report.twin(x0))
    assert np.max(np.abs(r - r_twin)) <= 1e-9 * r.max()


def test_known_velocity_reduces_to_case_a_in_the_target_frame():
    """§4.2: p = (t + 10 sin 0.1t, 0.5t) is not a line (A observable), but p - delta v with
    v = (1, 0.5) is the x axis, so K is unobservable: q0 = (3, 4) and (3, -4) agree."""
    tracker = path("t + 10*sin(0.1*t)", "0.5*t")
    assert observability_report(None, tracker, "fixed", window=(0, 100)).verdict == OBS
    v = np.array([1.0, 0.5])
    report = observability_report(None, tracker, "known_velocity", v_known=v, window=(0, 100))
    assert (report.verdict, report.theorem, report.rank) == (UNOBS, "Thm 4.1 (§4.2)", 2)
    q0 = np.array([3.0, 4.0])
    np.testing.assert_allclose(report.twin(q0), [3.0, -4.0], atol=1e-9)
    t = np.linspace(0, 100, 2001)
    p = tracker.position(t)
    r = model_ranges("known_velocity", t, p, q0, v_known=v)
    r_twin = model_ranges("known_velocity", t, p, report.twin(q0), v_known=v)
    assert np.max(np.abs(r - r_twin)) <= 1e-9 * r.max()
    circling = observability_report(None, CIRCLE, "known_velocity", v_known=v, window=(0, 100))
    assert circling.verdict == OBS


def test_twin_search_settles_an_inconclusive_case():
    """§8.4 with §4.5's exact characterisation: p = [t^2/10 - t sin t, sin t] has the kernel
    relation p_x + delta p_y = delta^2 / 10 with (a, b) = (e_x, e_y) independent, so states on
    a two-parameter family have twins though no mirror exists; the search finds the twin
    (-1, 3, -3, -0.9) of (1, 3, -3, 1.1), and the verdict becomes unobservable. The RT-5 gap
    example stays inconclusive."""
    t = np.linspace(0.0, 20.0, 201)
    p = path("t**2/10 - t*sin(t)", "sin(t)").position(t)
    plain = observability_report(t, p, "const_velocity")
    assert (plain.verdict, plain.twin) == (GAP, None)
    x_true = np.array([1.0, 3.0, -3.0, 1.1])
    report = observability_report(t, p, "const_velocity", twin_search=True, x_true=x_true)
    assert (report.verdict, report.theorem) == (UNOBS, "twin search (§8.4)")
    np.testing.assert_allclose(report.twin(x_true), [-1.0, 3.0, -3.0, -0.9], atol=1e-6)
    gap = path("t**2/10", "sin(t)").position(t)
    kept = observability_report(t, gap, "const_velocity", twin_search=True, x_true=x_true)
    assert (kept.verdict, kept.twin) == (GAP, None)


PARKED = path("0*t", "0*t")
RIGID = [CIRCLE, Cycloid(rx=50.0, ry=50.0, omega=0.1, offset=(20.0, 0.0))]
RT8 = [
    (
        "line through 2",
        "fixed",
        [path("10 + 2*t", "5 + t"), PARKED],
        "difference",
        "unobservable_from_difference",
        "Thm 4.6",
    ),
    ("line off 2, A", "fixed", [path("10 + 2*t", "8 + t"), PARKED], "difference", OBS, "Thm 4.6"),
    (
        "line off 2, B",
        "const_velocity",
        [path("10 + 2*t", "8 + t"), PARKED],
        "difference",
        "unobservable_from_difference",
        "Thm 4.7",
    ),
    (
        "circle + (100,0), C",
        "const_accel",
        [CIRCLE, path("100 + 0*t", "0*t")],
        "difference",
        OBS,
        "Thm 4.8",
    ),
    ("rigid", "fixed", RIGID, "difference", "unobservable_from_difference", "Thm 4.6"),
    ("rigid, stacked", "fixed", RIGID, None, OBS, "Thm 4.1"),
    (
        "line through 2, stacked",
        "fixed",
        [path("10 + 2*t", "5 + t"), PARKED],
        None,
        UNOBS,
        "Thm 4.1",
    ),
]


@pytest.mark.parametrize(
    ("model", "trackers", "mode", "verdict", "theorem"),
    [r[1:] for r in RT8],
    ids=[r[0] for r in RT8],
)
def test_rt8_two_tracker_verdicts(model, trackers, mode, verdict, theorem):
    """RT-8, §5: the difference test is iff for the difference signal only; several trackers
    default to the stacked full-information test."""
    report = observability_report(None, trackers, model, mode=mode, window=(0.0, 100.0))
    assert (report.verdict, report.theorem) == (verdict, theorem)
    assert report.mode == (mode or "stacked") and report.n_trackers == 2


@pytest.mark.parametrize(
    ("tf", "lam", "weak"), [(300.0, 3.0e-5, False), (60.0, 6.6e-4, False), (10.0, 1.0e-11, True)]
)
def test_rt9_example2_navigation(tf, lam, weak):
    """RT-9: Example 2's lambda (a trajectory, integrated exactly) is full rank 9/9 on every
    window, with the §9.2 lambdas (+-5 %); [0, 10] is weak."""
    report = observability_report(None, None, "nav_current", u=EXAMPLE2_LAMBDA, window=(0, tf))
    assert (report.verdict, report.theorem, report.rank, report.n_cols) == (OBS, "Thm 4.9", 9, 9)
    assert report.lam_min == pytest.approx(lam, rel=0.05)
    assert report.weak is weak


def example2_velocity(t, uz=None):
    """Example 2's u(t) = [10 cos 0.2t, -10 sin 0.2t, 2 sin t - 0.3], or with u_z constant."""
    z = 2 * np.sin(t) - 0.3 if uz is None else np.full_like(t, uz)
    return np.column_stack([10 * np.cos(0.2 * t), -10 * np.sin(0.2 * t), z])


def test_rt9_sampled_velocity_is_integrated_by_the_trapezoid_rule():
    """RT-9: u sampled every 0.1 s (array) or given as a callable u(t) is integrated to lambda;
    lambda_min agrees with the exact lambda's to 0.5 % (the trapezoid error is O(h^2))."""
    t = np.linspace(0.0, 300.0, 3001)
    exact = observability_report(t, None, "nav_current", u=EXAMPLE2_LAMBDA)
    sampled = observability_report(t, None, "nav_current", u=example2_velocity(t))
    called = observability_report(t, None, "nav_current", u=example2_velocity)
    assert sampled.rank == called.rank == 9
    assert sampled.lam_min == pytest.approx(exact.lam_min, rel=5e-3)
    assert called.lam_min == sampled.lam_min
    assert sampled.lam_min == pytest.approx(3.0e-5, rel=0.05)


def test_rt9_constant_vertical_velocity_is_unobservable():
    """RT-9: with u_z = -0.3, rank 7/9 on [0, 300], mirror e = +-e_z, twin p0' = (0, 0, -100),
    v_c' = (0.2, 0.3, 0.7) with noise-free ranges equal to 1e-9 relative."""
    t = np.linspace(0.0, 300.0, 3001)
    report = observability_report(t, None, "nav_current", u=example2_velocity(t, uz=-0.3))
    assert (report.verdict, report.theorem, report.rank) == (UNOBS, "mirror (§6.3)", 7)
    assert abs(abs(report.mirror_e[2]) - 1.0) < 1e-9
    beacon = np.array([0.0, 0.0, -50.0])
    x0 = np.array([0.0, 0.0, 50.0, 0.2, 0.3, -0.1])  # (rho0 = p0 - s, v_c)
    twin = report.twin(x0)
    np.testing.assert_allclose(twin[:3] + beacon, [0.0, 0.0, -100.0], atol=1e-9)
    np.testing.assert_allclose(twin[3:], [0.2, 0.3, 0.7], atol=1e-9)
    lam = path("50*sin(0.2*t)", "50*(cos(0.2*t) - 1)", "-0.3*t").position(t)
    r = model_ranges("nav_current", t, lam, x0)
    assert np.max(np.abs(r - model_ranges("nav_current", t, lam, twin))) <= 1e-9 * r.max()


def batista_rank(t, lam):
    """Numerical rank of Batista et al.'s H = [delta, delta^2, lambda^T, delta lambda^T], built
    here independently: sqrt-trapezoid rows, tau = delta / T, lambda / L, unit columns."""
    tau = (t - t[0]) / (t[-1] - t[0])
    lam = lam / np.max(np.ptp(lam, axis=0))
    H = np.column_stack([tau, tau**2, lam, tau[:, None] * lam])
    w = np.sqrt(quadrature_weights(t))[:, None]
    sigma = np.linalg.svd(column_normalize(w * H)[0], compute_uv=False)
    return int(np.sum(sigma > 1e-10 * sigma[0]))


def f_n_rank(t, lam):
    """Numerical rank of F_N (4.68) without centring, the same normalisation as `batista_rank`."""
    tau = (t - t[0]) / (t[-1] - t[0])
    F = regressor_nav(tau, lam / np.max(np.ptp(lam, axis=0)))
    w = np.sqrt(quadrature_weights(t))[:, None]
    sigma = np.linalg.svd(column_normalize(w * F)[0], compute_uv=False)
    return int(np.sum(sigma > 1e-10 * sigma[0]))


@pytest.mark.parametrize(("tf", "uz"), [(300.0, None), (60.0, None), (300.0, -0.3)])
def test_rt9_batista_equivalence(tf, uz):
    """§6.3: LI of F_N iff LI of Batista's H, exactly: the columns of H vanish at t0, so the
    constant column never lies in their span and rank F_N = 1 + rank H (the report's rank too)."""
    t = np.linspace(0.0, tf, round(tf / 0.1) + 1)
    if uz is None:
        lam = EXAMPLE2_LAMBDA.position(t)
    else:
        lam = path("50*sin(0.2*t)", "50*(cos(0.2*t) - 1)", f"{uz}*t").position(t)
    rank_h = batista_rank(t, lam)
    assert f_n_rank(t, lam) == 1 + rank_h
    u = (
        EXAMPLE2_LAMBDA
        if uz is None
        else ExpressionPath(components=("50*sin(0.2*t)", "50*(cos(0.2*t) - 1)", f"{uz}*t"))
    )
    assert observability_report(t, None, "nav_current", u=u).rank == 1 + rank_h
    assert (rank_h == 8) is (uz is None)


def test_known_current_navigation():
    """§6.3: with v_c known, Example 2 is observable iff lambda + delta v_c leaves every plane."""
    report = observability_report(
        None,
        None,
        "nav_known_current",
        u=EXAMPLE2_LAMBDA,
        v_known=[0.2, 0.3, -0.1],
        window=(0, 300),
    )
    assert (report.verdict, report.theorem, report.n_cols) == (OBS, "Thm 4.9 (§6.3)", 4)


def rotation(angle):
    """A 2-D rotation matrix."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def test_rt15_translation_leaves_rank_and_lambda_unchanged():
    """RT-15: translating the scene by a constant leaves rank and lambda unchanged to 1e-9
    (single and stacked modes)."""
    t = np.linspace(0.0, 100.0, 1001)
    p = EXAMPLE1_TRACKER.position(t)
    shift = np.array([1000.0, -2000.0])
    for model in ("fixed", "const_velocity", "const_accel"):
        base = observability_report(t, p, model)
        moved = observability_report(t, p + shift, model)
        assert moved.rank == base.rank
        assert moved.lam_min == pytest.approx(base.lam_min, rel=1e-9)
    pair = [CIRCLE.position(t), np.tile([100.0, 0.0], (t.size, 1))]
    base = observability_report(t, pair, "const_velocity")
    moved = observability_report(t, [x + shift for x in pair], "const_velocity")
    assert (moved.mode, moved.rank) == ("stacked", base.rank)
    assert moved.lam_min == pytest.approx(base.lam_min, rel=1e-9)


@pytest.mark.parametrize(
    ("trajectory", "model", "rank"),
    [
        (EXAMPLE1_TRACKER, "const_velocity", 7),
        (path("t", "2*t"), "fixed", 2),
        (path("3*t + 1", "sin(t)"), "const_velocity", 5),
        (path("t**2/10", "sin(t)"), "const_accel", 8),
    ],
    ids=["example1-B", "line-A", "[3t+1,sin t]-B", "[t^2/10,sin t]-C"],
)
def test_rt15_rotation_leaves_the_rank_unchanged(trajectory, model, rank):
    """RT-15: rotating the coordinates leaves the rank unchanged."""
    t = np.linspace(0.0, 100.0, 1001)
    p = trajectory.position(t)
    for angle in (0.0, 0.3, 2.0):
        assert observability_report(t, p @ rotation(angle).T, model).rank == rank


def test_rt15_units_leave_rank_and_lambda_unchanged():
    """RT-15: time in minutes and lengths in km leave rank and lambda unchanged to 1e-9."""
    t = np.linspace(0.0, 400.0, 2001)
    p = EXAMPLE1_TRACKER.position(t)
    for model in ("const_velocity", "const_accel"):
        base = observability_report(t, p, model)
        scaled = observability_report(t / 60.0, p / 1000.0, model)
        assert scaled.rank == base.rank
        assert scaled.lam_min == pytest.approx(base.lam_min, rel=1e-9)


def test_inputs_as_arrays_trajectories_and_callables_agree():
    """A trajectory on `window`, its samples at `t` and a callable give the same report; a window
    restricts given samples."""
    t = np.linspace(0.0, 400.0, 2001)
    by_trajectory = observability_report(None, EXAMPLE1_TRACKER, "const_velocity", window=(0, 400))
    by_samples = observability_report(t, EXAMPLE1_TRACKER.position(t), "const_velocity")
    by_callable = observability_report(t, EXAMPLE1_TRACKER.position, "const_velocity")
    for report in (by_samples, by_callable):
        assert report.rank == by_trajectory.rank
        assert report.lam_min == pytest.approx(by_trajectory.lam_min, rel=1e-12)
    windowed = observability_report(
        t, EXAMPLE1_TRACKER.position(t), "const_velocity", window=(0, 100)
    )
    assert windowed.lam_min == pytest.approx(4.8e-4, rel=0.05)


def test_report_dict_and_summary():
    """to_dict is strict JSON (non-finite values become None) with rank, cols, lam_min, cond,
    verdict and theorem; summary lists them and the mirror test."""
    report = observability_report(None, EXAMPLE1_TRACKER, "const_velocity", window=(0, 400))
    data = json.loads(json.dumps(report.to_dict(), allow_nan=False))
    assert {k: data[k] for k in ("rank", "cols", "verdict", "theorem")} == {
        "rank": 7,
        "cols": 7,
        "verdict": OBS,
        "theorem": "Thm 4.2",
    }
    assert data["lam_min"] == pytest.approx(3.92e-3, rel=0.05)
    # W_hat = M_hat^T M_hat has unit columns, so its 7 eigenvalues sum to 7: the condition
    # number lambda_max / lambda_min lies in [1 / lambda_min, 7 / lambda_min].
    lam = report.singular_values**2
    assert lam.sum() == pytest.approx(7.0, rel=1e-12)
    assert data["cond"] == pytest.approx(lam.max() / data["lam_min"], rel=1e-12)
    assert 1.0 / data["lam_min"] <= data["cond"] <= 7.0 / data["lam_min"]
    text = report.summary()
    for needle in (
        "rank 7/7",
        "lambda_min 3.9",
        "condition",
        "verdict observable (Thm 4.2)",
        "mirror test mu",
    ):
        assert needle in text
    planar = Helix(rx=50.0, ry=50.0, rz=0.0, w1=0.1, w2=0.1, offset=(0.0, 0.0, 5.0))
    data = observability_report(None, planar, "fixed", window=(0, 100)).to_dict()
    assert data["cond"] is None and data["logdet"] is None and data["has_twin"]
    json.dumps(data, allow_nan=False)


T = np.linspace(0.0, 10.0, 101)
P = CIRCLE.position(T)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"target_model": "orbit"}, "`model` must be one of"),
        ({"target_model": "nav_current"}, "`tracker_traj` must be None"),
        ({"tracker_traj": None, "target_model": "nav_current"}, "`u` is required"),
        ({"u": P}, "`u` is for the navigation models only"),
        ({"tracker_traj": None}, "`tracker_traj` is required"),
        ({"t": None}, "`window` is required"),
        ({"t": None, "window": (0, 10)}, "sampled `tracker_traj` needs the sample times `t`"),
        ({"window": (5, 5)}, "`window` must have tf > t0"),
        ({"window": (20, 30)}, "fewer than 2 samples of `t` lie in `window`"),
        ({"twin_search": True}, "`twin_search` needs `x_true`"),
        ({"tracker_traj": [P, np.zeros((T.size, 3))]}, "differ in dimension"),
        ({"target_model": "known_velocity"}, "`v_known` is required"),
        ({"mode": "difference"}, "'difference' takes two paths"),
        ({"tracker_traj": P[:-1]}, r"`tracker_traj` must have shape \(101, n\)"),
    ],
    ids=[
        "model",
        "nav-with-tracker",
        "nav-without-u",
        "u-for-target",
        "no-tracker",
        "no-window",
        "samples-without-t",
        "empty-window",
        "window-outside-t",
        "twin-search-without-x_true",
        "dimensions",
        "v_known",
        "difference-one-tracker",
        "path-shape",
    ],
)
def test_bad_input_is_a_value_error_naming_the_argument(kwargs, message):
    """Bad arguments raise ValueError with the argument's name in the message."""
    call = {"t": T, "tracker_traj": P, "target_model": "const_velocity", **kwargs}
    with pytest.raises(ValueError, match=message):
        observability_report(
            call.pop("t"), call.pop("tracker_traj"), call.pop("target_model"), **call
        )
