"""The estimates table (behaviour rule 13): one row per (t, agent, neighbour) on the output grid,
written as ``estimates.parquet`` exactly when ``output.estimates`` is true."""

from collections import Counter

import numpy as np
import pyarrow.parquet as pq
import pytest

import etcsim
from etcsim.analysis.figures import kept_figures
from etcsim.analysis.metrics import broadcast_times, estimate_gaps, max_estimate_gap, signal_matrix
from etcsim.engine import ChannelSpec, Topology
from etcsim.results import write_run
from etcsim.runner import simulate
from tests.conftest import Ticker, run_behaviours, scenario
from tests.figure_contents import panels

# summary["metrics"] of 57140f7, where the estimates were est<j> columns of signals.parquet.
METRICS_BEFORE = {
    "rendezvous": {
        "disagreement_final": 0.6328238031821327,
        "error_excess_max": -3.972064997537217e-05,
        "iet_bound_ratio_min": 1.0402200366140408,
        "max_receiver_error": 6.280369834735101e-16,
        "xi_norm_final": 0.4485743881982481,
        "xi_norm_max_second_half": 0.9871148541339604,
        "xi_norm_max_tail": 0.6164760293522082,
    },
    "cpf_delay_coordination": {
        "final_gamma_spread": 0.019772910328673454,
        "final_xi_norm": 0.8574724001460381,
        "gamma_error_excess_max": -1.354008840733726e-05,
        "iae_xi": 1681.3393088391244,
        "iet_bound_ratio_min": 0.9999999999999858,
        "last_broadcast_t": 91.75015713716944,
        "max_gamma_spread": 1.0,
        "max_receiver_error": 0.056000000000000105,
        "outside_theory": False,
    },
}


@pytest.fixture(scope="module")
def rendezvous():
    return simulate(scenario("rendezvous"))


class Estimating(Ticker):
    """x' = 1 from 0, so x = t; holds the estimate (j + 1) x of each neighbour j (0-based),
    a scalar, or the pair ((j + 1) x, -(j + 1) x) with `vector`."""

    def __init__(self, agent, neighbours, vector=False):
        super().__init__(agent, rate=1.0)
        self.neighbours, self.vector = neighbours, vector

    def sample_estimates(self, t, z):
        values = {j: (j + 1) * z[0] for j in self.neighbours}
        if self.vector:
            return {j: np.stack([v, -v], axis=-1) for j, v in values.items()}
        return values


@pytest.mark.parametrize("vector", [False, True], ids=["scalar", "vector"])
def test_engine_keeps_one_row_per_instant_and_link(vector):
    """Rule 13: the rows are the grid instants times the links, sorted by t, agent, neighbour,
    with ``estimate`` (a scalar) or ``estimate_1 .. estimate_d``; values to 1e-12."""
    links = {0: [1, 2], 1: [0], 2: []}
    behaviours = [Estimating(i, nb, vector) for i, nb in links.items()]
    sim = run_behaviours(behaviours, Topology(np.zeros((3, 3))), ChannelSpec(), t_end=1.0)
    table = sim.trace.estimates_table().to_pydict()
    grid = np.round(np.arange(11) * 0.1, 9)
    expected = [(t, i + 1, j + 1) for t in grid for i, nb in links.items() for j in nb]
    keys = list(zip(np.round(table["t"], 9), table["agent"], table["neighbour"], strict=True))
    assert keys == expected
    value = np.array([j * t for t, _, j in expected])
    if vector:
        assert set(table) == {"t", "agent", "neighbour", "estimate_1", "estimate_2"}
        np.testing.assert_allclose(table["estimate_1"], value, atol=1e-12)
        np.testing.assert_allclose(table["estimate_2"], -value, atol=1e-12)
    else:
        assert set(table) == {"t", "agent", "neighbour", "estimate"}
        np.testing.assert_allclose(table["estimate"], value, atol=1e-12)


def test_estimates_of_one_shape_per_run():
    """Rule 13: a vector estimate after scalar ones is an error naming the agent."""
    behaviours = [Estimating(0, [1]), Estimating(1, [0], vector=True)]
    with pytest.raises(ValueError, match="estimates of agent 2 have shape"):
        run_behaviours(behaviours, Topology(np.zeros((2, 2))), ChannelSpec())


def test_rendezvous_rows_are_grid_points_times_links(rendezvous):
    """Every link (i hears j) has one row per grid instant of the signals, no other pair."""
    est = rendezvous.estimates
    instants = np.unique(rendezvous.signals.column("t").to_numpy())
    receivers, senders = np.nonzero(rendezvous.topology.adjacency)
    rows = Counter(
        zip(est.column("agent").to_pylist(), est.column("neighbour").to_pylist(), strict=True)
    )
    assert rows == {(i + 1, j + 1): len(instants) for i, j in zip(receivers, senders, strict=True)}
    np.testing.assert_array_equal(np.unique(est.column("t").to_numpy()), instants)
    assert est.column_names == ["t", "agent", "neighbour", "estimate_1", "estimate_2"]
    assert not any(c.startswith("est") for c in rendezvous.signals.column_names)


