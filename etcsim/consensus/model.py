"""Agent model (2.2): x' = A x + f(x, t) + B u, with f from a small, safe expression language.

The nonlinearity ``f`` is chosen in the scenario (``consensus.f``) by ``kind``:

* ``zero``: f = 0 (the segment dynamics are then linear time invariant);
* ``constant``: f = value, a drift such as the common speed v_d of §2.4 (still LTI);
* ``sine``: the §2.7 term, f_out = gain sin(x_in) (1-based components);
* ``expression``: one expression per component in ``x1..xn``, ``t``, numbers and the functions
  sin, cos, tan, tanh, exp, log, sqrt, abs, arctan; parsed with `ast` and evaluated with numpy,
  never with ``eval`` on untrusted names.

* ``python``: a Python callable ``f(x, t)``, through the API only (`PythonTerm`).
"""

from __future__ import annotations

import ast
import dataclasses
import operator
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from etcsim.config import Tag, config, param

__all__ = [
    "AgentModel",
    "ConstantDrift",
    "ExpressionTerm",
    "Nonlinearity",
    "PythonTerm",
    "SineTerm",
    "ZeroTerm",
    "compile_expression",
]

_FUNCTIONS = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "tanh": np.tanh,
    "exp": np.exp,
    "log": np.log,
    "sqrt": np.sqrt,
    "abs": np.abs,
    "arctan": np.arctan,
}
_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}


def compile_expression(text: str, n: int) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Compile an expression in ``x1..xn`` and ``t`` into ``fn(x, t)``, x of shape (n, ...).

    Raises
    ------
    ValueError
        Naming the offending name or construct.
    """
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError:
        raise ValueError(f"expected an arithmetic expression, found {text!r}") from None
    names = {f"x{k + 1}": k for k in range(n)}

    def build(node):
        if isinstance(node, ast.Expression):
            return build(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            value = float(node.value)
            return lambda x, t: value
        if isinstance(node, ast.Name):
            if node.id in names:
                k = names[node.id]
                return lambda x, t: x[k]
            if node.id == "t":
                return lambda x, t: t
            if node.id == "pi":
                return lambda x, t: np.pi
            raise ValueError(f"unknown name {node.id!r}; expected x1..x{n}, t or pi")
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            op, left, right = _BINARY[type(node.op)], build(node.left), build(node.right)
            return lambda x, t: op(left(x, t), right(x, t))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            op, operand = _UNARY[type(node.op)], build(node.operand)
            return lambda x, t: op(operand(x, t))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            fn = _FUNCTIONS.get(node.func.id)
            if fn is None or len(node.args) != 1 or node.keywords:
                raise ValueError(
                    f"unknown function {node.func.id!r}; expected one of "
                    f"{', '.join(_FUNCTIONS)} with one argument"
                )
            arg = build(node.args[0])
            return lambda x, t: fn(arg(x, t))
        raise ValueError(f"unsupported construct {ast.dump(node)[:40]!r} in {text!r}")

    return build(tree)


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
    """

    A: np.ndarray
    B: np.ndarray
    f: Callable[[np.ndarray, float], np.ndarray]
    lipschitz: float
    affine: np.ndarray | None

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
                out = np.zeros_like(x)
                out[k_out] = gain * np.sin(x[k_in])
                return out

            return cls(A, B, sine, lipschitz, None)
        if isinstance(term, PythonTerm):
            return cls(A, B, term.function, lipschitz, None)
        if len(term.components) != n:
            raise ValueError(f"expected {n} expressions, found {len(term.components)}")
        parts = [compile_expression(text, n) for text in term.components]

        def expression(x, t):
            return np.stack([np.broadcast_to(p(x, t), x.shape[1:]) for p in parts]).astype(float)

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
        sol = solve_ivp(lambda t, x: self.nominal(x, t), (t0, t1), x0, rtol=1e-12, atol=1e-14)
        return sol.y[:, -1]


def _broadcast_to(value: np.ndarray, x: np.ndarray) -> np.ndarray:
    return value.reshape((-1,) + (1,) * (x.ndim - 1)) * np.ones_like(x)
