"""Meta-tests (style C9): documented public surface, schema reference kept in the README."""

import importlib
import inspect
import pkgutil
from pathlib import Path

import etcsim
from etcsim.scenario.reference import reference_markdown

README = Path(__file__).resolve().parent.parent / "README.md"


def _modules():
    for info in pkgutil.walk_packages(etcsim.__path__, "etcsim."):
        if not info.name.endswith("__main__"):
            yield importlib.import_module(info.name)


def test_every_public_function_and_class_has_a_docstring():
    missing = []
    for module in _modules():
        assert module.__doc__, f"{module.__name__} has no module docstring"
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj) or inspect.isclass(obj):
                if not inspect.getdoc(obj):
                    missing.append(f"{module.__name__}.{name}")
    assert not missing


def test_every_schema_field_is_documented_in_the_readme():
    """The README's scenario reference is the one generated from the schema."""
    assert reference_markdown() in README.read_text(), "run python tools/readme_reference.py"


def test_ci_runs_the_readme_test_command():
    """`.ci/run` runs the README's test command, step for step, with the pinned installs."""
    text = README.read_text()
    block = text.split("Run the whole test suite", 1)[1].split("```bash\n", 1)[1]
    steps = [s.strip() for s in block.split("\n```", 1)[0].split("&&")]
    ci = (README.parent / ".ci" / "run").read_text()
    for step in steps:
        if step.startswith("pip install") or step.startswith("pytest"):
            flags = step.split()[1:] if step.startswith("pytest") else step.split()
            assert all(flag in ci for flag in flags), step
        else:
            assert step in ci, step
    assert "-c constraints.txt" in ci and "ruff format --check" in ci
