"""Cooperative path following of input-constrained vehicles with MPC and ETC (thesis Ch. 3)."""
