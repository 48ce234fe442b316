"""The FIM MPC (spec 05 §5): relaxed barrier (T13), ln det, the OCP's cost and its solves."""

import math

import casadi as ca
import numpy as np
import pytest

from etcsim.slap.mpc import SlapMpc, SlapMpcSpec, logdet, relaxed_barrier
from etcsim.slap.tracker import TrackerLimits, rk4

N = 6
LAMBDA = 2 * math.sqrt(200.0)  # the 1-sigma major axis of P = diag(200, 200) (spec §5.3)
INFO_B = np.linalg.inv(np.diag([200.0, 200.0, 0.5, 0.5]))


def sim1a(spec=None):
    """Sim 1-A's first step: one tracker at depth 0, one target at depth 5 (spec §6.2)."""
    mpc = SlapMpc(
        spec or SlapMpcSpec(),
        TrackerLimits(),
        Ts=2.0,
        sigma=0.5,
        r_star=100.0,
        model="A",
        dz=[[-5.0]],
    )
    data = {
        "trackers": [[-50.0, -50.0, math.pi / 4, 1.0, 0.0]],
        "means": [[-25.0, -20.0]],
        "information": [np.eye(2) / 200.0],
        "lambdas": [[LAMBDA] * N],
        "velocities": [[0.2878, 0.2479]],
    }
    return mpc.build(), data


def sim2b(spec=None):
    """Sim 2-B's start: two trackers at depth 0, targets at depths 5 and 8 (spec §6.3)."""
    spec = spec or SlapMpcSpec(rho=(0.01, 0.0, 1.0), E=(0.001, 0.01))
    dz = [[-5.0, -8.0], [-5.0, -8.0]]
    mpc = SlapMpc(spec, TrackerLimits(), Ts=2.0, sigma=0.5, r_star=100.0, model="B", dz=dz)
    data = {
        "trackers": [[-50.0, 0.0, 0.0, 1.0, 0.0], [40.0, -30.0, math.pi / 2, 1.0, 0.0]],
        "means": [[-25.0, -20.0, -0.2, 0.75], [-8.0, 6.0, -0.2, 0.75]],
        "information": [INFO_B, INFO_B],
        "lambdas": [[LAMBDA] * N, [LAMBDA] * N],
    }
    return mpc.build(), data


def reference_cost(mpc, plans, data):
    """J (5.57) in plain numpy: (5.33) or (5.37) with the plug-in Omega, (5.56) and the norms."""
    spec, ts = mpc.spec, mpc.Ts
    states = []
    for z, plan in zip(data["trackers"], plans, strict=True):
        zs = [np.array(z, dtype=float)]
        for m in plan:
            zs.append(rk4(zs[-1], m, ts, spec.substeps))
        states.append(np.array(zs))
    phi = np.block([[np.eye(2), -ts * np.eye(2)], [np.zeros((2, 2)), np.eye(2)]])
    j_fim = j_track = 0.0
    for a, (x, info) in enumerate(zip(data["means"], data["information"], strict=True)):
        x, info = np.array(x, dtype=float), np.array(info, dtype=float)
        for n in range(N):
            if mpc.model == "A":
                x = x + ts * np.asarray(data["velocities"][a])
            else:
                x = np.r_[x[:2] + ts * x[2:], x[2:]]
                info = phi.T @ info @ phi
            for i in range(mpc.n_trackers):
                rel = states[i][n + 1, :2] - x[:2]
                d = math.sqrt(rel @ rel + mpc.dz[i, a] ** 2)
                info[:2, :2] += np.outer(rel, rel) / (d**2 * mpc.sigma**2)
                slack = mpc.r_star - d - data["lambdas"][a][n] - mpc.sigma
                j_track += relaxed_barrier(slack, spec.barrier_delta)
        j_fim -= np.linalg.slogdet(info)[1]
    j_input = sum(float(np.sum(np.asarray(spec.K) * np.square(plan))) for plan in plans)
    j_energy = sum(float(np.sum(np.asarray(spec.E) * np.square(zs[:N, 3:5]))) for zs in states)
    rho1, rho2, rho3 = spec.rho
    return j_fim + rho1 * j_track + rho2 * j_input + rho3 * j_energy


