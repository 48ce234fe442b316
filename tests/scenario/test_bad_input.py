"""Bad scenario input is refused at validation with one line naming file and key, exit 2.

Each case once passed ``validate`` and failed later with a traceback, or was read silently
(issue 13, items 4 to 6).
"""

import pytest

from etcsim.cli import main
from tests.conftest import SCENARIOS

SIX = "consensus_six_agents"
COORD = "cpf_delay_coordination"


def _f(fourth: str) -> str:
    """consensus.f with the expression `fourth` as the fourth component."""
    return f"consensus.f={{kind: expression, components: [x2, x3, x4, '{fourth}']}}"


def _path_x(first: str) -> str:
    """Parametric cpf paths whose first vehicle has x_d = `first`."""
    xs = ", ".join([f"'{first}'"] + ["'50*gamma'"] * 4)
    ys = ", ".join(f"'{d}'" for d in (-10, -5, 0, 5, 10))
    return f"cpf.paths={{type: parametric, x: [{xs}], y: [{ys}]}}"


def _refused(capsys, path, overrides, key: str, match: str) -> str:
    """Run ``etcsim validate``; assert exit 2 and one stderr line naming `path` and `key`."""
    argv = ["validate", str(path)]
    for item in overrides:
        argv += ["--set", item]
    status = main(argv)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert status == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {path}: {key}: "), lines[0]
    assert match in lines[0], lines[0]
    return lines[0]


