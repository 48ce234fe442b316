"""Layering (design §2): the engine knows no mechanism, estimation knows no simulator, and no
mechanism reaches up into the runner, the API, the sweeps or the command line.

Every module's imports are read from its syntax tree, at any depth (an import inside a function
counts), relative imports resolved against the module's package.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import etcsim

PACKAGE = Path(etcsim.__file__).resolve().parent
MECHANISMS = ("consensus", "cpf", "dec", "slap", "observability")

RULES = [
    (
        "engine",
        ("etcsim.engine",),
        tuple(f"etcsim.{m}" for m in MECHANISMS),
    ),
    (
        "estimation",
        ("etcsim.estimation",),
        ("simpy", "etcsim.engine"),
    ),
    (
        "mechanisms",
        tuple(f"etcsim.{m}" for m in MECHANISMS),
        ("etcsim.runner", "etcsim.api", "etcsim.sweeps", "etcsim.cli"),
    ),
]
"""(rule id, packages the rule binds, modules they must not import)."""


def _module_name(path: Path, root: Path) -> str:
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in `path`, a module of the package at
    `root`; ``from a import b`` gives both ``a`` and ``a.b`` (b may be a submodule)."""
    name = _module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module
            out.append((node.lineno, module))
            out.extend((node.lineno, f"{module}.{alias.name}") for alias in node.names)
    return out


def _within(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


def violations(bound: tuple[str, ...], banned: tuple[str, ...], root: Path = PACKAGE) -> list[str]:
    """``file:line imports module`` for every import of `banned` from a module of `bound`."""
    out = []
    for path in sorted(root.rglob("*.py")):
        if not _within(_module_name(path, root), bound):
            continue
        for line, module in imports(path, root):
            if _within(module, banned):
                out.append(f"{path.relative_to(root.parent)}:{line} imports {module}")
    return sorted(set(out))


@pytest.mark.parametrize(("bound", "banned"), [r[1:] for r in RULES], ids=[r[0] for r in RULES])
def test_no_module_imports_across_a_layer(bound, banned):
    assert violations(bound, banned) == []


def test_the_reader_sees_function_level_and_relative_imports(tmp_path):
    """The checker itself: an import inside a function and a relative one are both found."""
    fake = tmp_path / "etcsim" / "engine"
    fake.mkdir(parents=True)
    (tmp_path / "etcsim" / "__init__.py").write_text("")
    (fake / "__init__.py").write_text("")
    (fake / "bad.py").write_text(
        "def f():\n    import etcsim.dec.agent\n\n\ndef g():\n    from ..slap import tracker\n"
    )
    banned = ("etcsim.dec", "etcsim.slap")
    assert violations(("etcsim.engine",), banned, tmp_path / "etcsim") == [
        "etcsim/engine/bad.py:2 imports etcsim.dec.agent",
        "etcsim/engine/bad.py:6 imports etcsim.slap",
        "etcsim/engine/bad.py:6 imports etcsim.slap.tracker",
    ]
