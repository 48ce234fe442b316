"""Exogenous paths p(t) with their velocities: the `Trajectory` protocol and four families.

Trackers, targets and beacons that follow a prescribed motion are trajectories (spec 04 §2.2:
"exact analytic evaluation when a closed form exists"). Each family is a frozen configuration
class, so a scenario builds it from YAML (``{kind: cycloid, ...}``, see `TrajectorySpec`), and
each evaluates in closed form at a scalar time, giving shape (n,), or at an array of times of
shape (N,), giving shape (N, n). Time is absolute, in seconds.

The spec's examples are module constants: `EXAMPLE1_TRACKER` and `EXAMPLE1_TARGET` (spec 04
§9.1, Table 4.1), `EXAMPLE2_LAMBDA`, `EXAMPLE2_VEHICLE` and `EXAMPLE2_BEACON` (§9.2, Table 4.2).
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Callable
from typing import Annotated, Literal, Protocol, runtime_checkable

import numpy as np

from etcsim.config import Tag, config, param
from etcsim.expressions import compile_expression

__all__ = [
    "EXAMPLE1_TARGET",
    "EXAMPLE1_TRACKER",
    "EXAMPLE2_BEACON",
    "EXAMPLE2_LAMBDA",
    "EXAMPLE2_VEHICLE",
    "Cycloid",
    "ExpressionPath",
    "Helix",
    "Trajectory",
    "TrajectorySpec",
    "Unicycle",
]


@runtime_checkable
class Trajectory(Protocol):
    """A prescribed path (spec 04 §2.2): ``position(t)``, ``velocity(t)``, shape (n,) or (N, n)."""

    @property
    def dim(self) -> int:
        """Spatial dimension n."""

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """p(t)."""

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """dp/dt at t."""


def _stack(*components) -> np.ndarray:
    """Components of shape () or (N,) stacked on a last axis of length n."""
    return np.stack(np.broadcast_arrays(*components), axis=-1)


@config
class Cycloid:
    """Spec 04 §4.3 (Fig. 4.3): p(t) = [rx sin wt + cx t, ry cos wt + cy t] + offset, 2-D.

    Circles and ellipses (cx = cy = 0), trochoids and the cycloid (cx = rx w); spec 04 §4.3
    shows that rx, ry, w != 0 satisfy the observability conditions of models B and C.
    """

    kind: Literal["cycloid"] = param("cycloid", doc="trajectory: cycloid-type curve (2-D)")
    rx: float = param(doc="amplitude of the sine in x, m")
    ry: float = param(doc="amplitude of the cosine in y, m")
    omega: float = param(doc="angular rate w, rad/s")
    cx: float = param(0.0, doc="drift velocity in x, m/s")
    cy: float = param(0.0, doc="drift velocity in y, m/s")
    offset: tuple[float, ...] = param((0.0, 0.0), doc="constant offset (x, y), m")

    def check(self) -> list[tuple[str, str]]:
        """A 2-D offset."""
        return [] if len(self.offset) == 2 else [("offset", "expected 2 numbers")]

    @property
    def dim(self) -> int:
        """Spatial dimension: 2."""
        return 2

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """p(t), shape (2,) or (N, 2)."""
        t = np.asarray(t, dtype=float)
        wt = self.omega * t
        x = self.rx * np.sin(wt) + self.cx * t + self.offset[0]
        y = self.ry * np.cos(wt) + self.cy * t + self.offset[1]
        return _stack(x, y)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """dp/dt = [rx w cos wt + cx, -ry w sin wt + cy]."""
        wt = self.omega * np.asarray(t, dtype=float)
        x = self.rx * self.omega * np.cos(wt) + self.cx
        y = -self.ry * self.omega * np.sin(wt) + self.cy
        return _stack(x, y)


@config
class Helix:
    """Spec 04 §4.3: p(t) = [rx sin w1 t + cx t, ry cos w1 t + cy t, rz sin w2 t + cz t] + offset.

    With rx, ry, rz, w1, w2 != 0 and |w1| != |w2| it satisfies the conditions of models B and C;
    rz = 0 is the pure helix, which is unobservable for model B (spec 04 §4.3, RT-6).
    """

    kind: Literal["helix"] = param("helix", doc="trajectory: helix-type curve (3-D)")
    rx: float = param(doc="amplitude of the sine in x, m")
    ry: float = param(doc="amplitude of the cosine in y, m")
    rz: float = param(doc="amplitude of the sine in z, m")
    w1: float = param(doc="horizontal angular rate w1, rad/s")
    w2: float = param(doc="vertical angular rate w2, rad/s")
    cx: float = param(0.0, doc="drift velocity in x, m/s")
    cy: float = param(0.0, doc="drift velocity in y, m/s")
    cz: float = param(0.0, doc="drift velocity in z, m/s")
    offset: tuple[float, ...] = param((0.0, 0.0, 0.0), doc="constant offset (x, y, z), m")

    def check(self) -> list[tuple[str, str]]:
        """A 3-D offset."""
        return [] if len(self.offset) == 3 else [("offset", "expected 3 numbers")]

    @property
    def dim(self) -> int:
        """Spatial dimension: 3."""
        return 3

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """p(t), shape (3,) or (N, 3)."""
        t = np.asarray(t, dtype=float)
        x = self.rx * np.sin(self.w1 * t) + self.cx * t + self.offset[0]
        y = self.ry * np.cos(self.w1 * t) + self.cy * t + self.offset[1]
        z = self.rz * np.sin(self.w2 * t) + self.cz * t + self.offset[2]
        return _stack(x, y, z)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """dp/dt = [rx w1 cos w1 t + cx, -ry w1 sin w1 t + cy, rz w2 cos w2 t + cz]."""
        t = np.asarray(t, dtype=float)
        x = self.rx * self.w1 * np.cos(self.w1 * t) + self.cx
        y = -self.ry * self.w1 * np.sin(self.w1 * t) + self.cy
        z = self.rz * self.w2 * np.cos(self.w2 * t) + self.cz
        return _stack(x, y, z)


@config
class Unicycle:
    """Spec 04 (4.17) at constant speed V and turn rate r: p' = V (cos psi, sin psi), psi' = r.

    Closed form p(t) = p0 + V t sinc(r t / 2) [cos(psi0 + r t/2), sin(psi0 + r t/2)], with
    sinc(x) = sin(x)/x, exact for every r including the straight line r = 0. Spec 04 §4.1: a
    turning unicycle (V != 0, r != 0) is exciting for a fixed target.
    """

    kind: Literal["unicycle"] = param("unicycle", doc="trajectory: unicycle, constant speed/turn")
    start: tuple[float, ...] = param((0.0, 0.0), doc="position p0 at t = 0, m")
    speed: float = param(doc="speed V, m/s")
    heading: float = param(0.0, doc="heading psi0 at t = 0, rad")
    turn_rate: float = param(doc="turn rate r = dpsi/dt, rad/s")

    def check(self) -> list[tuple[str, str]]:
        """A 2-D start."""
        return [] if len(self.start) == 2 else [("start", "expected 2 numbers")]

    @property
    def dim(self) -> int:
        """Spatial dimension: 2."""
        return 2

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """p(t), shape (2,) or (N, 2)."""
        t = np.asarray(t, dtype=float)
        half = 0.5 * self.turn_rate * t
        # np.sinc(x) = sin(pi x) / (pi x): chord factor sin(half) / half, exact at half = 0.
        chord = self.speed * t * np.sinc(half / np.pi)
        psi = self.heading + half
        return _stack(self.start[0] + chord * np.cos(psi), self.start[1] + chord * np.sin(psi))

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """dp/dt = V [cos psi(t), sin psi(t)]."""
        psi = self.heading + self.turn_rate * np.asarray(t, dtype=float)
        return _stack(self.speed * np.cos(psi), self.speed * np.sin(psi))


_ZERO, _ONE, _TWO = ast.Constant(0.0), ast.Constant(1.0), ast.Constant(2.0)


def _is(node: ast.expr, value: float) -> bool:
    return isinstance(node, ast.Constant) and node.value == value


def _neg(a: ast.expr) -> ast.expr:
    return _ZERO if _is(a, 0.0) else ast.UnaryOp(ast.USub(), a)


def _add(a: ast.expr, b: ast.expr) -> ast.expr:
    return b if _is(a, 0.0) else a if _is(b, 0.0) else ast.BinOp(a, ast.Add(), b)


def _sub(a: ast.expr, b: ast.expr) -> ast.expr:
    return _neg(b) if _is(a, 0.0) else a if _is(b, 0.0) else ast.BinOp(a, ast.Sub(), b)


def _mul(a: ast.expr, b: ast.expr) -> ast.expr:
    if _is(a, 0.0) or _is(b, 0.0):
        return _ZERO
    return b if _is(a, 1.0) else a if _is(b, 1.0) else ast.BinOp(a, ast.Mult(), b)


def _div(a: ast.expr, b: ast.expr) -> ast.expr:
    return _ZERO if _is(a, 0.0) else ast.BinOp(a, ast.Div(), b)


def _pow(a: ast.expr, b: ast.expr) -> ast.expr:
    return ast.BinOp(a, ast.Pow(), b)


def _call(name: str, arg: ast.expr) -> ast.expr:
    return ast.Call(ast.Name(name, ast.Load()), [arg], [])


def _has_t(node: ast.expr) -> bool:
    return any(isinstance(n, ast.Name) and n.id == "t" for n in ast.walk(node))


# f'(u) for each function of the expression language (etcsim.expressions.FUNCTION_NAMES).
_OUTER: dict[str, Callable[[ast.expr], ast.expr]] = {
    "sin": lambda u: _call("cos", u),
    "cos": lambda u: _neg(_call("sin", u)),
    "tan": lambda u: _div(_ONE, _pow(_call("cos", u), _TWO)),
    "tanh": lambda u: _sub(_ONE, _pow(_call("tanh", u), _TWO)),
    "exp": lambda u: _call("exp", u),
    "log": lambda u: _div(_ONE, u),
    "sqrt": lambda u: _div(_ONE, _mul(_TWO, _call("sqrt", u))),
    "abs": lambda u: _div(_call("abs", u), u),
    "arctan": lambda u: _div(_ONE, _add(_ONE, _pow(u, _TWO))),
}


def _derivative(node: ast.expr) -> ast.expr:
    """d/dt of a parsed, validated expression of the expression language, as an expression."""
    if not _has_t(node):
        return _ZERO
    if isinstance(node, ast.Name):
        return _ONE
    if isinstance(node, ast.UnaryOp):
        inner = _derivative(node.operand)
        return _neg(inner) if isinstance(node.op, ast.USub) else inner
    if isinstance(node, ast.Call):
        return _mul(_OUTER[node.func.id](node.args[0]), _derivative(node.args[0]))
    a, b, op = node.left, node.right, node.op
    da, db = _derivative(a), _derivative(b)
    if isinstance(op, ast.Add):
        return _add(da, db)
    if isinstance(op, ast.Sub):
        return _sub(da, db)
    if isinstance(op, ast.Mult):
        return _add(_mul(da, b), _mul(a, db))
    if isinstance(op, ast.Div):
        return _div(_sub(_mul(da, b), _mul(a, db)), _pow(b, _TWO))
    if not _has_t(b):  # u**c: c u**(c - 1) u'
        return _mul(_mul(b, _pow(a, _sub(b, _ONE))), da)
    # u**v = exp(v log u): u**v (v' log u + v u' / u)
    return _mul(node, _add(_mul(db, _call("log", a)), _div(_mul(b, da), a)))


@functools.cache
def _compiled(texts: tuple[str, ...]) -> tuple[Callable[..., object], ...]:
    return tuple(compile_expression(text, ["t"]) for text in texts)


@functools.cache
def _derivative_texts(texts: tuple[str, ...]) -> tuple[str, ...]:
    _compiled(texts)  # validates every text first, with compile_expression's messages
    return tuple(ast.unparse(_derivative(ast.parse(text, mode="eval").body)) for text in texts)


@config
class ExpressionPath:
    """A path given per component as an expression in ``t`` (`etcsim.expressions`), 2-D or 3-D.

    The velocity is the exact derivative of the expressions, formed symbolically, unless
    `derivatives` gives it. ``abs(u)`` has derivative ``abs(u)/u * u'``, undefined where u = 0.
    """

    kind: Literal["expression"] = param("expression", doc="trajectory: expressions in t")
    components: tuple[str, ...] = param(doc="p_i(t) per component, e.g. '20*sin(0.01*t + pi)'")
    derivatives: tuple[str, ...] | None = param(
        None, doc="dp_i/dt per component; omitted: differentiated symbolically"
    )

    def check(self) -> list[tuple[str, str]]:
        """Two or three components that compile, and as many derivatives if given."""
        if len(self.components) not in (2, 3):
            return [("components", f"expected 2 or 3 expressions, found {len(self.components)}")]
        groups = [("components", self.components)]
        if self.derivatives is not None:
            if len(self.derivatives) != len(self.components):
                n, found = len(self.components), len(self.derivatives)
                return [("derivatives", f"expected {n} expressions, found {found}")]
            groups.append(("derivatives", self.derivatives))
        for key, texts in groups:
            for k, text in enumerate(texts):
                try:
                    compile_expression(text, ["t"])
                except ValueError as exc:
                    return [(f"{key}.{k}", str(exc))]
        return []

    @property
    def dim(self) -> int:
        """Spatial dimension: the number of components."""
        return len(self.components)

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """p(t), shape (n,) or (N, n)."""
        return self._evaluate(self.components, t)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """dp/dt at t, from `derivatives` or the symbolic derivative of `components`."""
        texts = self.derivatives
        return self._evaluate(_derivative_texts(self.components) if texts is None else texts, t)

    @staticmethod
    def _evaluate(texts: tuple[str, ...], t: float | np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        # A constant component evaluates to a float: broadcast it to the shape of t.
        values = (
            np.broadcast_to(np.asarray(fn(t), dtype=float), t.shape) for fn in _compiled(texts)
        )
        return np.stack(tuple(values), axis=-1)


TrajectorySpec = Annotated[Cycloid | Helix | Unicycle | ExpressionPath, Tag("kind")]
"""A trajectory from YAML, chosen by ``kind``; every member satisfies `Trajectory`."""

EXAMPLE1_TRACKER = Cycloid(rx=50.0, ry=-50.0, omega=0.1, cx=0.4, offset=(100.0, 0.0))
"""Spec 04 Table 4.1: p(t) = [50 sin(0.1t) + 0.4t + 100, -50 cos(0.1t)] m."""

EXAMPLE1_TARGET = Cycloid(rx=-20.0, ry=0.0, omega=0.01, cy=0.3)
"""Spec 04 Table 4.1: q(t) = [20 sin(0.01t + pi), 0.3t] m, since 20 sin(x + pi) = -20 sin x."""

EXAMPLE2_LAMBDA = ExpressionPath(
    components=("50*sin(0.2*t)", "50*(cos(0.2*t) - 1)", "2 - 2*cos(t) - 0.3*t")
)
"""Spec 04 Table 4.2: lambda(t) = int_0^t u, (4.65); its velocity is u = [10 cos 0.2t, -10 sin
0.2t, 2 sin t - 0.3] m/s."""

EXAMPLE2_VEHICLE = ExpressionPath(
    components=(
        "50*sin(0.2*t) + 0.2*t",
        "50*(cos(0.2*t) - 1) + 0.3*t",
        "2 - 2*cos(t) - 0.3*t - 0.1*t",
    )
)
"""Spec 04 Table 4.2: p(t) = p(0) + lambda(t) + t v_c with p(0) = 0, v_c = (0.2, 0.3, -0.1) m/s."""

EXAMPLE2_BEACON = ExpressionPath(components=("0", "0", "-50"))
"""Spec 04 Table 4.2: the beacon s = (0, 0, -50) m, at rest."""