def assert_within_bounds(mpc, solution, data, tol=1e-6):
    """Every planned input and every predicted v, r lies in its box, to `tol`."""
    lim = mpc.limits
    for z, plan in zip(data["trackers"], solution.plans, strict=True):
        assert plan.shape == (N, 2)
        assert np.all(plan[:, 0] >= lim.a_v_min - tol) and np.all(plan[:, 0] <= lim.a_v_max + tol)
        assert np.all(plan[:, 1] >= lim.a_r_min - tol) and np.all(plan[:, 1] <= lim.a_r_max + tol)
        state = np.array(z, dtype=float)
        for m in plan:
            state = rk4(state, m, mpc.Ts, mpc.spec.substeps)
            assert lim.v_min - tol <= state[3] <= lim.v_max + tol
            assert lim.r_min - tol <= state[4] <= lim.r_max + tol


def advance(mpc, solution, data):
    """The data one sample later: plan[0] applied, targets moved by their model."""
    ts = mpc.Ts
    moved = dict(data)
    moved["trackers"] = [
        rk4(z, plan[0], ts, 20) for z, plan in zip(data["trackers"], solution.plans, strict=True)
    ]
    if mpc.model == "A":
        moved["means"] = [
            np.add(x, ts * np.asarray(u))
            for x, u in zip(data["means"], data["velocities"], strict=True)
        ]
    else:
        moved["means"] = [np.r_[x[:2] + ts * np.asarray(x[2:]), x[2:]] for x in data["means"]]
    return moved


# -- T13 and ln det -------------------------------------------------------------------------------


@pytest.mark.parametrize("delta", [1.0, 0.25, 3.0])
def test_relaxed_barrier_is_c2_at_delta(delta):
    """T13: B_delta, B_delta' and B_delta'' are continuous at s = delta (finite differences)."""
    h = 1e-4 * delta

    def b(s):
        return relaxed_barrier(s, delta)

    def d1(s):
        return (b(s + h) - b(s - h)) / (2 * h)

    def d2(s):
        return (b(s + h) - 2 * b(s) + b(s - h)) / h**2

    left, right = delta - 1e-7 * delta, delta + 1e-7 * delta
    assert b(delta) == pytest.approx(-math.log(delta), abs=1e-14)
    assert b(left) == pytest.approx(b(right), abs=1e-6)
    # One-sided differences on each branch meet at the exact derivatives -1/delta, 1/delta^2.
    for s in (delta - 3 * h, delta + 3 * h):
        assert d1(s) == pytest.approx(-1 / delta, rel=1e-3)
        assert d2(s) == pytest.approx(1 / delta**2, rel=1e-2)


@pytest.mark.parametrize("delta", [1.0, 0.25])
def test_relaxed_barrier_casadi_derivatives_match_the_closed_form(delta):
    """T13 in CasADi: value, jacobian and hessian equal the numpy form and meet at s = delta."""
    s = ca.SX.sym("s")
    b = relaxed_barrier(s, delta)
    hess, grad = ca.hessian(b, s)
    f = ca.Function("b", [s], [b, ca.jacobian(b, s), hess])
    for x in (-5.0, 0.0, 0.5 * delta, delta, 1.5 * delta, 40.0):
        value, first, second = (float(v) for v in f(x))
        assert value == pytest.approx(relaxed_barrier(x, delta), rel=1e-14)
        if x > delta:
            assert (first, second) == pytest.approx((-1 / x, 1 / x**2), rel=1e-12)
        else:
            assert (first, second) == pytest.approx(((x - 2 * delta) / delta**2, 1 / delta**2))
    below = [float(v) for v in f(delta * (1 - 1e-9))]
    above = [float(v) for v in f(delta * (1 + 1e-9))]
    np.testing.assert_allclose(below, above, rtol=1e-7, atol=1e-8)


def test_relaxed_barrier_is_finite_where_the_log_is_not():
    """B_delta(s) is finite for s <= 0, on arrays too."""
    values = relaxed_barrier(np.array([-100.0, -1.0, 0.0, 0.5, 2.0]), 1.0)
    assert np.all(np.isfinite(values))
    assert values[-1] == pytest.approx(-math.log(2.0))


@pytest.mark.parametrize("n", [2, 4])
def test_logdet_matches_numpy(n):
    """Closed form (2 x 2) and Schur form (4 x 4) equal slogdet, in numpy and in CasADi."""
    rng = np.random.default_rng(5)
    x = ca.SX.sym("I", n, n)
    f = ca.Function("logdet", [x], [logdet(x)])
    for _ in range(5):
        a = rng.normal(size=(n, n))
        info = a @ a.T + 0.1 * np.eye(n)
        expected = np.linalg.slogdet(info)[1]
        assert logdet(info) == pytest.approx(expected, rel=1e-12)
        assert float(f(info)) == pytest.approx(expected, rel=1e-12)


