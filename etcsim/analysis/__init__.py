"""Metrics and figures computed from a run's tables."""
