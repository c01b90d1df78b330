"""Reading and writing task files (TOML, JSON); atomic writes.

:func:`load_task` gives the task (for a file with ambiguity sets, its nominal task);
:func:`load_task_with_sets` gives the task and its ambiguity sets, written inline (intervals,
``radius``; ``docs/taskfile.md``) or, for files written by older ``jostle learn -o``, in the
sidecar ``TASK.sets.json`` beside the task file (``jostle-confidence-sets/1``, read only).
"""

from __future__ import annotations

import json
import os
import stat
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from jostle._atomic import atomic_write_text
from jostle._validate import shorten
from jostle.errors import ModelValidationError, TaskFileError
from jostle.io._toml import _RTOML_MIN_CHARS as _RTOML_MIN_CHARS
from jostle.io._toml import MAX_KEY_PARTS as MAX_KEY_PARTS
from jostle.io._toml import loads_toml
from jostle.io.convert import parse_probability, task_and_sets_from_dict, task_from_dict, task_to_dict
from jostle.model.ambiguity import AmbiguitySet, IntervalSet, L1BallSet
from jostle.model.sparse import STAY_ACTION
from jostle.model.task import Task
from jostle.strategy.tabular import StationaryStrategy, strategy_from_table, uniform

__all__ = ["MAX_INPUT_BYTES", "MAX_INT_DIGITS", "SIDECAR_FORMAT", "load_strategy", "load_task",
           "load_task_with_sets", "read_document", "read_input", "save_task", "sidecar_path"]

#: Format tag of the confidence-set sidecar older ``jostle learn -o TASK`` wrote as
#: ``TASK.sets.json`` (read for backward compatibility; the sets are now written inline).
SIDECAR_FORMAT = "jostle-confidence-sets/1"


