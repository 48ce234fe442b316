"""The restart tolerance of a trigger is relative to its threshold (issue: exactness round 3):
scaling a linear model's units changes no event, and a threshold decaying below 1e-9 is not
taken for Zeno behaviour."""

import numpy as np
import pyarrow.compute as pc
import pytest

from etcsim.runner import simulate
from tests.conftest import scenario

POSITIONS = [[-4.0, 4.0], [5.0, 3.0], [4.0, -5.0], [-3.0, -4.0]]


def broadcasts(run) -> tuple[np.ndarray, np.ndarray]:
    rows = run.events.filter(pc.equal(run.events.column("kind"), "broadcast"))
    return rows.column("t").to_numpy(), rows.column("agent").to_numpy()


def rendezvous(s: float):
    """Chapter 1's rendezvous with positions and epsilon scaled by `s`."""
    positions = [[x * s for x in row] for row in POSITIONS]
    return simulate(
        scenario(
            "rendezvous",
            f"rendezvous.initial_positions={positions!r}",
            f"rendezvous.threshold={{kind: constant, value: {0.5 * s!r}}}",
        )
    )


@pytest.fixture(scope="module")
def reference():
    return broadcasts(rendezvous(1.0))


@pytest.mark.parametrize("s", [1e3, 1e-3, 1e-6, 1e-8, 1e-9, 1e-12])
def test_rendezvous_events_do_not_depend_on_the_units(reference, s):
    """A linear model: positions and epsilon times s, the same 48 broadcasts to 1e-12 s
    relative (an absolute 1e-9 sent 50 at s = 1e-8 and stopped with Zeno at s = 1e-9)."""
    t_ref, who_ref = reference
    t, who = broadcasts(rendezvous(s))
    assert len(t_ref) == 48
    assert np.array_equal(who, who_ref)
    assert np.allclose(t, t_ref, rtol=1e-12, atol=0.0)


def test_a_threshold_decaying_below_the_tolerance_is_not_zeno():
    """h = 1e-12 + 5 exp(-t) falls below 1e-9 at 22.3 s, where the absolute tolerance stopped
    the six agents with a Zeno error; relative, they run on to 24 s."""
    run = simulate(
        scenario(
            "consensus_six_agents",
            "horizon=24",
            "consensus.threshold={kind: exp_decay, c0: 1.0e-12, c1: 5.0, c2: 1.0}",
        )
    )
    t, _ = broadcasts(run)
    assert t.max() > 22.5
    assert run.signals.column("t").to_numpy().max() == 24.0
