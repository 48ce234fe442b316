"""Consensus and synchronisation with event-triggered communication (thesis Ch. 1-2)."""
