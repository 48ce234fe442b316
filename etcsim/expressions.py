"""A small, safe expression language for scenario files, compiled for numpy or CasADi.

Expressions are arithmetic (``+ - * / **``, unary minus) over numbers, named variables, ``pi``
and the functions sin, cos, tan, tanh, exp, log, sqrt, abs, arctan. They are parsed with `ast`
and assembled from whitelisted operations; nothing is ever passed to ``eval``.
"""

from __future__ import annotations

import ast
import operator
from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np

__all__ = ["FUNCTION_NAMES", "compile_expression"]

FUNCTION_NAMES = ("sin", "cos", "tan", "tanh", "exp", "log", "sqrt", "abs", "arctan")
_BACKENDS = {
    "numpy": {name: getattr(np, name) for name in FUNCTION_NAMES},
    "casadi": {
        **{name: getattr(ca, name) for name in FUNCTION_NAMES if hasattr(ca, name)},
        "abs": ca.fabs,
        "arctan": ca.atan,
    },
}
_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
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
    functions = _BACKENDS[backend]

    def build(node):
        if isinstance(node, ast.Expression):
            return build(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            value = float(node.value)
            return lambda args: value
        if isinstance(node, ast.Name):
            if node.id in index:
                k = index[node.id]
                return lambda args: args[k]
            if node.id == "pi":
                return lambda args: np.pi
            raise ValueError(
                f"unknown name {node.id!r}; expected one of {', '.join(variables)} or pi"
            )
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            op, left, right = _BINARY[type(node.op)], build(node.left), build(node.right)
            return lambda args: op(left(args), right(args))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            op, operand = _UNARY[type(node.op)], build(node.operand)
            return lambda args: op(operand(args))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            fn = functions.get(node.func.id)
            if fn is None or len(node.args) != 1 or node.keywords:
                raise ValueError(
                    f"unknown function {node.func.id!r}; expected one of "
                    f"{', '.join(FUNCTION_NAMES)} with one argument"
                )
            arg = build(node.args[0])
            return lambda args: fn(arg(args))
        raise ValueError(f"unsupported construct {ast.dump(node)[:40]!r} in {text!r}")

    body = build(tree)
    return lambda *values: body(values)
