"""Covariances as scenario files write them: a diagonal as a list, or the matrix as rows."""

from __future__ import annotations

import numpy as np

__all__ = ["COVARIANCE_MAX", "Covariance", "check_covariance", "covariance_matrix"]

COVARIANCE_MAX = 1e30
"""The largest covariance entry accepted: a standard deviation of 1e15 in the key's unit is no
prior a physical system has, and larger entries overflow products of covariances (float64)."""

Covariance = tuple[float, ...] | tuple[tuple[float, ...], ...]
"""A covariance in YAML: its diagonal as a list, or the whole matrix as a list of rows."""


def covariance_matrix(value: Covariance) -> np.ndarray:
    """The matrix of a YAML covariance: a diagonal list or a list of rows."""
    a = np.array(value, dtype=float)
    return np.diag(a) if a.ndim == 1 else a


def check_covariance(
    key: str, value: Covariance, n: int, *, definite: bool
) -> list[tuple[str, str]]:
    """Shape n x n (rows of one length), entries at most `COVARIANCE_MAX` in magnitude,
    symmetric, positive definite (or semidefinite where `definite` is False).

    Returns
    -------
    list of (key, message)
        Empty when `value` is a valid covariance.
    """
    if value and isinstance(value[0], tuple):
        lengths = [len(row) for row in value]
        ragged = next((i for i, size in enumerate(lengths) if size != lengths[0]), None)
        if ragged is not None:
            return [
                (
                    f"{key}.{ragged}",
                    f"expected a row of {lengths[0]} numbers like row 0, found {lengths[ragged]}",
                )
            ]
    a = np.array(value, dtype=float)
    if a.ndim == 2 and a.shape[0] != a.shape[1]:
        return [(key, f"expected a diagonal of {n} numbers or a {n} x {n} matrix")]
    largest = float(np.abs(a).max(initial=0.0))
    if largest > COVARIANCE_MAX:
        return [(key, f"expected entries of magnitude <= {COVARIANCE_MAX:g}, found {largest:.3g}")]
    m = covariance_matrix(value)
    if len(m) != n:
        return [
            (key, f"expected a diagonal of {n} numbers or a {n} x {n} matrix, found size {len(m)}")
        ]
    if not np.allclose(m, m.T, rtol=0.0, atol=1e-12 * max(np.abs(m).max(), 1e-300)):
        return [(key, "expected a symmetric matrix, found one that is not")]
    low = float(np.linalg.eigvalsh(m)[0])
    if definite and low <= 0.0:
        return [(key, f"expected a positive definite matrix, found smallest eigenvalue {low:.3g}")]
    if not definite and low < -1e-12 * max(np.abs(m).max(), 1e-300):
        return [
            (key, f"expected a positive semidefinite matrix, found smallest eigenvalue {low:.3g}")
        ]
    return []
