"""`Simulation`: the simpy environment, the seed tree, the agents, the channel and the trace."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import simpy

from etcsim.engine.agent import HybridAgent, Priority, Wake
from etcsim.engine.behaviour import Behaviour, Outgoing
from etcsim.engine.channel import Channel, ChannelSpec, Drop, Message
from etcsim.engine.integrate import SolverStats
from etcsim.engine.network import Medium
from etcsim.engine.settings import SolverSpec
from etcsim.engine.topology import Topology
from etcsim.engine.trace import Trace
from etcsim.errors import SchedulingError
from etcsim.network.range_table import RangeTableLoss
from etcsim.network.sizes import MessageSpec

__all__ = ["SeedTree", "Simulation"]


class SeedTree:
    """The run's `numpy.random.SeedSequence` tree: one stream per link, per agent, per use.

    Streams are addressed by key (``spawn_key``), not spawned in order, so a stream never depends
    on how many others were drawn before it.
    """

    CHANNEL, AGENT, TOPOLOGY, SENSOR, MAC = 0, 1, 2, 3, 4

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self.root = np.random.SeedSequence(seed)

    def sequence(self, *key: int) -> np.random.SeedSequence:
        """The SeedSequence at path `key` below the root."""
        return np.random.SeedSequence(self.root.entropy, spawn_key=key)

    def agent_rng(self, agent: int) -> np.random.Generator:
        """The random generator of `agent` (0-based)."""
        return np.random.default_rng(self.sequence(self.AGENT, agent))

    def sensor_rng(self, agent: int, *key: int) -> np.random.Generator:
        """The generator of one sensor of `agent` (0-based), addressed by `key`.

        One stream per agent and sensor: adding a sensor never shifts another's noise.
        """
        return np.random.default_rng(self.sequence(self.SENSOR, agent, *key))

    def mac_rng(self, agent: int) -> np.random.Generator:
        """The generator of the random MAC draws of `agent` (0-based; spec 07 §5.1)."""
        return np.random.default_rng(self.sequence(self.MAC, agent))


class Simulation:
    """One run: agents as simpy processes exchanging messages over a channel.

    Parameters
    ----------
    behaviours : sequence of Behaviour
        One per simulated process (usually one per agent).
    topology : Topology
        The initial communication graph.
    channel : ChannelSpec
        Delay, loss and receiver policy.
    solver : SolverSpec
        Tolerances and guards.
    t_end : float
        Horizon in seconds; the run covers ``[0, t_end]``.
    seeds : SeedTree
        The run's seed tree.
    output_dt : float
        Step of the output grid on which signals are sampled, in seconds.
    topology_events : sequence of (float, Topology)
        Scheduled topology changes.
    progress : callable, optional
        Called with the simulated time, about a hundred times per run.
    messages : Mapping of str to MessageSpec, optional
        The model's declared message kinds (spec 07 §2.1), which size the messages of a run
        with ``channel.mac``; None: the model declares none.
    """

    def __init__(
        self,
        behaviours: Sequence[Behaviour],
        topology: Topology,
        channel: ChannelSpec,
        solver: SolverSpec,
        t_end: float,
        seeds: SeedTree,
        output_dt: float,
        topology_events: Sequence[tuple[float, Topology]] = (),
        progress: Callable[[float], None] | None = None,
        messages: Mapping[str, MessageSpec] | None = None,
    ) -> None:
        self.env = simpy.Environment()
        self.topology = topology
        self.channel = Channel(channel, seeds.sequence(SeedTree.CHANNEL))
        self.solver = solver
        self.t_end = float(t_end)
        self.output_dt = float(output_dt)
        self.trace = Trace(network=channel.network)
        self.agents = {b.agent: HybridAgent(self, b) for b in behaviours}
        # The shared medium of spec 07 where a MAC is set; None keeps today's channel.
        self.medium = None
        if channel.network:
            rngs = {b.agent: seeds.mac_rng(b.agent) for b in behaviours}
            self.medium = Medium(self, channel, messages or {}, rngs)
        self._seq = dict.fromkeys(self.agents, 0)
        self._topology_events = sorted(topology_events, key=lambda ev: ev[0])
        self._progress = progress
        self._receivers: dict[tuple[int, int], np.ndarray] = {}
        self._needs_distance = any(
            getattr(m, "model", "") == "distance"
            for m in [channel.delay, *(ln.delay for ln in channel.links)]
        ) or any(
            isinstance(m, RangeTableLoss)
            for m in [channel.loss, *(ln.loss for ln in channel.links)]
        )

    def delay_until(self, t: float, agent: int) -> float:
        """Delay from now to `t`, refusing to schedule into the past (style C10)."""
        dt = t - self.env.now
        if dt < -self.solver.time_tol:
            raise SchedulingError(
                f"agent {agent + 1} asked to schedule at t={t!r} s, before now={self.env.now!r} s"
            )
        # Within time_tol of now: a rounding residue of the root finder, not a real past time.
        return max(dt, 0.0)

    def broadcast(self, src: int, t: float, out: Outgoing) -> Message:
        """Send `out` from agent `src` at `t` to its out-neighbours, or to those it addresses."""
        receivers = self._receivers.get((id(self.topology), src))
        if receivers is None:
            # NOTE: one column scan of the adjacency per sender and topology, not per broadcast.
            receivers = self.topology.out_neighbours(src)
            self._receivers[(id(self.topology), src)] = receivers
        if out.to is not None:
            stray = sorted(set(out.to) - set(receivers.tolist()))
            if stray:
                raise SchedulingError(
                    f"agent {src + 1} addressed '{out.kind}' at t={t!r} s to "
                    f"{', '.join(str(j + 1) for j in stray)}, not among its out-neighbours "
                    f"{[int(j) + 1 for j in receivers]}"
                )
            receivers = receivers[np.isin(receivers, list(out.to))]
        self._seq[src] += 1
        payload = np.array(out.payload, dtype=float)
        payload.flags.writeable = False
        medium = self.medium
        size = out.size_bits if medium is None else medium.bits(src, out.kind, out.size_bits)
        msg = Message(src, self._seq[src], float(t), out.kind, payload, size)
        if medium is not None:
            medium.enqueue(msg, receivers, out.to)  # the MAC sends it (spec 07 §6)
            return msg
        self.trace.broadcast(msg)
        distances = [self._distance(src, int(dst), t) for dst in receivers]
        for outcome in self.channel.transmit(msg, receivers.tolist(), distances):
            if isinstance(outcome, Drop):
                self.trace.drop(outcome)
                continue
            t_recv = self.agents[outcome.dst].on_grid(outcome.t_recv)
            if t_recv != outcome.t_recv:
                outcome = dataclasses.replace(outcome, t_recv=t_recv)
            event = Wake(self.env)
            event.callbacks.append(lambda _, d=outcome: self.agents[d.dst].receive(d))
            delay = self.delay_until(outcome.t_recv, outcome.dst)
            event.fire(Priority.of(Priority.DELIVERY, outcome.dst), delay)
        return msg

    def _distance(self, src: int, dst: int, t: float) -> float:
        if not self._needs_distance:
            return 0.0
        p_src = self.agents[src].behaviour.position(self.agents[src].state_at(t))
        p_dst = self.agents[dst].behaviour.position(self.agents[dst].state_at(t))
        if p_src is None or p_dst is None:
            raise SchedulingError(f"distance delay needs positions of agents {src + 1}, {dst + 1}")
        return float(np.linalg.norm(np.asarray(p_src) - np.asarray(p_dst)))

    def _scenario_events(self):
        for t, topology in self._topology_events:
            yield self.env.timeout(self.delay_until(t, -1))
            self.topology = topology
            for agent in self.agents.values():
                agent.notify_topology(topology.adjacency)

    def _report_progress(self):
        step = self.t_end / 100
        while self.env.now < self.t_end:
            self._progress(self.env.now)
            yield self.env.timeout(step)
        self._progress(self.t_end)

    def run(self) -> Trace:
        """Run to the horizon and return the trace."""
        for _, agent in sorted(self.agents.items()):
            agent.start()
        if self.medium is not None:
            self.medium.start()
        for agent in self.agents.values():
            self.env.process(agent.run())
        if self._topology_events:
            self.env.process(self._scenario_events())
        if self._progress is not None:
            self.env.process(self._report_progress())
        end = Wake(self.env)
        end.fire(Priority.of(Priority.END, 0), self.t_end)
        self.env.run(until=end)
        self.trace.counters.update(self.stats().as_dict())
        return self.trace

    def stats(self) -> SolverStats:
        """The solver statistics of every agent's segments, summed."""
        total = SolverStats()
        for agent in self.agents.values():
            total += agent.stats
        return total
