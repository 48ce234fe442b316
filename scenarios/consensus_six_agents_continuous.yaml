# Thesis §2.7 with continuous communication (2.3), the C-C curve of Fig. 2.8.
extends: consensus_six_agents.yaml
name: consensus_six_agents_continuous
description: six nonlinear agents, continuous
consensus:
  law: continuous
