"""Where scenarios are found: a path, or the name of a shipped scenario (standard library only,
so that the command line starts fast)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["resolve_scenario", "shipped_scenarios"]

_CHECKOUT_SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def shipped_scenarios() -> list[Path]:
    """Scenario files in ./scenarios and in the checkout etcsim was installed from."""
    seen, found = set(), []
    for folder in (Path.cwd() / "scenarios", _CHECKOUT_SCENARIOS):
        for path in sorted(folder.glob("*.yaml")) if folder.is_dir() else ():
            if path.resolve() not in seen:
                seen.add(path.resolve())
                found.append(path)
    return found


def resolve_scenario(name: str | Path) -> Path:
    """A scenario file's path: `name` itself, or the shipped scenario of that name."""
    path = Path(name)
    if path.exists() or path.suffix:
        return path
    for candidate in shipped_scenarios():
        if candidate.stem == str(name):
            return candidate
    return path
