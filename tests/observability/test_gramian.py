"""Raw and normalised Gramians: the rank / lambda_min tables of spec 04 §10 (RT-4 to RT-8).

Unless stated otherwise: 2-D, t in [0, 100] s, Ts = 0.1 s, the §8.2 recipe; lambda is
lambda_min of the normalised Gramian and must agree with the spec's table to +-5 %.
"""

import numpy as np
import pytest

from etcsim.estimation import EXAMPLE1_TRACKER, Cycloid, ExpressionPath, Helix
from etcsim.observability import gramian, normalized_gramian_svd, quadrature_weights

CIRCLE = Cycloid(rx=50.0, ry=50.0, omega=0.1)
PURE_HELIX = Helix(rx=50.0, ry=50.0, rz=0.0, w1=0.1, w2=0.1, cz=0.5)
HORIZONTAL_CIRCLE = Helix(rx=50.0, ry=50.0, rz=0.0, w1=0.1, w2=0.1, offset=(0.0, 0.0, 5.0))


def helix(w2):
    """RT-6: [50 sin 0.1t + 0.2t, 50 cos 0.1t, 10 sin(w2 t) + 0.5t]."""
    return Helix(rx=50.0, ry=50.0, rz=10.0, w1=0.1, w2=w2, cx=0.2, cz=0.5)


def path(*components):
    """An `ExpressionPath` from component expressions in t."""
    return ExpressionPath(components=components)


def grid(tf, t0=0.0, ts=0.1):
    """Samples of [t0, tf] every ts seconds."""
    return np.linspace(t0, tf, round((tf - t0) / ts) + 1)


def check(model, trajectories, rank, cols, lam, *, tf=100.0, mode="single"):
    """The spectrum of `trajectories` sampled on [0, tf]: rank r/m and, if given, lambda +-5%."""
    t = grid(tf)
    result = normalized_gramian_svd(model, t, [p.position(t) for p in trajectories], mode=mode)
    assert (result.rank, result.n_cols) == (rank, cols)
    if lam is not None:
        assert result.lam_min == pytest.approx(lam, rel=0.05)
    return result


RT4 = [
    ("line [t,2t]", path("t", "2*t"), 2, 3, None),
    ("line [t+2,5t]", path("t + 2", "5*t"), 2, 3, None),
    ("[t,sin t]", path("t", "sin(t)"), 3, 3, 0.954),
    ("circle", CIRCLE, 3, 3, 0.948),
    ("3-D horizontal circle", HORIZONTAL_CIRCLE, 3, 4, None),
    ("3-D pure helix", PURE_HELIX, 4, 4, 0.780),
]


@pytest.mark.parametrize(
    ("trajectory", "rank", "cols", "lam"), [r[1:] for r in RT4], ids=[r[0] for r in RT4]
)
def test_rt4_fixed_target(trajectory, rank, cols, lam):
    """RT-4, case A: rank and lambda of the spec's table."""
    check("fixed", [trajectory], rank, cols, lam)


RT5 = [
    ("circle", CIRCLE, 7, None),
    ("[2t+1,-t]", path("2*t + 1", "-t"), 3, None),
    ("[t^2,3t^2]", path("t**2", "3*t**2"), 4, None),
    ("[3t+1,sin t]", path("3*t + 1", "sin(t)"), 5, None),
    ("[t^2/10,sin t]", path("t**2/10", "sin(t)"), 6, None),
]


@pytest.mark.parametrize(
    ("trajectory", "rank", "lam"), [r[1:] for r in RT5], ids=[r[0] for r in RT5]
)
def test_rt5_constant_velocity_ranks(trajectory, rank, lam):
    """RT-5, case B: ranks of the spec's table (lambda only for the circle, below)."""
    check("const_velocity", [trajectory], rank, 7, lam)


def test_rt5_circle_lambda():
    """RT-5: the circle R = 50, w = 0.1 is full rank with lambda ~ 4.0e-4."""
    assert not check("const_velocity", [CIRCLE], 7, 7, 4.0e-4).weak


