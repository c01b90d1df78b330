"""Evaluating designs: serial or Dask, resumable, with a progress bar.

The unit of work is one (design point, replicate) pair.  Replicate ``r`` of every design draws from
``SeedSequence(seed, spawn_key=(r,))`` (child ``r`` of the root seed), so designs compared on the
same replicate share their random numbers and their differences are paired; which worker ran a
unit never shows in the numbers, and results are filed under their key, not in completion order.

With ``resume=DIR`` every finished unit is written atomically to ``DIR/<key>.json`` (``key`` a hash
of the problem, its options, the point, the replicate and the seed); a sweep that was killed
reloads those files and computes only what is missing.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from jostle._atomic import atomic_write_json, json_safe
from jostle._progress import progress as _progress
from jostle.design.problem import DesignProblem
from jostle.errors import ParameterError
from jostle.mc.backends import get_backend

__all__ = ["Evaluator", "run_unit"]


@dataclass(frozen=True)
class _Unit:
    key: str
    evaluate: Callable[..., Any]
    point: dict[str, Any]
    options: dict[str, Any]
    replicate: int | None
    seed: int


def run_unit(unit: _Unit) -> tuple[str, float, float | None]:
    """Evaluate one unit: ``(key, value, standard error or None)`` (module-level, picklable)."""
    if unit.replicate is None:
        out = unit.evaluate(dict(unit.point), **unit.options)
    else:
        ss = np.random.SeedSequence(unit.seed, spawn_key=(unit.replicate,))
        out = unit.evaluate(dict(unit.point), rng=ss, **unit.options)
    if isinstance(out, tuple):
        value, se = float(out[0]), (None if out[1] is None else float(out[1]))
    else:
        value, se = float(out), None
    return unit.key, value, se


def _decode(x: Any) -> float:
    if isinstance(x, str):
        return {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}[x]
    return float(x)


class Evaluator:
    """Evaluates a problem's designs in batches, caching every unit (and storing it on disk).

    Parameters
    ----------
    problem : DesignProblem
    seed : int
        Root seed of the replicate streams.
    backend : {"serial", "dask"} or a backend object
    scheduler : str, optional
        Dask scheduler address.
    resume : path, optional
        Directory of finished units (created when missing).
    progress : bool or None
        Progress bar on stderr (default: only on a terminal).
    """

    def __init__(self, problem: DesignProblem, *, seed: int = 0, backend: Any = "serial",
                 scheduler: str | None = None, resume: str | Path | None = None,
                 progress: bool | None = None) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ParameterError(f"seed={seed!r}: expected a non-negative integer")
        self.problem = problem
        self.seed = int(seed)
        self.backend = get_backend(backend, scheduler=scheduler)
        self.progress = progress
        self.store = None if resume is None else Path(resume)
        if self.store is not None:
            if self.store.exists() and not self.store.is_dir():
                raise ParameterError(f"resume={str(self.store)!r}: is a file; expected a directory")
            self.store.mkdir(parents=True, exist_ok=True)
        self.cache: dict[str, tuple[float, float | None]] = {}
        self.loaded = 0
        self.computed = 0

    # -- keys ---------------------------------------------------------------------------------

    def key(self, point: Mapping[str, Any], replicate: int | None) -> str:
        """The unit's key: a hash of problem, options, point, replicate and seed."""
        rec = {"problem": self.problem.name, "objective": self.problem.objective,
               "options": json_safe(dict(self.problem.options)), "point": json_safe(dict(point)),
               "replicate": replicate, "seed": self.seed if replicate is not None else None}
        text = json.dumps(rec, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:32]

    def _load(self, key: str) -> tuple[float, float | None] | None:
        if self.store is None:
            return None
        path = self.store / f"{key}.json"
        if not path.is_file():
            return None
        try:
            rec = json.loads(path.read_text())
            val = (_decode(rec["value"]), None if rec.get("se") is None else _decode(rec["se"]))
        except (ValueError, KeyError, TypeError):
            return None  # a damaged file: compute the unit again
        self.loaded += 1
        return val

    def _save(self, key: str, point: Mapping[str, Any], replicate: int | None, value: float,
              se: float | None) -> None:
        if self.store is not None:
            atomic_write_json(self.store / f"{key}.json",
                              {"problem": self.problem.name, "point": dict(point),
                               "replicate": replicate, "seed": self.seed, "value": value, "se": se})

    # -- evaluation ---------------------------------------------------------------------------

    @property
    def evaluations(self) -> int:
        """Distinct units evaluated or loaded so far."""
        return len(self.cache)

    def batch(self, points: Sequence[Mapping[str, Any]], replicates: Sequence[int | None] = (None,),
              *, desc: str = "") -> list[list[tuple[float, float | None]]]:
        """Evaluate every point on every replicate: ``out[i][j]`` is point ``i``, replicate ``j``.

        Units already cached or stored are not run again; the rest go to the backend in one map.
        """
        keys = [[self.key(p, r) for r in replicates] for p in points]
        todo: dict[str, _Unit] = {}
        opts = dict(self.problem.options)
        for p, row in zip(points, keys):
            for r, k in zip(replicates, row):
                if k in self.cache or k in todo:
                    continue
                got = self._load(k)
                if got is not None:
                    self.cache[k] = got
                    continue
                todo[k] = _Unit(k, self.problem.evaluate, dict(p), opts, r, self.seed)
        if todo:
            units = list(todo.values())
            results = self.backend.map(run_unit, units)
            for key, value, se in _progress(results, total=len(units), desc=desc or self.problem.name,
                                            enabled=self.progress):
                u = todo[key]
                self.cache[key] = (value, se)
                self.computed += 1
                self._save(key, u.point, u.replicate, value, se)
        return [[self.cache[k] for k in row] for row in keys]

    def one(self, point: Mapping[str, Any]) -> tuple[float, float | None]:
        """Evaluate one exact point in this process (used by sequential refinement)."""
        k = self.key(point, None)
        if k not in self.cache:
            got = self._load(k)
            if got is None:
                _, value, se = run_unit(_Unit(k, self.problem.evaluate, dict(point),
                                              dict(self.problem.options), None, self.seed))
                got = (value, se)
                self.computed += 1
                self._save(k, point, None, value, se)
            self.cache[k] = got
        return self.cache[k]
