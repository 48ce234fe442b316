"""The mechanism-agnostic discrete-event core."""

from etcsim.engine.agent import HybridAgent
from etcsim.engine.behaviour import Behaviour, LtiDynamics, Outgoing, Reset, TickGrid, Trigger
from etcsim.engine.channel import Channel, ChannelSpec, Delivery, Drop, Message
from etcsim.engine.integrate import LtiPropagator, Segment, propagate_ode
from etcsim.engine.settings import MonitoringSpec, SolverSpec
from etcsim.engine.simulation import SeedTree, Simulation
from etcsim.engine.topology import GraphSpec, Topology
from etcsim.engine.trace import Trace

__all__ = [
    "Behaviour",
    "Channel",
    "ChannelSpec",
    "Delivery",
    "Drop",
    "GraphSpec",
    "HybridAgent",
    "LtiDynamics",
    "LtiPropagator",
    "Message",
    "MonitoringSpec",
    "Outgoing",
    "Reset",
    "SeedTree",
    "Segment",
    "Simulation",
    "SolverSpec",
    "Topology",
    "Trace",
    "TickGrid",
    "Trigger",
    "propagate_ode",
]
