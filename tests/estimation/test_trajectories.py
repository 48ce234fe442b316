"""Trajectories: closed forms, velocities, the spec's example paths and their YAML form."""

import numpy as np
import pytest

from etcsim.errors import ScenarioError
from etcsim.estimation.ranges import slant_range
from etcsim.estimation.trajectories import (
    EXAMPLE1_TARGET,
    EXAMPLE1_TRACKER,
    EXAMPLE2_BEACON,
    EXAMPLE2_LAMBDA,
    EXAMPLE2_VEHICLE,
    Cycloid,
    ExpressionPath,
    Helix,
    Trajectory,
    TrajectorySpec,
    Unicycle,
)
from etcsim.scenario.typed import build

FAMILIES = {
    "circle": Cycloid(rx=50.0, ry=50.0, omega=0.1),
    "trochoid": Cycloid(rx=10.0, ry=10.0, omega=1.0, cx=15.0, cy=-2.0, offset=(3.0, 4.0)),
    "helix": Helix(rx=50, ry=50, rz=10, w1=0.1, w2=0.3, cx=0.2, cz=0.5, offset=(1.0, 2.0, 3.0)),
    "pure-helix": Helix(rx=5.0, ry=5.0, rz=0.0, w1=1.0, w2=0.0, cz=0.5),
    "unicycle": Unicycle(start=(-50.0, 0.0), speed=1.0, heading=0.3, turn_rate=0.02),
    "line": Unicycle(start=(1.0, 2.0), speed=2.0, heading=-1.0, turn_rate=0.0),
    "expression": ExpressionPath(
        components=(
            "t**2/sqrt(1 + t) - abs(sin(t))*exp(-t/10)",
            "arctan(2*t)*log(1 + t) + (1 + t)**(0.5*t) / 100",
            "-tanh(t - 3)/(2 + tan(t/10)) + pi + cos(t)**2",
        )
    ),
    "example1-tracker": EXAMPLE1_TRACKER,
    "example2-vehicle": EXAMPLE2_VEHICLE,
}


def five_point(traj, t, h=1e-3):
    """Fourth-order central difference of the position (error about h^4 p^(5) + eps p / h)."""
    p = traj.position
    return (p(t - 2 * h) - 8 * p(t - h) + 8 * p(t + h) - p(t + 2 * h)) / (12 * h)


