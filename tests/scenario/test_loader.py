"""Scenario files: extends, overrides, validation errors, resolved round trip."""

import pytest

from etcsim.engine.channel import UniformDelay
from etcsim.errors import ScenarioError
from etcsim.scenario import dump_scenario, load_scenario, parse_scenario
from tests.conftest import SCENARIOS


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_extends_merges_mappings_and_replaces_lists():
    square = load_scenario(SCENARIOS / "rendezvous_square.yaml")
    base = load_scenario(SCENARIOS / "rendezvous.yaml")
    assert square.name == "rendezvous_square"
    assert square.params.initial_positions[0] == (-5.0, 5.0)
    assert square.params.threshold == base.params.threshold
    assert square.graph == base.graph


def test_overrides_reach_nested_keys_and_list_items():
    s = load_scenario(
        SCENARIOS / "rendezvous.yaml",
        ["channel.delay={model: uniform, low: 0.1, high: 0.2}", "graph.edges.0=[1, 3]"],
        seed=9,
    )
    assert s.channel.delay == UniformDelay(low=0.1, high=0.2)
    assert s.graph.edges[0] == (1.0, 3.0)
    assert s.seed == 9


def test_resolved_yaml_loads_back_to_the_same_scenario(tmp_path):
    s = load_scenario(
        SCENARIOS / "rendezvous_square.yaml", ["channel.loss.model=bernoulli", "channel.loss.p=0.1"]
    )
    path = _write(tmp_path, "resolved.yaml", dump_scenario(s))
    assert load_scenario(path) == s


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            "name: x\nmodel: rendezvous\nhorizon: 1\ngraph: {edges: [[1,2]]}\ncolour: red\n",
            r"x\.yaml: colour: unknown key; expected one of: name, description, model",
        ),
        (
            "name: x\nmodel: rendezvous\nhorizon: soon\ngraph: {edges: [[1,2]]}\n",
            r"x\.yaml: horizon: expected a number, found str 'soon'",
        ),
        (
            "name: x\nmodel: rendezvous\ngraph: {edges: [[1,2]]}\n",
            r"x\.yaml: horizon: missing; expected a number",
        ),
        (
            "name: x\nmodel: flocking\nhorizon: 1\ngraph: {edges: [[1,2]]}\n",
            # The built-in models first; an installed plug-in may follow them.
            r"x\.yaml: model: expected one of rendezvous, consensus, cpf, coordination(, \w+)*, "
            r"found 'flocking'",
        ),
        (
            "name: x\nmodel: rendezvous\nhorizon: 1\ngraph: {edges: [[1,2]]}\n"
            "channel: {delay: {model: uniform, low: 0.3, high: 0.1}}\n",
            r"x\.yaml: channel\.delay\.high: expected high >= low = 0\.3, found 0\.1",
        ),
        (
            "name: x\nmodel: rendezvous\nhorizon: 1\n"
            "graph: {edges: [[1,2]], generator: path_graph}\n",
            r"x\.yaml: graph: expected exactly one of adjacency, edges, generator",
        ),
        (
            "name: x\nmodel: rendezvous\nhorizon: 1\ngraph: {edges: [[1,2],[2,3],[3,4]]}\n"
            "rendezvous: {threshold: {kind: exp_decay, c0: 0}}\n",
            r"x\.yaml: rendezvous\.threshold\.c0: expected a value > 0\.0, found 0\.0",
        ),
    ],
    ids=[
        "unknown-key",
        "wrong-type",
        "missing",
        "unknown-model",
        "cross-field",
        "two-graphs",
        "zero-floor",
    ],
)
def test_errors_name_file_key_and_expectation(tmp_path, text, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario(_write(tmp_path, "x.yaml", text))


def test_bad_override_syntax():
    with pytest.raises(ScenarioError, match=r"<command line>: seed: expected KEY.PATH=VALUE"):
        load_scenario(SCENARIOS / "rendezvous.yaml", ["seed"])


def test_agent_count_must_match_graph():
    data = {
        "name": "x",
        "model": "rendezvous",
        "horizon": 1.0,
        "graph": {"edges": [[1, 2], [2, 3]]},
    }
    with pytest.raises(ScenarioError, match=r"graph: expected 4 agents"):
        parse_scenario(data, "mem.yaml")
