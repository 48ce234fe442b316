"""Meta-tests (style C9): documented public surface, schema reference kept in the README."""

import importlib
import inspect
import pkgutil
import re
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


_UNDERLINE = re.compile(r"^-{3,}$")


def documented_parameters(doc: str) -> list[str] | None:
    """The names of the numpydoc ``Parameters`` section of `doc` in order, None without one.

    ``x, y : float`` names two; ``*args`` and ``**kwargs`` keep their stars.
    """
    lines = inspect.cleandoc(doc).splitlines()
    starts = [
        i + 2
        for i in range(len(lines) - 1)
        if lines[i].strip() == "Parameters" and _UNDERLINE.match(lines[i + 1].strip())
    ]
    if not starts:
        return None
    names = []
    for i in range(starts[0], len(lines)):
        line = lines[i]
        if i + 1 < len(lines) and line.strip() and _UNDERLINE.match(lines[i + 1].strip()):
            break  # the next section's heading
        if line.strip() and not line[0].isspace():
            names.extend(n.strip() for n in line.split(" : ", 1)[0].split(","))
    return names


def _signature_problem(obj, method: bool) -> str | None:
    """What is wrong with the Parameters section of `obj`'s docstring, None if it matches."""
    documented = documented_parameters(obj.__doc__ or "")
    if documented is None:
        return None
    params = list(inspect.signature(obj).parameters.values())
    if method:
        params = params[1:]  # self or cls
    star = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    prefix = {inspect.Parameter.VAR_POSITIONAL: "*", inspect.Parameter.VAR_KEYWORD: "**"}
    given = [n.lstrip("*") for n in documented]
    # *args and **kwargs may go undocumented; every other parameter is documented in order.
    expected = [p.name for p in params if p.kind not in star or p.name in given]
    if given == expected:
        return None
    missing = [n for n in expected if n not in given]
    extra = [n for n in given if n not in expected]
    if missing or extra:
        return f"missing {missing}, extra {extra}"
    written = [prefix.get(p.kind, "") + p.name for p in params if p.name in given]
    return f"order {documented}, signature {written}"


def _documented_callables():
    """(qualified name, object, is a method) of every public function, class and method."""
    for module in _modules():
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj):
                yield f"{module.__name__}.{name}", obj, False
            elif inspect.isclass(obj):
                yield f"{module.__name__}.{name}", obj, False
                for attr, member in vars(obj).items():
                    if attr.startswith("_") and attr != "__init__":
                        continue
                    if isinstance(member, staticmethod):
                        yield f"{module.__name__}.{name}.{attr}", member.__func__, False
                    elif isinstance(member, classmethod):
                        yield f"{module.__name__}.{name}.{attr}", member.__func__, True
                    elif inspect.isfunction(member):
                        yield f"{module.__name__}.{name}.{attr}", member, True


def test_numpydoc_parameters_match_each_public_signature():
    """Style C9, C15: a ``Parameters`` section names every parameter of the signature, in its
    order, and nothing else (``x, y : float`` names two; *args and **kwargs may be left out);
    a class documents its constructor's."""
    problems = []
    for where, obj, method in _documented_callables():
        problem = _signature_problem(obj, method)
        if problem:
            problems.append(f"{where}: {problem}")
    assert not problems, "\n".join(problems)


def test_the_parameters_reader_handles_groups_stars_and_sections():
    """The meta-test's reader: grouped names, starred names, the end at the next section."""
    doc = """Summary.

    Parameters
    ----------
    x, y : float
        Coordinates.
    *args
        Forwarded.
    flag : bool, optional
        A switch.

        More text.

    Returns
    -------
    z : float
    """
    assert documented_parameters(doc) == ["x", "y", "*args", "flag"]
    assert documented_parameters("Summary only.") is None

    def f(x, y, *args, flag=False, **kwargs):
        """S.

        Parameters
        ----------
        y, x : float
        flag : bool
        extra : int
        """

    assert _signature_problem(f, False) == "missing [], extra ['extra']"
    f.__doc__ = f.__doc__.replace("        extra : int\n", "")
    assert _signature_problem(f, False) == "order ['y', 'x', 'flag'], signature ['x', 'y', 'flag']"
