"""Reading and writing task files (TOML, JSON); atomic writes."""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path
from typing import Any

from jostle._atomic import atomic_write_text
from jostle.errors import TaskFileError
from jostle.io.convert import task_from_dict, task_to_dict
from jostle.model.task import Task
from jostle.strategy.tabular import StationaryStrategy, strategy_from_table, uniform

__all__ = ["load_strategy", "load_task", "read_document", "save_task"]


def _no_duplicates(p: Path) -> Any:
    def hook(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in pairs:
            if k in out:
                raise TaskFileError(f"{p}: duplicate key {k!r} in a JSON object")
            out[k] = v
        return out

    return hook


def read_document(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Parse a TOML (``.toml``) or JSON (``.json``) document, with one-line errors."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise TaskFileError(f"{p}: no such file") from None
    except OSError as exc:
        raise TaskFileError(f"{p}: cannot read: {exc.strerror or exc}") from None
    suffix = p.suffix.lower()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TaskFileError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    if suffix == ".json":
        try:
            doc = json.loads(text, object_pairs_hook=_no_duplicates(p))
        except json.JSONDecodeError as exc:
            raise TaskFileError(f"{p}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
        except RecursionError:
            raise TaskFileError(f"{p}: JSON nested too deeply") from None
    elif suffix == ".toml":
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise TaskFileError(f"{p}: invalid TOML: {exc}") from None
        except RecursionError:
            raise TaskFileError(f"{p}: TOML nested too deeply") from None
    else:
        raise TaskFileError(f"{p}: unknown file type {suffix!r}; expected .toml or .json")
    if not isinstance(doc, dict):
        raise TaskFileError(f"{p}: the document must be a table/object")
    return doc


def load_task(path: str | os.PathLike[str]) -> Task:
    """Load and validate a task file (TOML or JSON).

    Raises
    ------
    TaskFileError
        With one line naming the file, the entry and the offending value.
    """
    try:
        return task_from_dict(read_document(path), source=str(path))
    except RecursionError:
        raise TaskFileError(f"{path}: document nested too deeply") from None


def save_task(task: Task, path: str | os.PathLike[str]) -> None:
    """Write ``task`` as TOML (needs the ``io`` extra, tomli-w) or JSON, atomically."""
    p = Path(path)
    d = task_to_dict(task)
    if p.suffix.lower() == ".json":
        atomic_write_text(p, json.dumps(d, indent=2) + "\n")
        return
    from jostle._optional import require

    tomli_w = require("tomli_w")
    atomic_write_text(p, tomli_w.dumps(d))


def load_strategy(task: Task, spec: str) -> StationaryStrategy:
    """Resolve a strategy name: ``uniform``, a strategy defined in the task file, or a file.

    A strategy file is a TOML/JSON table ``{name?, information = "state"|"reading", STATE-or-READING
    = action | [actions] | {action = weight}}``.
    """
    if spec == "uniform":
        return uniform(task)
    st = task.strategies.get(spec)
    if isinstance(st, StationaryStrategy):
        return st
    p = Path(spec)
    if p.suffix.lower() in (".toml", ".json") and p.exists():
        doc = read_document(p)
        name = str(doc.pop("name", p.stem))
        info = doc.pop("information", "state")
        if info not in ("state", "reading"):
            raise TaskFileError(f"{p}: information {info!r}; expected 'state' or 'reading'")
        return strategy_from_table(task, name, info, doc, source=str(p))
    known = ["uniform", *sorted(task.strategies)]
    raise TaskFileError(
        f"unknown strategy {spec!r}; expected one of {known} or a strategy file (.toml/.json)")