CASES = [
    # (id, scenario, overrides, key, message fragment)
    ("expr_div_zero", SIX, [_f("1/0")], "consensus.f.components.3", "division by zero"),
    ("expr_zero_denominator", SIX, [_f("1/(x3-x3)")], "consensus.f.components.3", "finite"),
    ("expr_exp_overflow", SIX, [_f("exp(exp(exp(x3+t)))")], "consensus.f.components.3", "inf"),
    ("expr_huge_power", SIX, [_f("9**9**9**9")], "consensus.f.components.3", "overflows"),
    ("expr_late_pole", SIX, [_f("1/(t-10)")], "consensus.f.components.3", "t=10"),
    ("path_div_zero", COORD, [_path_x("gamma/0")], "cpf.paths.x.0", "finite"),
    ("path_singular", COORD, [_path_x("1/gamma")], "cpf.paths.x.0", "gamma=0"),
    ("path_degenerate", COORD, [_path_x("0")], "cpf.paths", "vehicle 1"),
    ("v_d_div_zero", COORD, ["cpf.v_d_expression=0.02/0"], "cpf.v_d_expression", "division"),
    ("v_d_pole", COORD, ["cpf.v_d_expression=1/gamma"], "cpf.v_d_expression", "finite"),
    (
        "gen_unknown",
        "rendezvous",
        ["graph={generator: no_such_graph}"],
        "graph.generator",
        "expected a networkx graph generator (from networkx.generators), found 'no_such_graph'",
    ),
    (
        "gen_not_a_generator",
        "rendezvous",
        ["graph={generator: is_connected}"],
        "graph.generator",
        "graph generator",
    ),
    (
        "gen_missing_param",
        "rendezvous",
        ["graph={generator: cycle_graph}"],
        "graph.params.n",
        "missing; cycle_graph needs it",
    ),
    (
        "gen_unknown_param",
        "rendezvous",
        ["graph={generator: cycle_graph, params: {n: 4, colour: red}}"],
        "graph.params.colour",
        "expected one of: n",
    ),
    (
        "gen_infeasible_degree",
        "rendezvous",
        ["graph={generator: random_regular_graph, params: {n: 5, d: 3}}"],
        "graph.params",
        "n * d must be even",
    ),
    (
        "gen_bad_value",
        "rendezvous",
        ["graph={generator: cycle_graph, params: {n: 2.5}}"],
        "graph.params",
        "cycle_graph",
    ),
    (
        "gen_no_nodes",
        "rendezvous",
        ["graph={generator: path_graph, params: {n: 0}}"],
        "graph.params",
        "at least one",
    ),
    ("edges_empty", "rendezvous", ["graph={edges: []}"], "graph.edges", "at least one edge"),
    ("adjacency_empty", "rendezvous", ["graph={adjacency: []}"], "graph.adjacency", "at least"),
    (
        "outage_three_numbers",
        "rendezvous",
        ["channel.loss={model: outage, windows: [[1, 2, 3]]}"],
        "channel.loss.windows.0",
        "2 entries",
    ),
    ("reference_P_shape", SIX, ["consensus.gains.P=[[1, 0], [0, 1]]"], "consensus.gains.P", "4"),
    ("reference_P_ragged", SIX, ["consensus.gains.P=[[1, 2], [3]]"], "consensus.gains.P", "4"),
    ("output_dt_tiny", "rendezvous", ["output.dt=1e-12"], "output.dt", "output.max_rows"),
    ("horizon_huge", "rendezvous", ["horizon=1e9"], "output.dt", "output.max_rows"),
    (
        "lti_scan_step_tiny",
        "rendezvous",
        ["solver.lti_scan_step=1e-15"],
        "solver.lti_scan_step",
        "scan windows",
    ),
    ("max_step_tiny", SIX, ["solver.max_step=1e-12"], "solver.max_step", "solver.max_ticks"),
    ("horizon_tiny", "rendezvous", ["horizon=1e-300"], "horizon", "output.dt"),
    (
        "horizon_within_time_tol",
        "rendezvous",
        ["horizon=1e-13", "output.dt=1e-14"],
        "horizon",
        "solver.time_tol",
    ),
    (
        "link_dst_unknown",
        "rendezvous",
        ["channel.links=[{src: 1, dst: 9}]"],
        "channel.links.0.dst",
        "1..4",
    ),
    (
        "link_src_unknown",
        "rendezvous",
        ["channel.links=[{src: 7, dst: 1}]"],
        "channel.links.0.src",
        "1..4",
    ),
    (
        "link_self",
        "rendezvous",
        ["channel.links=[{src: 2, dst: 2}]"],
        "channel.links.0.dst",
        "self-link",
    ),
    (
        "link_not_an_edge",
        "rendezvous",
        ["channel.links=[{src: 1, dst: 3}]"],
        "channel.links.0",
        "1 -> 3",
    ),
    (
        "link_twice",
        "rendezvous",
        ["channel.links=[{src: 1, dst: 2}, {src: 2, dst: 3}, {src: 1, dst: 2}]"],
        "channel.links.2",
        "first at links.0",
    ),
    # --- engine and scenario cases (issue 22) ---
    (
        "covariance_ragged_row",
        "ranging_example1",
        ["ranging.ekf.P0=[[1, 0], [0, 1, 2]]"],
        "ranging.ekf.P0.1",
        "a row of 2 numbers",
    ),
    (
        "covariance_nan_in_diagonal",
        "ranging_example1",
        ["ranging.ekf.P0=[1, .nan, 1, 1]"],
        "ranging.ekf.P0.1",
        "finite number, found nan",
    ),
    (
        "covariance_nan_in_row",
        "ranging_example1",
        ["ranging.ekf.P0=[[1, 0], [0, .nan]]"],
        "ranging.ekf.P0.1.1",
        "finite number, found nan",
    ),
    (
        "covariance_huge",
        "ranging_example1",
        ["ranging.ekf.P0=[1e308, 1, 1, 1]"],
        "ranging.ekf.P0",
        "magnitude <= 1e+30",
    ),
    (
        "segments_past_max_ticks",
        "rendezvous",
        ["horizon=1e9", "output.dt=1e7"],
        "solver.lookahead",
        "segments per agent",
    ),
    # --- dec cases (issue 22) ---
    (
        "dec_etc_dekf_c0_negative",
        "dec_2d_3_etc",
        ["dec.dekf.threshold.c0=-1"],
        "dec.dekf.threshold.c0",
        "expected a value >= 0.0, found -1.0",
    ),
    (
        "dec_etc_coord_c1_negative",
        "dec_2d_3_etc",
        ["dec.coordination.threshold.c1=-2"],
        "dec.coordination.threshold.c1",
        "expected a value >= 0.0, found -2.0",
    ),
    (
        "dec_etc_fusion_delay_above_period",
        "dec_2d_3_etc",
        ["dec.fusion_delay=3"],
        "dec.fusion_delay",
        "expected a value in [0, 2) s, found 3.0",
    ),
    (
        "dec_epsilon_1_zero",
        "dec_2d_3",
        ["dec.controller.epsilon=[0.0, 0.5]"],
        "dec.controller.epsilon",
        "expected epsilon_1 != 0 (else Delta is singular)",
    ),
    (
        "dec_p0_indefinite",
        "dec_2d_3",
        ["dec.trackers.0.P0=[250, -1, 0.5, 0.5]"],
        "dec.trackers.0.P0",
        "expected a positive definite matrix, found smallest eigenvalue -1",
    ),
    (
        "dec_q_singular",
        "dec_2d_3",
        ["dec.dekf.Q=[1, 1, 0, 1]"],
        "dec.dekf.Q",
        "expected a positive definite matrix, found smallest eigenvalue 0",
    ),
    ("dec_V_zero", "dec_2d_3", ["dec.dekf.V=0"], "dec.dekf.V", "expected a value > 0.0, found 0.0"),
    (
        "dec_target_syntax",
        "dec_2d_3",
        ["dec.target.components=['20*sin(', '0.3*t']"],
        "dec.target.components.0",
        "expected an arithmetic expression, found '20*sin('",
    ),
    (
        "dec_fusion_delay_at_period",
        "dec_2d_3",
        ["dec.fusion_delay=2.0"],
        "dec.fusion_delay",
        "expected a value in [0, 2) s, found 2.0",
    ),
    (
        "dec_fusion_delay_negative",
        "dec_2d_3",
        ["dec.fusion_delay=-0.1"],
        "dec.fusion_delay",
        "expected a value in [0, 2) s, found -0.1",
    ),
    (
        "dec_path_graph",
        "dec_2d_3",
        ["graph.edges=[[1, 2], [2, 3]]"],
        "graph",
        "expected a strongly connected graph (assumption A2), found one that is not",
    ),
    (
        "dec_x_hat_short",
        "dec_2d_3",
        ["dec.trackers.1.x_hat=[1, 2]"],
        "dec.trackers.1.x_hat",
        "expected 4 numbers, found 2",
    ),
    (
        "dec_radii_3d_for_2d",
        "dec_2d_3",
        ["dec.curve.radii=[30, 30, 10]"],
        "dec.curve.radii",
        "expected 2 numbers (the target is 2-D), found 3",
    ),
    (
        "dec_tail_above_horizon",
        "dec_2d_3",
        ["dec.report.tail=500"],
        "dec.report.tail",
        "expected at most the horizon 450",
    ),
    (
        "dec_continuous_in_dec",
        "dec_2d_3",
        ["dec.coordination.mode=continuous"],
        "dec.coordination.mode",
        "expected none, periodic or etc (continuous is the oracle network of dec_coordination)",
    ),
    ("dec_dekf_null", "dec_2d_3", ["dec.dekf=null"], "dec.dekf", "model dec needs it"),
    (
        "dec_p0_huge",
        "dec_2d_3",
        ["dec.trackers.0.P0=[1e308, 150, 0.5, 0.5]"],
        "dec.trackers.0.P0",
        "magnitude",
    ),
    (
        "dec_omega_bar_huge",
        "dec_coordination_2d",
        ["dec.curve.omega_bar=1e308"],
        "dec.curve.omega_bar",
        "<= 10 rad/s",
    ),
    (
        "dec_omega_bar_huge_dec",
        "dec_2d_3",
        ["dec.curve.omega_bar=-1e308"],
        "dec.curve.omega_bar",
        "found 1e+308",
    ),
    (
        "dec_substeps_huge",
        "dec_2d_3",
        ["dec.dekf.substeps=100000000000000000000000"],
        "dec.dekf.substeps",
        "solver.max_ticks",
    ),
    (
        "dec_period_above_horizon",
        "dec_2d_3",
        ["dec.dekf.period=1e308"],
        "dec.dekf.period",
        "horizon",
    ),
    (
        "dec_not_strongly_connected",
        "dec_2d_3",
        ["graph.edges=[[1, 2], [2, 1], [1, 3]]"],
        "graph",
        "expected a strongly connected graph",
    ),
    (
        "dec_coordination_not_strongly_connected",
        "dec_coordination_2d",
        ["graph.edges=[[1, 2], [2, 1], [1, 3]]"],
        "graph",
        "expected a strongly connected graph",
    ),
    (
        "dec_k_gamma_huge",
        "dec_2d_3",
        ["dec.controller.k_gamma=1e308"],
        "dec.controller.k_gamma",
        "<= 1000",
    ),
    (
        "dec_k_c_huge",
        "dec_coordination_2d",
        ["dec.coordination.k_c=1e308"],
        "dec.coordination.k_c",
        "<= 1000",
    ),
    ("dec_V_huge", "dec_2d_3", ["dec.dekf.V=1e308"], "dec.dekf.V", "<="),
    ("dec_range_std_huge", "dec_2d_3", ["dec.range_std=1e308"], "dec.range_std", "<="),
    ("dec_depth_offset_huge", "dec_2d_3", ["dec.depth_offset=-1e308"], "dec.depth_offset", "m"),
    ("dec_gamma_huge", "dec_2d_3", ["dec.trackers.0.gamma=1e308"], "dec.trackers.0.gamma", "rad"),
    (
        "dec_x_hat_huge",
        "dec_2d_3",
        ["dec.trackers.1.x_hat=[0, 1e308, 0, 0]"],
        "dec.trackers.1.x_hat",
        "m or m/s",
    ),
    ("dec_p_huge", "dec_2d_3", ["dec.trackers.2.p=[1e308, 0]"], "dec.trackers.2.p", "m"),
    (
        "dec_epsilon_huge",
        "dec_2d_3",
        ["dec.controller.epsilon=[1e308, 0]"],
        "dec.controller.epsilon",
        "<= 100000 m",
    ),
    ("dec_radii_huge", "dec_2d_3", ["dec.curve.radii=[1e308, 30]"], "dec.curve.radii", "m"),
    ("dec_phases_huge", "dec_2d_3", ["dec.curve.phases=[1e308, 0, 0]"], "dec.curve.phases", "rad"),
    # --- slap and ranging cases ---
    (
        "ranging_expr_syntax",
        "ranging_example1",
        ["ranging.target.components=['20*sin(', '0.3*t']"],
        "ranging.target.components.0",
        "expected an arithmetic expression",
    ),
    (
        "ranging_target_pole",
        "ranging_example1",
        ["ranging.target.components=['1/(t-t)', '0.3*t']"],
        "ranging.target",
        "at t=0",
    ),
    (
        "ranging_tracker_pole",
        "ranging_example1",
        ["ranging.tracker.components=['1/(t-50)', 't']"],
        "ranging.tracker",
        "at t=50",
    ),
    (
        "ranging_P0_indefinite",
        "ranging_example1",
        ["ranging.ekf.P0=[1, 1, -1, 1]"],
        "ranging.ekf.P0",
        "positive definite",
    ),
    (
        "ranging_Q_shape",
        "ranging_example1",
        ["ranging.kf_ltv.Q=[[1, 2], [0, 1]]"],
        "ranging.kf_ltv.Q",
        "expected a diagonal of 7",
    ),
    (
        "ranging_range_std_negative",
        "ranging_example1",
        ["ranging.range_std=-0.1"],
        "ranging.range_std",
        "expected a value >= 0",
    ),
    (
        "ranging_period_zero",
        "ranging_example1",
        ["ranging.period=0"],
        "ranging.period",
        "expected a value > 0",
    ),
    (
        "ranging_tail_long",
        "ranging_example1",
        ["ranging.tail=500"],
        "ranging.tail",
        "expected at most the horizon 400 s",
    ),
    (
        "ranging_prior_size",
        "ranging_example1",
        ["ranging.prior=[1, 2, 3]"],
        "ranging.prior",
        "expected 4 numbers, found 3",
    ),
    (
        "ranging_beacon_unused",
        "ranging_example1",
        ["ranging.beacon=[0, 0]"],
        "ranging.beacon",
        "expected no beacon for problem target",
    ),
    (
        "ranging_position_cov",
        "ranging_example1",
        ["ranging.position_cov=[0.5, -0.5]"],
        "ranging.position_cov",
        "semidefinite",
    ),
    (
        "ranging_two_agents",
        "ranging_example1",
        ["graph.adjacency=[[0, 1], [1, 0]]"],
        "graph",
        "expected 1 agent",
    ),
    (
        "slap_tracker_far",
        "slap_sim1_a",
        ["slap.trackers.0.state=[500, 500, 0, 1, 0]"],
        "slap.trackers.0.state",
        "within d_max",
    ),
    (
        "slap_a_v_max",
        "slap_sim1_a",
        ["slap.limits.a_v_max=0"],
        "slap.limits.a_v_max",
        "a_v_min < 0 < a_v_max",
    ),
    (
        "slap_v_max",
        "slap_sim1_a",
        ["slap.limits.v_max=-1"],
        "slap.limits.v_max",
        "expected v_max > v_min",
    ),
    (
        "slap_rho",
        "slap_sim1_a",
        ["slap.mpc.rho=[0.01, 0]"],
        "slap.mpc.rho",
        "expected 3 entries, found 2",
    ),
    (
        "slap_deadline",
        "slap_sim1_a",
        ["slap.deadline=2.0"],
        "slap.deadline",
        "expected a value in (0, 2) s",
    ),
    (
        "slap_prior_size",
        "slap_sim1_a",
        ["slap.targets.0.prior=[1, 2, 3]"],
        "slap.targets.0.prior",
        "expected 2 numbers",
    ),
    (
        "slap_three_agents",
        "slap_sim1_a",
        ["graph.edges=[[1, 2], [2, 3]]"],
        "graph",
        "expected 2 agents",
    ),
    (
        "slap_gaussian_sum_scale",
        "slap_sim1_a",
        ["slap.ekf.gaussian_sum={points: 3, scale: 1.5}"],
        "slap.ekf.gaussian_sum.scale",
        "expected a value in (0, 1)",
    ),
    (
        "slap_floor_above_v_max",
        "slap_sim1_a",
        ["slap.mpc.min_speed=5"],
        "slap.mpc.min_speed",
        "v_max",
    ),
    ("slap_no_targets", "slap_sim1_a", ["slap.targets=[]"], "slap.targets", "at least one"),
    ("slap_no_trackers", "slap_sim1_a", ["slap.trackers=[]"], "slap.trackers", "at least one"),
    ("slap_period_above_horizon", "slap_sim1_a", ["slap.period=500"], "slap.period", "horizon 400"),
    (
        "slap_encircle_window_one_sample",
        "slap_sim1_a",
        ["slap.period=250"],
        "slap.report.encircle_start",
        "found 1",
    ),
    (
        "slap_tail_after_last_step",
        "slap_sim1_a",
        ["slap.report.tail_start=399"],
        "slap.report.tail_start",
        "last acted on at t = 398",
    ),
    ("slap_sigma_huge", "slap_sim1_a", ["slap.sigma=1e308"], "slap.sigma", "<= 1000000"),
    ("slap_kappa_huge", "slap_sim1_a", ["slap.kappa=1e308"], "slap.kappa", "<= 1000000"),
    ("slap_field_k_huge", "slap_sim1_a", ["slap.field.k=1e308"], "slap.field.k", "|k| <= 1000"),
    ("slap_q_a_huge", "slap_sim1_a", ["slap.ekf.q_a=1e308"], "slap.ekf.q_a", "<= 1000000000000"),
    (
        "slap_weight_huge",
        "slap_sim1_a",
        ["slap.mpc.rho=[1e308, 0, 0]"],
        "slap.mpc.rho",
        "[0, 1e+12]",
    ),
    ("slap_centre_far", "slap_sim1_a", ["slap.centre=[1e308, 0]"], "slap.centre", "within +-1e+07"),
    (
        "slap_steps_huge",
        "slap_sim1_a",
        ["slap.mpc.steps=100000000000000000000"],
        "slap.mpc.steps",
        "<= 10000",
    ),
    (
        "slap_steps_work",
        "slap_sim1_a",
        ["slap.mpc.steps=60"],
        "slap.mpc.steps",
        "slap.mpc.max_work = 5e+07",
    ),
    (
        "slap_substeps_huge",
        "slap_sim1_a",
        ["slap.mpc.substeps=1000"],
        "slap.mpc.substeps",
        "<= 100",
    ),
    (
        "slap_gaussian_sum_huge",
        "slap_sim1_a",
        ["slap.ekf.gaussian_sum.points=1000"],
        "slap.ekf.gaussian_sum.points",
        "<= 10",
    ),
    (
        "ranging_period_above_horizon",
        "ranging_example1",
        ["ranging.period=1e4"],
        "ranging.period",
        "400",
    ),
    (
        "ranging_tail_without_sample",
        "ranging_example1",
        ["ranging.period=30", "ranging.tail=5"],
        "ranging.tail",
        "the last at t = 390",
    ),
    (
        "ranging_range_std_huge",
        "ranging_example1",
        ["ranging.range_std=1e308"],
        "ranging.range_std",
        "<=",
    ),
    (
        "ranging_R_huge",
        "ranging_example1",
        ["ranging.kf_ltv.R=1e308"],
        "ranging.kf_ltv.R",
        "<= 1e+24",
    ),
    (
        "ranging_prior_far",
        "ranging_example1",
        ["ranging.prior=[1e308, 0, 0, 0]"],
        "ranging.prior",
        "1e+07",
    ),
    (
        "ranging_beacon_far",
        "ranging_example2",
        ["ranging.beacon=[1e308, 0, 0]"],
        "ranging.beacon",
        "within +-1e+07",
    ),
    # The traffic model (spec 07 §8, §13).
    ("traffic_rates", "traffic_aloha", ["traffic.rate=[0.1, 0.2]"], "traffic.rate",
     "expected one rate per agent (51), found 2"),
    ("traffic_rate_negative", "traffic_aloha", ["traffic.rate=-0.1"], "traffic.rate",
     "expected rates >= 0"),
    ("traffic_times_agent", "traffic_aloha",
     ["traffic.process=scripted", "traffic.times={52: [1.0]}"], "traffic.times",
     "expected agent ids in [1, 51], found 52"),
    ("traffic_times_order", "traffic_aloha",
     ["traffic.process=scripted", "traffic.times={1: [2.0, 1.0]}"], "traffic.times.1",
     "expected non-decreasing instants"),
    ("traffic_times_late", "traffic_aloha",
     ["traffic.process=scripted", "traffic.times={1: [1.0, 30000.0]}"], "traffic.times.1",
     "expected instants in [0, 20000]"),
    ("traffic_positions", "traffic_aloha", ["traffic.positions=[[0, 0], [1, 0]]"],
     "traffic.positions", "expected 51 rows, found 2"),
    ("traffic_window", "traffic_aloha", ["traffic.start=100", "traffic.stop=50"], "traffic.stop",
     "expected 0 <= start < stop <= horizon 20000, found start 100, stop 50"),
    ("traffic_sink", "traffic_aloha", ["traffic.sink=60"], "traffic.sink",
     "expected an agent id in [1, 51], found 60"),
    ("traffic_numbers", "traffic_aloha", ["traffic.numbers=-1"], "traffic.numbers",
     "expected a value >= 0"),
    ("csma_deferral_slot", "traffic_csma",
     ["channel.mac={model: csma, persistence: p_persistent, p: 0.5}"], "channel.mac.slot",
     "expected a deferral slot for p-persistent CSMA with p = 0.5, found none"),
    ("slotted_aloha_fit", "traffic_slotted_aloha", ["channel.mac.slot=0.5"], "channel.mac.slot",
     "'data' needs 1 s (a slot of at least 1 s)"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "overrides", "key", "match"),
    [case[1:] for case in CASES],
    ids=[case[0] for case in CASES],
)
def test_bad_input_is_one_line_naming_the_key(capsys, name, overrides, key, match):
    """Each case exits 2 at validation with one line: ``error: <file>: <key>: <message>``,
    the message holding the case's expected text."""
    assert match, "every case names the text its message must hold"
    _refused(capsys, SCENARIOS / f"{name}.yaml", overrides, key, match)