@pytest.mark.parametrize("traj", FAMILIES.values(), ids=FAMILIES.keys())
def test_velocity_is_the_derivative_of_position(traj):
    """velocity(t) equals the five-point derivative of position(t) to 1e-7 (relative to 1 m/s)."""
    t = np.linspace(0.5, 20.0, 40) + 0.0123
    np.testing.assert_allclose(traj.velocity(t), five_point(traj, t), rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("traj", FAMILIES.values(), ids=FAMILIES.keys())
def test_scalar_and_array_times_give_points_and_rows(traj):
    """A scalar t gives shape (n,), an array (N,) gives (N, n) with the same values."""
    assert isinstance(traj, Trajectory)
    t = np.array([0.25, 1.5, 7.0])
    rows = traj.position(t)
    assert traj.position(1.5).shape == (traj.dim,) and rows.shape == (3, traj.dim)
    np.testing.assert_array_equal(rows[1], traj.position(1.5))
    assert traj.velocity(t).shape == (3, traj.dim)


def test_unicycle_has_constant_speed_and_turns_on_a_circle():
    """|p'| = V; the path lies on the circle of radius V/|r| about its centre (1e-9); r -> 0 is
    the straight line (r = 1e-12 against r = 0 to 1e-9 m)."""
    u = Unicycle(start=(3.0, -2.0), speed=2.0, heading=0.5, turn_rate=0.1)
    t = np.linspace(0, 100, 201)
    np.testing.assert_allclose(np.linalg.norm(u.velocity(t), axis=1), 2.0, rtol=1e-14)
    centre = np.array([3.0, -2.0]) + 20.0 * np.array([-np.sin(0.5), np.cos(0.5)])
    np.testing.assert_allclose(np.linalg.norm(u.position(t) - centre, axis=1), 20.0, rtol=1e-12)
    line = Unicycle(start=(0.0, 0.0), speed=1.0, heading=0.7, turn_rate=0.0)
    near = Unicycle(start=(0.0, 0.0), speed=1.0, heading=0.7, turn_rate=1e-12)
    np.testing.assert_allclose(
        line.position(t), np.outer(t, [np.cos(0.7), np.sin(0.7)]), atol=1e-12
    )
    np.testing.assert_allclose(near.position(t), line.position(t), atol=1e-9)


def test_helix_is_the_spec_formula():
    """Spec 04 RT-6 helix [50 sin 0.1t + 0.2t, 50 cos 0.1t, 10 sin 0.3t + 0.5t], exact."""
    h = Helix(rx=50, ry=50, rz=10, w1=0.1, w2=0.3, cx=0.2, cz=0.5)
    t = np.linspace(0, 100, 11)
    expected = np.column_stack(
        [50 * np.sin(0.1 * t) + 0.2 * t, 50 * np.cos(0.1 * t), 10 * np.sin(0.3 * t) + 0.5 * t]
    )
    np.testing.assert_allclose(h.position(t), expected, rtol=1e-15, atol=1e-13)


def test_example1_paths_are_table_4_1():
    """Spec 04 §9.1: p = [50 sin 0.1t + 0.4t + 100, -50 cos 0.1t], q = [20 sin(0.01t + pi), 0.3t],
    v = [0.2 cos(0.01t + pi), 0.3] (1e-12); p(0) = (100, -50); tracker speed 4.6-5.4 m/s and
    x in [69, 307] m on [0, 400] s; ranges 78-319 m; the target ends near (15.1, 120)."""
    t = np.linspace(0, 400, 40001)
    p, q = EXAMPLE1_TRACKER.position(t), EXAMPLE1_TARGET.position(t)
    np.testing.assert_allclose(
        p,
        np.column_stack([50 * np.sin(0.1 * t) + 0.4 * t + 100, -50 * np.cos(0.1 * t)]),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        q, np.column_stack([20 * np.sin(0.01 * t + np.pi), 0.3 * t]), atol=1e-12
    )
    np.testing.assert_allclose(
        EXAMPLE1_TARGET.velocity(t),
        np.column_stack([0.2 * np.cos(0.01 * t + np.pi), np.full_like(t, 0.3)]),
        atol=1e-15,
    )
    np.testing.assert_array_equal(p[0], [100.0, -50.0])
    speed = np.linalg.norm(EXAMPLE1_TRACKER.velocity(t), axis=1)
    assert speed.min() == pytest.approx(4.6, abs=1e-6) and speed.max() == pytest.approx(5.4)
    assert round(p[:, 0].min()) == 69 and round(p[:, 0].max()) == 307
    r = slant_range(p, q)
    assert round(r.min()) == 78 and round(r.max()) == 319
    np.testing.assert_allclose(q[-1], [15.1, 120.0], atol=0.05)


def test_example1_prior_errors_are_rt12():
    """Spec 04 RT-12: the prior q = (-30, -60), v = 0 is 67.08 m and 0.361 m/s from the truth."""
    q0, v0 = EXAMPLE1_TARGET.position(0.0), EXAMPLE1_TARGET.velocity(0.0)
    assert np.linalg.norm(np.array([-30.0, -60.0]) - q0) == pytest.approx(67.08, abs=5e-3)
    assert np.linalg.norm(-v0) == pytest.approx(0.361, abs=5e-4)


def test_example2_paths_are_table_4_2():
    """Spec 04 §9.2: lambda' = u = [10 cos 0.2t, -10 sin 0.2t, 2 sin t - 0.3] and p = lambda +
    t v_c (1e-12); ranges to the beacon 21.7-134.8 m with the minimum near t = 150 s;
    p(300) = (44.8, -7.6, -118.0) to the spec's digits."""
    t = np.linspace(0, 300, 30001)
    u = np.column_stack([10 * np.cos(0.2 * t), -10 * np.sin(0.2 * t), 2 * np.sin(t) - 0.3])
    np.testing.assert_allclose(EXAMPLE2_LAMBDA.velocity(t), u, atol=1e-12)
    vc = np.array([0.2, 0.3, -0.1])
    p = EXAMPLE2_VEHICLE.position(t)
    np.testing.assert_allclose(p, EXAMPLE2_LAMBDA.position(t) + np.outer(t, vc), atol=1e-12)
    np.testing.assert_allclose(EXAMPLE2_VEHICLE.velocity(t), u + vc, atol=1e-12)
    np.testing.assert_array_equal(EXAMPLE2_BEACON.velocity(t), np.zeros((t.size, 3)))
    r = slant_range(p, EXAMPLE2_BEACON.position(t))
    assert r.min() == pytest.approx(21.7, abs=0.05) and r.max() == pytest.approx(134.8, abs=0.05)
    assert t[np.argmin(r)] == pytest.approx(150.0, abs=1.0)
    np.testing.assert_allclose(p[-1], [44.8, -7.6, -118.0], atol=0.05)


def test_given_derivatives_are_used_as_the_velocity():
    path = ExpressionPath(components=("t", "0"), derivatives=("2", "3"))
    np.testing.assert_array_equal(path.velocity(np.array([0.0, 1.0])), [[2.0, 3.0], [2.0, 3.0]])


def test_trajectories_build_from_yaml_by_kind():
    """``{kind: ...}`` selects the family; the built value equals the constructed one."""
    data = {"kind": "cycloid", "rx": 50, "ry": -50, "omega": 0.1, "cx": 0.4, "offset": [100, 0]}
    assert build(TrajectorySpec, data, "s.yaml", "ranging.tracker") == EXAMPLE1_TRACKER
    built = build(TrajectorySpec, {"kind": "expression", "components": ["0", "0", "-50"]}, "s")
    assert built == EXAMPLE2_BEACON


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            {"kind": "expression", "components": ["t", "sin(t"]},
            r"error: s.yaml: ranging.target.components.1: expected an arithmetic expression",
        ),
        (
            {"kind": "expression", "components": ["t", "x"]},
            r"ranging.target.components.1: unknown name 'x'",
        ),
        (
            {"kind": "expression", "components": ["t", "t"], "derivatives": ["1"]},
            r"ranging.target.derivatives: expected 2 expressions, found 1",
        ),
        ({"kind": "expression", "components": ["t"]}, r"components: expected 2 or 3 expressions"),
        ({"kind": "helix", "rx": 1, "ry": 1, "rz": 1, "w1": 1, "w2": 2, "offset": [0]}, "offset"),
        ({"kind": "unicycle", "speed": 1, "turn_rate": 0, "start": [0, 0, 0]}, "start"),
        ({"kind": "cycloid", "rx": 1, "ry": 1}, r"ranging.target.omega: missing"),
    ],
    ids=["syntax", "name", "derivatives", "dim", "helix-offset", "unicycle-start", "missing"],
)
def test_bad_trajectories_are_one_line_scenario_errors(data, message):
    with pytest.raises(ScenarioError, match=message):
        build(TrajectorySpec, data, "s.yaml", "ranging.target")
