"""etcsim: a discrete-event simulator for networks of agents with event-triggered communication."""

__version__ = "0.1.0"
