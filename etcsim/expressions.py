"""A small, safe expression language for scenario files, compiled for numpy or CasADi.

Expressions are arithmetic (``+ - * / **``, unary minus) over numbers, named variables, ``pi``
and the functions sin, cos, tan, tanh, exp, log, sqrt, abs, arctan. They are parsed with `ast`
and assembled from whitelisted operations; nothing is ever passed to ``eval``.

Numbers are floats, never Python integers, so ``9**9**9**9`` cannot turn into an endless
big-integer power. Parts without variables are folded once at compile time, and one that is
not a finite number (``1/0``, ``exp(1000)``, ``9**9**9**9``) is refused there. With the numpy
backend, division and powers are numpy's: a value that is not finite at run time is ``inf`` or
``nan``, never an exception. `probe_expression` evaluates an expression on chosen points and
refuses non-finite values, which is how the scenario checks catch ``1/(x3 - x3)``.
"""

from __future__ import annotations

import ast
import functools
import operator
from collections.abc import Callable, Mapping, Sequence

import numpy as np

__all__ = ["FUNCTION_NAMES", "compile_expression", "probe_expression"]

FUNCTION_NAMES = ("sin", "cos", "tan", "tanh", "exp", "log", "sqrt", "abs", "arctan")
_NUMPY_FUNCTIONS = {name: getattr(np, name) for name in FUNCTION_NAMES}


@functools.cache
def _functions(backend: str) -> dict[str, Callable]:
    """The functions of `backend`; CasADi is imported only by its first symbolic expression."""
    if backend == "numpy":
        return _NUMPY_FUNCTIONS
    if backend != "casadi":
        raise KeyError(backend)
    import casadi as ca

    return {
        **{name: getattr(ca, name) for name in FUNCTION_NAMES if hasattr(ca, name)},
        "abs": ca.fabs,
        "arctan": ca.atan,
    }


_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
# Python floats raise on x/0 and on overflowing powers, and give a complex number for a negative
# base to a fractional power; numpy's give inf or nan, which the engine reports as such.
_NUMPY_BINARY = {**_BINARY, ast.Div: np.true_divide, ast.Pow: np.power}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}


def compile_expression(
    text: str, variables: Sequence[str], backend: str = "numpy"
) -> Callable[..., object]:
    """Compile `text` into ``fn(*values)``, one value per name in `variables`.

    Parameters
    ----------
    text : str
        The expression, e.g. ``"-0.333*sin(x3)"`` or ``"50*(gamma - 0.1)"``.
    variables : sequence of str
        Allowed variable names, in the order of the compiled function's arguments.
    backend : {"numpy", "casadi"}
        Functions used: numpy ufuncs (vectorised) or CasADi operations (symbolic).

    Raises
    ------
    ValueError
        Naming the offending name or construct.
    """
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError:
        raise ValueError(f"expected an arithmetic expression, found {text!r}") from None
    index = {name: k for k, name in enumerate(variables)}
    functions = _functions(backend)
    binary = _NUMPY_BINARY if backend == "numpy" else _BINARY

    def build(node):
        """(constant value or None, evaluator) of `node`."""
        if isinstance(node, ast.Expression):
            return build(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            if isinstance(node.value, bool):
                raise ValueError(f"expected a number, found {node.value!r} in {text!r}")
            return _constant(float(node.value))
        if isinstance(node, ast.Name):
            if node.id in index:
                k = index[node.id]
                return None, lambda args: args[k]
            if node.id == "pi":
                return _constant(np.pi)
            raise ValueError(
                f"unknown name {node.id!r}; expected one of {', '.join(variables)} or pi"
            )
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            (a, left), (b, right) = build(node.left), build(node.right)
            if a is not None and b is not None:
                return _fold(node, text, _NUMPY_BINARY[type(node.op)], a, b)
            op = binary[type(node.op)]
            return None, lambda args: op(left(args), right(args))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            op = _UNARY[type(node.op)]
            value, operand = build(node.operand)
            if value is not None:
                return _constant(op(value))
            return None, lambda args: op(operand(args))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            fn = functions.get(node.func.id)
            if fn is None or len(node.args) != 1 or node.keywords:
                raise ValueError(
                    f"unknown function {node.func.id!r}; expected one of "
                    f"{', '.join(FUNCTION_NAMES)} with one argument"
                )
            value, arg = build(node.args[0])
            if value is not None:
                return _fold(node, text, _NUMPY_FUNCTIONS[node.func.id], value)
            return None, lambda args: fn(arg(args))
        raise ValueError(f"unsupported construct {ast.dump(node)[:40]!r} in {text!r}")

    _, body = build(tree)
    return lambda *values: body(values)


def _constant(value: float) -> tuple[float, Callable]:
    return value, lambda args: value


def _fold(node: ast.AST, text: str, fn: Callable, *values: float) -> tuple[float, Callable]:
    """The constant ``fn(*values)`` of the variable-free part `node`, if it is finite."""
    with np.errstate(all="ignore"):
        value = float(fn(*values))
    if not np.isfinite(value):
        part = ast.unparse(node)
        if isinstance(getattr(node, "op", None), ast.Div) and values[-1] == 0:
            why = "a division by zero"
        elif isinstance(getattr(node, "op", None), ast.Pow) and abs(value) == np.inf:
            why = "a power that overflows"
        else:
            why = f"{value}"
        raise ValueError(f"expected a finite number, found {why} in {part!r}")
    return _constant(value)


def probe_expression(
    text: str, variables: Sequence[str], points: Mapping[str, np.ndarray | float]
) -> None:
    """Evaluate `text` (numpy backend) on probe points and refuse a value that is not finite.

    Parameters
    ----------
    text : str
        The expression.
    variables : sequence of str
        Its variable names, as for `compile_expression`.
    points : mapping of str to ndarray, shape (k,), or float
        Each variable's values at the k probe points (a float: the same at every point).

    Raises
    ------
    ValueError
        Naming the first probe point where the value is not finite, and that value.
    """
    fn = compile_expression(text, variables)
    columns = [np.asarray(points[name], dtype=float) for name in variables]
    shape = np.broadcast_shapes(*(c.shape for c in columns)) if columns else ()
    columns = [np.broadcast_to(c, shape) for c in columns]
    with np.errstate(all="ignore"):
        values = np.broadcast_to(np.asarray(fn(*columns), dtype=float), shape)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        k = np.unravel_index(bad[0], shape) if shape else ()
        where = ", ".join(f"{name}={c[k]:.6g}" for name, c in zip(variables, columns, strict=True))
        value = values[k] if shape else float(values)
        at = f" at {where}" if where else ""
        raise ValueError(f"expected a finite value, found {value}{at}")
