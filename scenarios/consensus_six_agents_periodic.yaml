# Thesis §2.7 with periodic broadcasts every 10 ms with law (2.23).
extends: consensus_six_agents.yaml
name: consensus_six_agents_periodic
description: six nonlinear agents, periodic
consensus:
  law: periodic
  period: 0.01
