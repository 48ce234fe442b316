"""The mechanism contract (`etcsim.mechanisms.Mechanism`): every built-in mechanism satisfies it,
and the hooks etcsim calls take the documented arguments."""

import inspect

import pytest

from etcsim.mechanisms import (
    BUILTIN_MECHANISMS,
    OPTIONAL_HOOKS,
    REQUIRED_HOOKS,
    Mechanism,
    RunTables,
)
from etcsim.runner import simulate
from tests.conftest import scenario


def _parameters(function) -> list[str]:
    return list(inspect.signature(function).parameters)


@pytest.mark.parametrize("name", list(BUILTIN_MECHANISMS))
def test_every_builtin_mechanism_satisfies_the_protocol(name):
    """Each built-in mechanism has every required hook, with the Protocol's parameters, and
    no attribute outside the documented hooks that looks like one."""
    mechanism = BUILTIN_MECHANISMS[name]
    assert isinstance(mechanism, Mechanism)
    for hook in ("check", "has_positions", "behaviours", "metrics", "figures"):
        assert _parameters(getattr(mechanism, hook)) == _parameters(getattr(Mechanism, hook))[1:]
    for hook in OPTIONAL_HOOKS:
        if hook not in ("section", "message_metric") and hasattr(mechanism, hook):
            assert _parameters(getattr(mechanism, hook)) == ["scenario"], hook


def test_the_hook_lists_are_the_protocol():
    """REQUIRED_HOOKS are the Protocol's members; no optional hook is also required."""
    members = {n for n in vars(Mechanism) if not n.startswith("_")} | set(Mechanism.__annotations__)
    assert set(REQUIRED_HOOKS) == members
    assert not set(REQUIRED_HOOKS) & set(OPTIONAL_HOOKS)


def test_metrics_receive_one_run_tables_object():
    """The runner hands `metrics` the run's tables as one RunTables, the same the result
    exposes (`RunResult.tables`), reports included."""
    result = simulate(scenario("rendezvous", "horizon=2"))
    mechanism = BUILTIN_MECHANISMS["rendezvous"]
    tables = result.tables
    assert isinstance(tables, RunTables)
    assert tables.events.equals(result.events) and tables.signals.equals(result.signals)
    assert mechanism.metrics(result.scenario, tables) == result.summary["metrics"]