def test_without_delay_each_estimate_is_the_senders_replica(rendezvous):
    """With no delay and no loss x̂_ij(t) = x̂_j(t) at every grid instant (ZOH estimator, exact
    LTI segments): the table holds the neighbour's replica, read here from its own signals."""
    xhat = {
        (round(t, 9), a): (x1, x2)
        for t, a, x1, x2 in zip(
            *(rendezvous.signals.column(c).to_pylist() for c in ("t", "agent", "xhat_1", "xhat_2")),
            strict=True,
        )
    }
    est = rendezvous.estimates.to_pydict()
    worst = max(
        max(abs(e1 - xhat[(round(t, 9), j)][0]), abs(e2 - xhat[(round(t, 9), j)][1]))
        for t, j, e1, e2 in zip(
            est["t"], est["neighbour"], est["estimate_1"], est["estimate_2"], strict=True
        )
    )
    assert worst <= 1e-12


def test_gaps_are_row_norms_against_the_reference(rendezvous):
    """estimate_gaps is ||est_ij - reference_j|| row by row; the metric is its maximum."""
    t, xhat = signal_matrix(rendezvous.signals, "xhat", rendezvous.topology.n)
    est = rendezvous.estimates
    gaps = estimate_gaps(est, t, xhat + 1.0)  # every component off by one: gap sqrt(2)
    np.testing.assert_allclose(gaps, np.sqrt(2.0), atol=1e-12)
    assert max_estimate_gap(est, t, xhat) == rendezvous.summary["metrics"]["max_receiver_error"]
    assert max_estimate_gap(est.slice(0, 0), t, xhat) is None
    with pytest.raises(ValueError, match="not on the grid"):
        estimate_gaps(est, t + 1e-3, xhat)


@pytest.mark.parametrize("name", sorted(METRICS_BEFORE))
def test_metrics_unchanged(name):
    """The metrics of the wide est<j> columns, from the long table: the same to 1e-9 relative
    (bit for bit on the machine that captured them)."""
    metrics = simulate(scenario(name)).summary["metrics"]
    before = METRICS_BEFORE[name]
    assert metrics.keys() == before.keys()
    for key, value in before.items():
        assert metrics[key] == pytest.approx(value, rel=1e-9, abs=1e-15), key


def test_run_folder_has_the_table_exactly_with_output_estimates(tmp_path, rendezvous):
    """estimates.parquet is the in-memory table; output.estimates: false writes none (and keeps
    an empty table in memory); a model with no estimates writes the key columns alone."""
    write_run(rendezvous, tmp_path / "on")
    assert pq.read_table(tmp_path / "on" / "estimates.parquet").equals(rendezvous.estimates)
    off = etcsim.run("rendezvous", overrides={"output.estimates": False}, out=tmp_path / "off")
    assert not (tmp_path / "off" / "estimates.parquet").exists()
    assert off.estimates.num_rows == 0 and off.estimates.column_names == ["t", "agent", "neighbour"]
    overrides = {"rendezvous.communication": "continuous", "horizon": 0.5}
    etcsim.run("rendezvous", overrides=overrides, out=tmp_path / "none")
    empty = pq.read_table(tmp_path / "none" / "estimates.parquet")
    assert empty.num_rows == 0 and empty.column_names == ["t", "agent", "neighbour"]


def test_sweep_points_write_the_table(tmp_path):
    """A sweep point's folder is a run folder: it has its estimates.parquet."""
    s = etcsim.sweep(
        "rendezvous",
        out=tmp_path / "sweep",
        grid={"rendezvous.threshold.value": [0.5]},
        overrides={"horizon": 1.0},
    )
    point = tmp_path / "sweep" / "points" / s.table.column("point")[0].as_py()
    assert pq.read_table(point / "estimates.parquet").num_rows == 101 * 6


def test_cpf_figures_still_draw(tmp_path):
    """--plot of the coordination model: its figures, estimation errors included, drawn
    per vehicle on the 0.5 s grid (61 points in 30 s) with a tooth at each broadcast."""
    with kept_figures() as kept:
        run = etcsim.run(
            "cpf_delay_coordination", overrides={"horizon": 30.0}, out=tmp_path, plot=True
        )
    names = sorted(p.name for p in (tmp_path / "figures").iterdir())
    assert names == ["broadcasts.png", "estimation_errors.png", "gammas.png"]
    figs = {path.name: panels(fig) for path, fig in kept.items()}
    assert sorted(figs) == names
    n, k = 5, 61
    (gammas,) = figs["gammas.png"]
    assert gammas.lines == tuple((f"vehicle {i}", k) for i in range(1, n + 1))
    errors = figs["estimation_errors.png"]
    assert errors[0].legend == ("|gamma - gammahat|", "eta")
    for panel, t in zip(errors, broadcast_times(run.events, n), strict=True):
        assert panel.lines == (("|gamma - gammahat|", k + 2 * t.size), ("eta", k))