@pytest.mark.parametrize(
    ("tf", "lam", "weak"),
    [(50.0, 5.1e-7, True), (100.0, 4.8e-4, False), (200.0, 8.2e-3, False), (400.0, 3.92e-3, False)],
    ids=["0-50", "0-100", "0-200", "0-400"],
)
def test_rt5_example1_windows(tf, lam, weak):
    """RT-5: Example-1 tracker, full rank on every window; [0, 50] is weak (lambda < 1e-6)."""
    assert check("const_velocity", [EXAMPLE1_TRACKER], 7, 7, lam, tf=tf).weak is weak


RT6 = [
    ("pure helix w=1", Helix(rx=5.0, ry=5.0, rz=0.0, w1=1.0, w2=1.0, cz=0.5), 20.0, 7, None),
    ("pure helix w=0.1", PURE_HELIX, 100.0, 7, None),
    ("helix w2=0.3", helix(0.3), 100.0, 9, 4.26e-4),
    ("helix w2=0.05", helix(0.05), 100.0, 9, 1.09e-7),
    ("helix w2=w1", helix(0.1), 100.0, 7, None),
]


@pytest.mark.parametrize(
    ("trajectory", "tf", "rank", "lam"), [r[1:] for r in RT6], ids=[r[0] for r in RT6]
)
def test_rt6_constant_velocity_3d(trajectory, tf, rank, lam):
    """RT-6, case B in 3-D: pure helices and w2 = w1 lose two ranks; w2 = 0.05 is weak."""
    result = check("const_velocity", [trajectory], rank, 9, lam, tf=tf)
    assert result.weak is (lam is not None and lam < 1e-6)


RT7 = [
    ("circle", CIRCLE, 100.0, 11, 11, 1.35e-10, True),
    ("Example-1 [0,400]", EXAMPLE1_TRACKER, 400.0, 11, 11, 1.82e-5, False),
    ("3-D helix w2=0.3", helix(0.3), 100.0, 14, 14, 4.9e-11, True),
    ("[t^2/10,sin t]", path("t**2/10", "sin(t)"), 100.0, 8, 11, None, False),
]


@pytest.mark.parametrize(
    ("trajectory", "tf", "rank", "cols", "lam", "weak"),
    [r[1:] for r in RT7],
    ids=[r[0] for r in RT7],
)
def test_rt7_constant_acceleration(trajectory, tf, rank, cols, lam, weak):
    """RT-7, case C: the circle and the 3-D helix are observable but weak."""
    assert check("const_accel", [trajectory], rank, cols, lam, tf=tf).weak is weak


PARKED = path("0*t", "0*t")
# RT-8's circle starts next to tracker 2: [50 cos 0.1t, 50 sin 0.1t]. The RT-4/5 circle
# [50 sin, 50 cos] gives lambda 0.0849 (B) and 1.44e-3 (C) here: in difference mode the phase
# relative to tracker 2 matters (see the report of this test's author).
CIRCLE_FROM_50_0 = path("50*cos(0.1*t)", "50*sin(0.1*t)")
RT8 = [
    ("line through 2, A", "fixed", [path("10 + 2*t", "5 + t"), PARKED], 1, 2, None, "difference"),
    ("line off 2, A", "fixed", [path("10 + 2*t", "8 + t"), PARKED], 2, 2, 2.3e-4, "difference"),
    (
        "line off 2, B",
        "const_velocity",
        [path("10 + 2*t", "8 + t"), PARKED],
        3,
        4,
        None,
        "difference",
    ),
    (
        "circle + (100,0), B",
        "const_velocity",
        [CIRCLE_FROM_50_0, path("100 + 0*t", "0*t")],
        4,
        4,
        0.053,
        "difference",
    ),
    (
        "circle + (100,0), C",
        "const_accel",
        [CIRCLE_FROM_50_0, path("100 + 0*t", "0*t")],
        6,
        6,
        8.3e-4,
        "difference",
    ),
    (
        "rigid, A",
        "fixed",
        [CIRCLE, Cycloid(rx=50.0, ry=50.0, omega=0.1, offset=(20.0, 0.0))],
        1,
        2,
        None,
        "difference",
    ),
    (
        "rigid, A, stacked",
        "fixed",
        [CIRCLE, Cycloid(rx=50.0, ry=50.0, omega=0.1, offset=(20.0, 0.0))],
        3,
        3,
        None,
        "stacked",
    ),
]


