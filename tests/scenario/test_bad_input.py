"""Bad scenario input is refused at validation with one line naming file and key, exit 2.

Each case once passed ``validate`` and failed later with a traceback, or was read silently
(issue 13, items 4 to 6).
"""

import time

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
    ("gen_unknown", "rendezvous", ["graph={generator: no_such_graph}"], "graph.generator", ""),
    (
        "gen_not_a_generator",
        "rendezvous",
        ["graph={generator: is_connected}"],
        "graph.generator",
        "graph generator",
    ),
    ("gen_missing_param", "rendezvous", ["graph={generator: cycle_graph}"], "graph.params.n", ""),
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
]


@pytest.mark.parametrize(
    ("name", "overrides", "key", "match"),
    [case[1:] for case in CASES],
    ids=[case[0] for case in CASES],
)
def test_bad_input_is_one_line_naming_the_key(capsys, name, overrides, key, match):
    """Each case exits 2 at validation with one line: ``error: <file>: <key>: <message>``."""
    _refused(capsys, SCENARIOS / f"{name}.yaml", overrides, key, match)


def test_huge_constant_power_does_not_hang(capsys):
    """``9**9**9**9`` is refused as soon as it is compiled, not after a long evaluation."""
    start = time.perf_counter()
    _refused(capsys, SCENARIOS / f"{SIX}.yaml", [_f("9**9**9**9")], "consensus.f.components.3", "")
    assert time.perf_counter() - start < 5.0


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