# -- configuration and arguments -----------------------------------------------------------------


def test_spec_defaults_and_checks():
    """The section defaults are those of the issue; negative weights are reported."""
    spec = SlapMpcSpec()
    assert (spec.steps, spec.substeps, spec.rho) == (6, 4, (0.01, 0.0, 0.0))
    assert (spec.E, spec.K, spec.barrier_delta) == ((0.001, 0.01), (1.0, 1.0), 1.0)
    assert (spec.multistart, spec.max_iter, spec.tol) == (True, 300, 1e-6)
    assert spec.check() == []
    assert SlapMpcSpec(rho=(0.01, -1.0, 0.0)).check()[0][0] == "rho"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dz": [-5.0]}, r"`dz` must have shape \(p, q\)"),
        ({"model": "C"}, "`model` must be 'A' or 'B'"),
        ({"sigma": 0.0}, "`sigma` must be positive"),
        ({"limits": TrackerLimits(v_min=5.0)}, "`v_max`"),
    ],
    ids=["dz-1d", "model", "sigma", "limits"],
)
def test_bad_problem_data_raise(kwargs, match):
    """The constructor refuses bad shapes, models, constants and limits, naming them."""
    args = {"Ts": 2.0, "sigma": 0.5, "r_star": 100.0, "model": "A", "dz": [[-5.0]]}
    limits = kwargs.pop("limits", TrackerLimits())
    with pytest.raises(ValueError, match=match):
        SlapMpc(SlapMpcSpec(), limits, **{**args, **kwargs})


def test_solve_checks_its_parameters():
    """solve needs build; model A needs velocities; model B refuses them; shapes are checked."""
    mpc = SlapMpc(
        SlapMpcSpec(), TrackerLimits(), Ts=2.0, sigma=0.5, r_star=100.0, model="A", dz=[[0]]
    )
    _, data = sim1a()
    with pytest.raises(RuntimeError, match="build"):
        mpc.solve(**data)
    mpc.build()
    with pytest.raises(ValueError, match="velocities"):
        mpc.solve(**{**data, "velocities": None})
    with pytest.raises(ValueError, match=r"`lambdas` must have shape \(1, 6\)"):
        mpc.solve(**{**data, "lambdas": [[LAMBDA] * 5]})
    mpc_b, data_b = sim2b()
    with pytest.raises(ValueError, match="must be None"):
        mpc_b.solve(**data_b, velocities=[[0.0, 0.0], [0.0, 0.0]])


# -- the cost ------------------------------------------------------------------------------------


@pytest.mark.parametrize("build", [sim1a, sim2b], ids=["sim1-A", "sim2-B"])
def test_ocp_cost_matches_the_numpy_recursions(build):
    """The OCP's J equals (5.33)/(5.37) + (5.56) + the norms computed in numpy, to 1e-9."""
    spec = SlapMpcSpec(rho=(0.3, 2.0, 0.7), E=(0.001, 0.01), K=(1.0, 5.0))
    mpc, data = build(spec)
    rng = np.random.default_rng(7)
    for _ in range(3):
        plans = rng.uniform([-0.1, -0.01], [0.1, 0.01], size=(mpc.n_trackers, N, 2))
        assert mpc.cost(plans, **data) == pytest.approx(reference_cost(mpc, plans, data), rel=1e-9)


# -- solves --------------------------------------------------------------------------------------


def test_sim1a_first_step_beats_the_zero_plan():
    """Sim 1-A, first step: success, every bound held, and J below J of m = 0."""
    mpc, data = sim1a()
    solution = mpc.solve(**data)
    assert solution.success and solution.n_succeeded >= 1
    assert_within_bounds(mpc, solution, data)
    zero = mpc.cost(np.zeros((1, N, 2)), **data)
    assert solution.objective < zero
    # The reported objective is the cost of the returned plan, to IPOPT's tolerance.
    assert mpc.cost(np.array(solution.plans), **data) == pytest.approx(solution.objective, abs=1e-5)