@pytest.mark.timeout(30)
def test_huge_constant_power_does_not_hang(capsys):
    """``9**9**9**9`` is refused as soon as it is compiled, not after a long evaluation."""
    key = "consensus.f.components.3"
    _refused(capsys, SCENARIOS / f"{SIX}.yaml", [_f("9**9**9**9")], key, "overflows")


def test_link_of_a_later_topology_is_accepted(capsys):
    """An override of a link that only a topology event creates is a valid override."""
    event = "topology_events=[{t: 5.0, graph: {edges: [[1, 2], [2, 3], [3, 4], [1, 3]]}}]"
    argv = ["validate", str(SCENARIOS / "rendezvous.yaml"), "--set", event]
    argv += ["--set", "channel.links=[{src: 3, dst: 1, delay: {model: constant, value: 0.1}}]"]
    assert main(argv) == 0, capsys.readouterr().err


def _write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text)
    return path


HEAD = "name: x\nmodel: rendezvous\n"


@pytest.mark.parametrize(
    ("text", "key"),
    [
        (HEAD + "horizon: 1\ngraph: {edges: [[1, 2]]}\nhorizon: 2\n", "horizon"),
        (HEAD + "horizon: 1\ngraph:\n  edges: [[1, 2]]\n  edges: [[2, 3]]\n", "graph.edges"),
        (
            HEAD + "horizon: 1\ngraph: {edges: [[1, 2]]}\n"
            "channel:\n  links:\n    - {src: 1, dst: 2}\n    - {src: 1, src: 2, dst: 1}\n",
            "channel.links.1.src",
        ),
    ],
    ids=["top_level", "nested", "in_a_list"],
)
def test_duplicate_yaml_keys_are_refused(capsys, tmp_path, text, key):
    """A key given twice in one mapping is an error naming it, not "the last one wins"."""
    path = _write(tmp_path, "x.yaml", text)
    line = _refused(capsys, path, [], key, "once")
    assert "line" in line


def test_duplicate_key_in_an_extended_file_names_that_file(capsys, tmp_path):
    """The error names the file that holds the duplicate, here the base of ``extends:``."""
    base = _write(
        tmp_path, "base.yaml", HEAD + "horizon: 1\nhorizon: 2\ngraph: {edges: [[1, 2]]}\n"
    )
    child = _write(tmp_path, "child.yaml", "extends: base.yaml\nname: y\n")
    assert main(["validate", str(child)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and f"{base.name}: horizon: " in err, err
    assert len(err.splitlines()) == 1


def test_duplicate_key_in_an_override_value_is_refused(capsys):
    """``--set`` values are YAML too: a duplicate there names the command line and the key."""
    argv = ["validate", str(SCENARIOS / "rendezvous.yaml")]
    argv += ["--set", "graph={edges: [[1, 2]], edges: [[2, 3]]}"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: <command line>: graph.edges: "), err
    assert len(err.splitlines()) == 1
