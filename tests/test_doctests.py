"""The docstring examples of every module in ``src/jostle``, run as tests (issue 10 §4).

Modules are found by walking the source tree, so collection imports nothing: a module (or an
example) that needs a missing optional extra (matplotlib, shapely, gymnasium, dask, pymunk,
trimesh, ...) is skipped with the extra named, and any other import error or failing example is a
failure.  Run with the rest: ``python -m pytest -m "not slow" -q`` (or ``tests/test_doctests.py``).
"""

from __future__ import annotations

import doctest
import importlib
import io
from pathlib import Path
from types import ModuleType, TracebackType
from typing import Any

import pytest

from jostle.errors import MissingDependencyError

_SRC = Path(__file__).resolve().parents[1] / "src"

#: Top-level names of the optional dependencies (pyproject's extras); a module or an example that
#: fails to import one of these is skipped, not failed.
OPTIONAL = frozenset({"matplotlib", "shapely", "dask", "distributed", "gymnasium", "tomli_w",
                      "tqdm", "pymunk", "trimesh", "networkx", "pypardiso", "stormpy"})

_FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _module_names() -> list[str]:
    """Dotted names of every module under ``src/jostle`` (``__main__`` left out: it runs the CLI)."""
    names = []
    for p in sorted((_SRC / "jostle").rglob("*.py")):
        parts = list(p.relative_to(_SRC).with_suffix("").parts)
        if parts[-1] == "__main__":
            continue
        if parts[-1] == "__init__":
            parts.pop()
        names.append(".".join(parts))
    return names


MODULES = _module_names()


def missing_optional(exc: BaseException) -> str | None:
    """The optional dependency whose absence raised ``exc`` (or caused it), else ``None``."""
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, ImportError):
            name = e.name or ""
            if isinstance(e, MissingDependencyError) and not name:
                name = str(e).split(" ", 1)[0]
            if name.split(".")[0] in OPTIONAL:
                return name
        e = e.__cause__ or e.__context__
    return None


class _Runner(doctest.DocTestRunner):
    """A runner that keeps the exceptions of failing examples (to tell missing extras apart)."""

    def __init__(self) -> None:
        super().__init__(optionflags=_FLAGS)
        self.errors: list[BaseException] = []

    def report_unexpected_exception(self, out: Any, test: doctest.DocTest,
                                    example: doctest.Example,
                                    exc_info: tuple[type[BaseException], BaseException,
                                                    TracebackType]) -> None:
        self.errors.append(exc_info[1])
        super().report_unexpected_exception(out, test, example, exc_info)


def _import(name: str) -> ModuleType:
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        dep = missing_optional(exc)
        if dep is None:
            raise
        pytest.skip(f"{name} needs the optional {dep}")


def run_doctests(module: ModuleType) -> tuple[int, int, str]:
    """Run ``module``'s own examples: ``(failures, examples tried, report)``.

    A docstring whose examples meet a missing optional dependency is left out (its later
    examples would only fail for want of the first one's result); when every docstring with
    examples is left out, the test is skipped.
    """
    tests = [t for t in doctest.DocTestFinder().find(module, module.__name__) if t.examples]
    failures = tries = 0
    report = io.StringIO()
    needs: set[str] = set()
    for t in tests:
        runner = _Runner()
        out = io.StringIO()
        runner.run(t, out=out.write)
        deps = {missing_optional(e) for e in runner.errors} - {None}
        if deps:
            needs.update(str(d) for d in deps)
            continue
        failures += runner.failures
        tries += runner.tries
        report.write(out.getvalue())
    if needs and tries == 0:
        pytest.skip(f"{module.__name__}: the examples need the optional {sorted(needs)}")
    return failures, tries, report.getvalue()


def test_the_walk_finds_the_package() -> None:
    # guards against a walk that silently finds nothing (every parametrised test would vanish)
    assert len(MODULES) > 100
    assert {"jostle", "jostle.model.builders", "jostle.planning.plan", "jostle.solvers"} <= set(
        MODULES)
    assert not any(m.endswith("__main__") or m.endswith("__init__") for m in MODULES)


def test_missing_optional_tells_extras_from_real_errors() -> None:
    blocked = ModuleNotFoundError("No module named 'shapely'", name="shapely")
    assert missing_optional(blocked) == "shapely"
    wrapped = MissingDependencyError("matplotlib is needed for this feature; install it with: "
                                     "pip install 'jostle[plot]'")
    assert missing_optional(wrapped) == "matplotlib"
    try:
        try:
            raise ModuleNotFoundError("No module named 'trimesh.poses'", name="trimesh.poses")
        except ImportError as e:
            raise RuntimeError("wrapped") from e
    except RuntimeError as chained:
        assert missing_optional(chained) == "trimesh.poses"
    assert missing_optional(ModuleNotFoundError("no", name="jostle.nothing")) is None
    assert missing_optional(ValueError("shapely")) is None


def test_a_failing_example_is_reported() -> None:
    mod = ModuleType("jostle_doctest_probe")
    exec(compile(_PROBE, "<probe>", "exec"), mod.__dict__)  # a function defined in the module
    failures, tries, report = run_doctests(mod)
    assert (failures, tries) == (1, 2)
    assert "Expected:\n    3\nGot:\n    2" in report


_PROBE = '''
def probe():
    """One right and one wrong example.

    >>> 1 + 1
    2
    >>> 1 + 1
    3
    """
'''


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name: str) -> None:
    failures, tries, report = run_doctests(_import(name))
    assert failures == 0, f"{failures} of {tries} examples failed in {name}:\n{report}"