@pytest.mark.parametrize(
    ("model", "trajectories", "rank", "cols", "lam", "mode"),
    [r[1:] for r in RT8],
    ids=[r[0] for r in RT8],
)
def test_rt8_two_trackers(model, trajectories, rank, cols, lam, mode):
    """RT-8: difference mode (no constant column, no centring) and the stacked full-information
    test, which recovers the rigid formation the difference test rejects."""
    check(model, trajectories, rank, cols, lam, mode=mode)


def test_lambda_is_stable_in_the_sample_period():
    """Spec 04 §10: the reference lambdas move < 1 % for Ts in [0.02, 0.5] s (Example 1, B)."""
    lams = []
    for ts in (0.02, 0.1, 0.5):
        t = grid(100.0, ts=ts)
        lams.append(
            normalized_gramian_svd("const_velocity", t, [EXAMPLE1_TRACKER.position(t)]).lam_min
        )
    assert max(lams) / min(lams) < 1.01


def test_a_coordinate_that_centring_zeroes_is_a_zero_column():
    """§8.2 step 4: the constant z = 5 of a horizontal circle centres to rounding noise; it
    counts as a zero column (lambda_min = 0, cond = inf) rather than one of unit length."""
    t = grid(100.0)
    result = normalized_gramian_svd("fixed", t, [HORIZONTAL_CIRCLE.position(t)])
    assert result.lam_min == 0.0 and result.cond == np.inf and result.logdet == -np.inf


def test_raw_gramian_is_the_trapezoid_quadrature():
    """W = int F^T F dt in SI units: for F = [1, t] on [0, T] the trapezoid rule gives T,
    T^2/2 exactly and T^3/3 + T h^2/6 (its known error for t^2)."""
    T, h = 20.0, 0.5
    t = grid(T, ts=h)
    W = gramian(t, np.column_stack([np.ones_like(t), t]))
    np.testing.assert_allclose(W, [[T, T**2 / 2], [T**2 / 2, T**3 / 3 + T * h**2 / 6]], rtol=1e-13)
    assert quadrature_weights(t).sum() == pytest.approx(T, rel=1e-15)
    np.testing.assert_allclose(
        gramian(t, np.ones((t.size, 1)), weights=np.full(t.size, 2.0)), [[2.0 * t.size]]
    )


def test_few_samples_warn():
    """§8.1: fewer than 10 samples per regressor column warns."""
    t = grid(10.0, ts=0.5)  # 21 samples, 7 columns
    with pytest.warns(UserWarning, match="fewer than 10 per column"):
        normalized_gramian_svd("const_velocity", t, [CIRCLE.position(t)])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"mode": "difference"}, "'difference' takes two paths"),
        ({"mode": "both"}, "`mode` must be"),
        ({"model": "nav_current", "mode": "stacked"}, "takes `mode` 'single'"),
    ],
    ids=["difference-one-path", "mode", "nav-stacked"],
)
def test_bad_modes_are_refused(kwargs, message):
    """A mode that does not fit the paths or the model is a ValueError naming `mode`."""
    t = grid(100.0)
    paths = [CIRCLE.position(t)] * (2 if kwargs.get("mode") == "stacked" else 1)
    model = kwargs.pop("model", "fixed")
    with pytest.raises(ValueError, match=message):
        normalized_gramian_svd(model, t, paths, **kwargs)


def test_gramian_weights_name_the_argument():
    """An unknown quadrature name is a ValueError naming `weights`."""
    with pytest.raises(ValueError, match="`weights` must be 'trapezoid'"):
        gramian(grid(1.0), np.ones((11, 1)), weights="simpson")