def _no_duplicates(p: Path) -> Any:
    def hook(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in pairs:
            if k in out:
                raise TaskFileError(f"{p}: duplicate key {shorten(k, 80)} in a JSON object")
            out[k] = v
        return out

    return hook


#: Largest input document read (bytes); ``JOSTLE_MAX_INPUT_BYTES`` overrides it.
MAX_INPUT_BYTES = 256 * 2**20

#: Longest integer literal accepted in a JSON document (digits).
MAX_INT_DIGITS = 100


def _max_input_bytes() -> int:
    env = os.environ.get("JOSTLE_MAX_INPUT_BYTES")
    if env is not None and env.strip().isascii() and env.strip().isdigit():
        return int(env.strip())
    return MAX_INPUT_BYTES


def read_input(path: str | os.PathLike[str], *, max_bytes: int | None = None,
               what: str = "input") -> bytes:
    """The bytes of a regular file, read with a size cap, with one-line errors.

    A FIFO, a device (``/dev/zero``), a socket or a directory is refused without blocking (the
    file is opened non-blocking and checked with ``fstat`` before anything is read); a file
    larger than ``max_bytes`` (default :data:`MAX_INPUT_BYTES`, or ``JOSTLE_MAX_INPUT_BYTES``)
    is refused, also when it grows while being read.

    Raises
    ------
    TaskFileError
        Naming the file and the reason.
    """
    p = Path(path)
    cap = _max_input_bytes() if max_bytes is None else int(max_bytes)
    shown = shorten(str(p), 200)[1:-1]
    if "\x00" in str(p):
        raise TaskFileError(f"{shown}: a path cannot hold a NUL character")
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except FileNotFoundError:
        raise TaskFileError(f"{shown}: no such file") from None
    except OSError as exc:
        raise TaskFileError(f"{shown}: cannot read: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO"
                    if stat.S_ISFIFO(st.st_mode) else "a device" if stat.S_ISCHR(st.st_mode)
                    or stat.S_ISBLK(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
                    else "not a regular file")
            raise TaskFileError(f"{shown}: is {kind}; expected a regular {what} file")
        if st.st_size > cap:
            raise TaskFileError(f"{shown}: {st.st_size} bytes; {what} files are limited to {cap} "
                                "bytes (JOSTLE_MAX_INPUT_BYTES)")
        chunks: list[bytes] = []
        n = 0
        while True:
            b = os.read(fd, min(1 << 20, cap + 1 - n))
            if not b:
                break
            chunks.append(b)
            n += len(b)
            if n > cap:
                raise TaskFileError(f"{shown}: more than {cap} bytes; {what} files are limited "
                                    f"to {cap} bytes (JOSTLE_MAX_INPUT_BYTES)")
    except OSError as exc:
        raise TaskFileError(f"{shown}: cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    return b"".join(chunks)


def _json_int(p: str) -> Any:
    def parse(text: str) -> int:
        if len(text.lstrip("-")) > MAX_INT_DIGITS:
            raise TaskFileError(f"{p}: integer of {len(text.lstrip('-'))} digits; at most "
                                f"{MAX_INT_DIGITS} are accepted")
        return int(text)

    return parse


def _json_constant(p: str) -> Any:
    def parse(name: str) -> float:
        raise TaskFileError(f"{p}: {name} is not a JSON value; write a number")

    return parse


def read_document(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Parse a TOML (``.toml``) or JSON (``.json``) document, with one-line errors.

    The file must be a regular file no larger than :data:`MAX_INPUT_BYTES` (see
    :func:`read_input`); JSON integers are limited to :data:`MAX_INT_DIGITS` digits and the
    non-standard constants ``NaN`` and ``Infinity`` are refused.
    """
    p = Path(path)
    shown = shorten(str(p), 200)[1:-1]
    suffix = p.suffix.lower()
    if suffix not in (".json", ".toml"):
        raise TaskFileError(f"{shown}: unknown file type {shorten(suffix, 40)}; expected .toml or "
                            ".json")
    raw = read_input(p, what="input")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TaskFileError(f"{shown}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        if suffix == ".json":
            doc = json.loads(text, object_pairs_hook=_no_duplicates(p),
                             parse_int=_json_int(shown), parse_constant=_json_constant(shown))
        else:
            doc = loads_toml(text, shown)
    except json.JSONDecodeError as exc:
        raise TaskFileError(f"{shown}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    except tomllib.TOMLDecodeError as exc:
        raise TaskFileError(f"{shown}: invalid TOML: {shorten(str(exc), 200)[1:-1]}") from None
    except RecursionError:
        kind = "JSON" if suffix == ".json" else "TOML"
        raise TaskFileError(f"{shown}: {kind} nested too deeply") from None
    except TaskFileError:
        raise
    except (ValueError, OverflowError, MemoryError) as exc:  # e.g. a TOML integer of 5000 digits
        raise TaskFileError(f"{shown}: unreadable value: {shorten(str(exc), 200)[1:-1]}") from None
    if not isinstance(doc, dict):
        raise TaskFileError(f"{shown}: the document must be a table/object")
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


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The confidence-set sidecar of a task file: ``TASK.sets.json`` beside it."""
    p = Path(path)
    return p.with_name(p.name + ".sets.json")


def load_task_with_sets(path: str | os.PathLike[str]) -> tuple[Task, AmbiguitySet | None]:
    """Load a task file with its ambiguity sets.

    Parameters
    ----------
    path : path-like
        A TOML or JSON task file.

    Returns
    -------
    (Task, IntervalSet or L1BallSet or None)
        The task (its rows are the nominal distributions) and the sets parallel to its model's
        rows, as :func:`jostle.io.convert.task_and_sets_from_dict` gives them; when the file has
        none inline but a sidecar ``TASK.sets.json`` (:data:`SIDECAR_FORMAT`, written by older
        ``jostle learn -o``) lies beside it, the sets from the sidecar; else ``None``.

    Raises
    ------
    TaskFileError
        One line naming the file (task file or sidecar), the entry and the offending value.

    Examples
    --------
    >>> task, sets = load_task_with_sets("examples/tasks/three-state.toml")  # doctest: +SKIP
    >>> sets is None  # doctest: +SKIP
    True
    """
    try:
        task, aset = task_and_sets_from_dict(read_document(path), source=str(path))
    except RecursionError:
        raise TaskFileError(f"{path}: document nested too deeply") from None
    if aset is None:
        side = sidecar_path(path)
        if side.is_file():
            aset = _read_sidecar(side, task)
    return task, aset


def _read_sidecar(side: Path, task: Task) -> AmbiguitySet:
    """The sets of a ``jostle-confidence-sets/1`` sidecar, parallel to ``task.model``'s rows.

    Its rows are one per (state, action), each ``center`` + ``radius`` (an L1 ball) or
    ``intervals`` (``{next: [lower, upper]}``); implicit stays are point masses.
    """
    shown = shorten(str(side), 200)[1:-1]
    doc = read_document(side)
    if doc.get("format") != SIDECAR_FORMAT:
        raise TaskFileError(f"{shown}: format {shorten(doc.get('format'), 60)}; expected "
                            f"{SIDECAR_FORMAT!r}")
    rows = doc.get("rows")
    if not isinstance(rows, list):
        raise TaskFileError(f"{shown}: 'rows' must be a list of sets")
    m = task.model
    sidx = {s: i for i, s in enumerate(task.state_names)}
    aidx = {a: i for i, a in enumerate(task.action_names)}
    kind = None
    by_pair: dict[tuple[int, int], tuple[list[int], list[float], list[float], float]] = {}
    for i, row in enumerate(rows):
        where = f"{shown}: row {i}"
        if not isinstance(row, dict) or not isinstance(row.get("state"), str) or not isinstance(
                row.get("action"), str):
            raise TaskFileError(f"{where}: expected a table with 'state' and 'action' names")
        s, a = sidx.get(row["state"]), aidx.get(row["action"])
        if s is None or a is None:
            raise TaskFileError(f"{where}: unknown state or action {shorten(row['state'], 60)}/"
                                f"{shorten(row['action'], 60)}")
        k = "intervals" if "intervals" in row else "center"
        if kind is None:
            kind = k
        body = row.get(k)
        if k != kind or not isinstance(body, dict) or not body:
            raise TaskFileError(f"{where}: expected a non-empty table {kind!r} (one kind per file)")
        ent: list[tuple[int, float, float]] = []
        for name, v in body.items():
            j = sidx.get(name)
            w = f"{where}, next state {shorten(name, 60)}"
            if j is None:
                raise TaskFileError(f"{w}: unknown state")
            if k == "intervals":
                if not isinstance(v, list) or len(v) != 2:
                    raise TaskFileError(f"{w}: {shorten(v, 60)}; expected [lower, upper]")
                ent.append((j, float(parse_probability(v[0], w)), float(parse_probability(v[1], w))))
            else:
                ent.append((j, float(parse_probability(v, w)), 0.0))
        ent.sort()
        r = row.get("radius", 0.0) if k == "center" else 0.0
        if isinstance(r, bool) or not isinstance(r, int | float) or not r >= 0 or r == float("inf"):
            raise TaskFileError(f"{where}: radius {shorten(r, 60)}; expected a number >= 0")
        by_pair[(s, a)] = ([e[0] for e in ent], [e[1] for e in ent], [e[2] for e in ent],
                           float(r))
    row_ptr, succ, x, y, rad = [0], [], [], [], []
    for p in range(m.n_pairs):
        s, a = int(m.pair_state[p]), int(m.pair_action[p])
        n_r = int(m.pair_ptr[p + 1] - m.pair_ptr[p])
        if a == STAY_ACTION:
            got: tuple[list[int], list[float], list[float], float] = ([s], [1.0], [1.0], 0.0)
        else:
            found = by_pair.get((s, a))
            if found is None or n_r != 1:
                why = "has no set" if found is None else f"has {n_r} rows (a sidecar gives one)"
                raise TaskFileError(f"{shown}: state {task.state_names[s]!r}, action "
                                    f"{task.action_names[a]!r} {why}")
            got = found
        succ += got[0]
        x += got[1]
        y += got[2]
        row_ptr.append(len(succ))
        rad.append(got[3])
    try:
        rp, sc = np.array(row_ptr), np.array(succ, dtype=np.int64)
        if kind == "intervals":
            return IntervalSet(m.n_states, rp, sc, np.array(x), np.array(y))
        return L1BallSet(m.n_states, rp, sc, np.array(x), np.array(rad))
    except ModelValidationError as exc:
        raise TaskFileError(f"{shown}: {exc}") from None


def save_task(task: Task, path: str | os.PathLike[str], *, ambiguity: AmbiguitySet | None = None,
              description: str | None = None) -> None:
    """Write ``task`` as TOML (needs the ``io`` extra, tomli-w) or JSON, atomically.

    Parameters
    ----------
    task : Task
    path : path-like
        ``.json`` for JSON, anything else TOML.
    ambiguity : IntervalSet or L1BallSet, optional
        Sets parallel to ``task.model``'s rows, written inline (see
        :func:`jostle.io.convert.task_to_dict`); :func:`load_task_with_sets` reads them back.
    description : str, optional
        Free text written as the file's ``description``.
    """
    p = Path(path)
    d = task_to_dict(task, ambiguity=ambiguity, description=description)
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
            raise TaskFileError(f"{p}: information {shorten(info, 60)}; expected 'state' or "
                                "'reading'")
        return strategy_from_table(task, name, info, doc, source=str(p))
    known = shorten(["uniform", *sorted(task.strategies)], 200)
    raise TaskFileError(f"unknown strategy {shorten(spec, 200)}; expected one of {known} or a "
                        "strategy file (.toml/.json)")
