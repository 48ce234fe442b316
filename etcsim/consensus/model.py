"""Agent model (2.2): x' = A x + f(x, t) + B u, with f from a small, safe expression language.

The nonlinearity ``f`` is chosen in the scenario (``consensus.f``) by ``kind``:

* ``zero``: f = 0 (the segment dynamics are then linear time invariant);
* ``constant``: f = value, a drift such as the common speed v_d of §2.4 (still LTI);
* ``sine``: the §2.7 term, f_out = gain sin(x_in) (1-based components);
* ``expression``: one expression per component in ``x1..xn`` and ``t``, in the safe language
  of `etcsim.expressions`.

* ``python``: a Python callable ``f(x, t)``, through the API only (`PythonTerm`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from scipy.linalg import expm

from etcsim.config import Tag, config, param
from etcsim.expressions import compile_expression

__all__ = [
    "AgentModel",
    "ConstantDrift",
    "ExpressionTerm",
    "Nonlinearity",
    "PythonTerm",
    "SineTerm",
    "ZeroTerm",
]


@config
class ZeroTerm:
    """f(x, t) = 0."""

    kind: Literal["zero"] = param("zero", doc="nonlinearity: none")


@config
class ConstantDrift:
    """f(x, t) = value, a constant drift (e.g. the common speed v_d of §2.4)."""

    kind: Literal["constant"] = param("constant", doc="nonlinearity: constant drift")
    value: tuple[float, ...] = param(doc="the drift vector, one entry per state component")


@config
class SineTerm:
    """The §2.7 term: f_out = gain sin(x_in), other components zero (1-based components)."""

    kind: Literal["sine"] = param("sine", doc="nonlinearity: gain * sin(x_in) into x_out")
    out_component: int = param(doc="component receiving the term (1-based)", ge=1)
    in_component: int = param(doc="component inside the sine (1-based)", ge=1)
    gain: float = param(doc="gain of the sine term")


@config
class ExpressionTerm:
    """One expression per component in x1..xn and t (see the module docstring)."""

    kind: Literal["expression"] = param("expression", doc="nonlinearity: expressions")
    components: tuple[str, ...] = param(doc="one expression per state component")


@config
class PythonTerm:
    """A user-supplied Python callable f(x, t), through the API only (not from YAML).

    ``x`` has shape (n,) or (n, k); ``f`` returns the same shape. Build the scenario, then
    ``dataclasses.replace`` its ``consensus.f`` with ``PythonTerm(function=f)``.
    """

    kind: Literal["python"] = param("python", doc="nonlinearity: a Python callable (API only)")
    function: Callable | None = dataclasses.field(
        default=None, metadata={"doc": "the callable f(x, t)", "internal": True}
    )

    def check(self) -> list[tuple[str, str]]:
        """A callable is required; YAML cannot provide one."""
        if not callable(self.function):
            return [("kind", "expected a Python callable, which only the API can supply")]
        return []


Nonlinearity = Annotated[
    ZeroTerm | ConstantDrift | SineTerm | ExpressionTerm | PythonTerm, Tag("kind")
]


@dataclass(frozen=True)
class AgentModel:
    """x' = A x + f(x, t) + B u with the Lipschitz constant l of f (assumption A1).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    f : callable
        ``f(x, t)`` for x of shape (n,) or (n, k); returns the same shape.
    lipschitz : float
        Global Lipschitz constant l of f in x.
    affine : ndarray or None
        When f is a constant vector, that vector: the segment dynamics are then LTI.
    sine : (int, int, float) or None
        When f is the §2.7 sine term, its 0-based out and in components and gain, for the
        compiled right-hand side (`etcsim.consensus.compiled`).
    """

    A: np.ndarray
    B: np.ndarray
    f: Callable[[np.ndarray, float], np.ndarray]
    lipschitz: float
    affine: np.ndarray | None
    sine: tuple[int, int, float] | None = None

    @property
    def n(self) -> int:
        """State dimension."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Input dimension."""
        return self.B.shape[1]

    @classmethod
    def from_spec(cls, A, B, term, lipschitz: float) -> AgentModel:
        """Build from scenario values; raises ValueError on inconsistent shapes or names."""
        A = np.array(A, dtype=float)
        B = np.array(B, dtype=float)
        n = A.shape[0]
        if isinstance(term, ZeroTerm):
            return cls(A, B, lambda x, t: np.zeros_like(x), lipschitz, np.zeros(n))
        if isinstance(term, ConstantDrift):
            value = np.array(term.value, dtype=float)
            if value.shape != (n,):
                raise ValueError(f"expected {n} drift entries, found {value.size}")
            return cls(A, B, lambda x, t: _broadcast_to(value, x), lipschitz, value)
        if isinstance(term, SineTerm):
            k_out, k_in = term.out_component - 1, term.in_component - 1
            if max(k_out, k_in) >= n:
                raise ValueError(f"expected components in 1..{n}")
            gain = term.gain

            def sine(x, t):
                out = np.zeros(x.shape)
                out[k_out] = gain * np.sin(x[k_in])
                return out

            return cls(A, B, sine, lipschitz, None, (k_out, k_in, float(gain)))
        if isinstance(term, PythonTerm):
            return cls(A, B, term.function, lipschitz, None)
        if len(term.components) != n:
            raise ValueError(f"expected {n} expressions, found {len(term.components)}")
        names = [f"x{k + 1}" for k in range(n)] + ["t"]
        parts = [compile_expression(text, names) for text in term.components]

        def expression(x, t):
            values = [p(*x, t) for p in parts]
            return np.stack([np.broadcast_to(v, x.shape[1:]) for v in values]).astype(float)

        return cls(A, B, expression, lipschitz, None)

    @property
    def kappa(self) -> float:
        """kappa = ||A|| + l of the inter-event bounds (2.60), §6.5."""
        return float(np.linalg.norm(self.A, 2) + self.lipschitz)

    def nominal(self, x: np.ndarray, t: float) -> np.ndarray:
        """The input-free model A x + f(x, t) that propagates estimates and replicas (2.24)."""
        return self.A @ x + self.f(x, t)

    def flow(self, x0: np.ndarray, t0: float, t1: float) -> np.ndarray:
        """Phi(t1; t0, x0) of the nominal model: delay compensation (spec 02 §4.7)."""
        if t1 <= t0:
            return np.array(x0, dtype=float)
        if self.affine is not None:
            n = self.n
            aug = np.zeros((n + 1, n + 1))
            aug[:n, :n], aug[:n, n] = self.A, self.affine
            return (expm(aug * (t1 - t0)) @ np.append(x0, 1.0))[:n]
        from scipy.integrate import solve_ivp

        sol = solve_ivp(lambda t, x: self.nominal(x, t), (t0, t1), x0, rtol=1e-12, atol=1e-14)
        return sol.y[:, -1]


def _broadcast_to(value: np.ndarray, x: np.ndarray) -> np.ndarray:
    return value.reshape((-1,) + (1,) * (x.ndim - 1)) * np.ones_like(x)