def test_sim2b_two_trackers_two_targets_solve_within_bounds():
    """Sim 2-B's start (p = q = 2, model B, rho3 = 1): success and every bound held."""
    mpc, data = sim2b()
    solution = mpc.solve(**data)
    assert solution.success
    assert len(solution.plans) == 2
    assert_within_bounds(mpc, solution, data)
    assert solution.objective < mpc.cost(np.zeros((2, N, 2)), **data)


@pytest.mark.parametrize("build", [sim1a, sim2b], ids=["sim1-A", "sim2-B"])
def test_warm_start_on_the_next_step(build):
    """The shifted previous plan warm-starts the next step: IPOPT needs fewer iterations than
    from the cold start (5 against 8 in Sim 1-A, 8 against 12 in Sim 2-B when measured)."""
    spec = (
        SlapMpcSpec(multistart=False)
        if build is sim1a
        else SlapMpcSpec(rho=(0.01, 0.0, 1.0), multistart=False)
    )
    mpc, data = build(spec)
    first = mpc.solve(**data)
    nxt = advance(mpc, first, data)
    warm = mpc.solve(**nxt)
    mpc.reset()
    cold = mpc.solve(**nxt)
    assert first.success and warm.success and cold.success
    assert warm.iterations < cold.iterations
    assert warm.objective == pytest.approx(cold.objective, rel=1e-4)  # one optimum
    print(
        f"{build.__name__}: next step warm {warm.iterations} it {warm.solve_ms:.1f} ms, "
        f"cold {cold.iterations} it {cold.solve_ms:.1f} ms"
    )


def test_multistart_keeps_the_lowest_successful_objective():
    """The multi-start's objective is the least of the three starts solved one by one."""
    mpc, data = sim2b()
    lim = mpc.limits
    starts = [
        np.zeros((2, N, 2)),
        np.broadcast_to([lim.a_v_max, lim.a_r_min], (2, N, 2)),
        np.broadcast_to([lim.a_v_max, lim.a_r_max], (2, N, 2)),
    ]
    combined = mpc.solve(**data)
    alone = [mpc.solve(**data, guesses=[start]) for start in starts]
    successful = [s.objective for s in alone if s.success]
    assert combined.n_succeeded == len(successful) >= 1
    assert combined.objective == pytest.approx(min(successful), rel=1e-12)
    print("objectives of the starts:", [round(s.objective, 6) for s in alone])


def test_a_solver_whose_every_start_fails_reports_failure():
    """max_iter = 1 cannot converge: success False, no plans, and no exception."""
    mpc, data = sim1a(SlapMpcSpec(max_iter=1, tol=1e-12))
    solution = mpc.solve(**data)
    assert not solution.success
    assert solution.plans is None and solution.n_succeeded == 0
    assert math.isnan(solution.objective)
    assert solution.solve_ms > 0


def test_the_speed_floor_bounds_the_predicted_speeds():
    """slap.mpc.min_speed: every predicted speed of the plan at least the floor, lowered to
    what a_v_max reaches from the current speed (from rest with a_v_max = 0.03 m/s^2: 0.06 m/s
    after one step, the floor after two)."""
    from etcsim.slap.mpc import SlapMpc, SlapMpcSpec
    from etcsim.slap.tracker import TrackerLimits, rk4

    spec = SlapMpcSpec(rho=(0.01, 0.0, 1.0), min_speed=0.1)
    mpc = SlapMpc(spec, TrackerLimits(), Ts=2.0, sigma=0.5, r_star=100.0, model="A", dz=[[-5.0]])
    mpc.build()
    tracker = np.array([[-30.0, -30.0, np.pi, 0.0, 0.0]])
    floors = mpc._speed_floors(tracker)
    np.testing.assert_allclose(floors[0], [0.1] * 6)
    gentle = SlapMpc(
        spec,
        TrackerLimits(a_v_min=-0.03, a_v_max=0.03),
        Ts=2.0,
        sigma=0.5,
        r_star=100.0,
        model="A",
        dz=[[-5.0]],
    )
    np.testing.assert_allclose(gentle._speed_floors(tracker)[0, :3], [0.06, 0.1, 0.1])
    solution = mpc.solve(
        tracker, [[5.0, -5.0]], [np.eye(2) / 200.0], np.full((1, 6), 28.3), [[0.29, 0.25]]
    )
    assert solution.success
    z, speeds = tracker[0], []
    for m in solution.plans[0]:
        z = rk4(z, m, 2.0, 4)
        speeds.append(z[3])
    assert min(speeds) >= 0.1 - 1e-6
