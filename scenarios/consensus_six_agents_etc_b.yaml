# Thesis §2.7 with ETC law (2.61).
extends: consensus_six_agents.yaml
name: consensus_six_agents_etc_b
description: six nonlinear agents, etc_b
consensus:
  law: etc_b
